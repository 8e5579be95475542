"""How much time-varying delay the sampled loop bears: a small-gain jitter margin.

Let the controller's output reach the plant d_k samples late, d_k ∈ {0, …, N} changing
from sample to sample in any pattern (an output written one tick late after an overrun,
a bus that sometimes misses a slot). Write the delayed input as u + δv with v the
input's first difference, v_k = u_k − u_{k−1}: then |(δv)_k| ≤ |v_k| + … + |v_{k−N+1}|,
so the operator δ has ℓ₂ gain at most N. The loop around δ is (1 − z⁻¹) G/(1 − G), with
G the positive-feedback loop of :func:`~ribbonopt.control.checks.certify.loop_frequency_response`,
so by the small-gain theorem the closed loop is stable for every such pattern when

    N · max_ω |(e^{iω} − 1) G(e^{iω}) / (1 − G(e^{iω}))| < 1

(the discrete-time form of Kao and Lincoln's criterion, Automatica 40, 2004). The
margin reported is N* = 1 / that maximum, in samples: every pattern of delays of at
most ⌈N*⌉ − 1 whole samples is certified. It is sufficient, not necessary; a constant
delay of N samples is one such pattern, so N* can never exceed the constant extra delay
that puts a pole on the unit circle (tested). Sub-sample jitter of the actuation
instant moves the input by a fraction of a sample: its frozen extremes are exact
plants (:mod:`ribbonopt.control.plant.variants`); while it varies it scales the
one-sample perturbation by that fraction to within e^{Aσ} ≈ I over a sample, so
N* ≥ 1 covers it to that approximation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ribbonopt.control.checks.certify import frequency_grid, loop_response
from ribbonopt.control.plant.sampled import SampledPlant
from ribbonopt.control.loop.structure import ControllerParams

__all__ = ["JitterMargin", "jitter_margin"]


@dataclass(frozen=True)
class JitterMargin:
    """The small-gain jitter margin of one scenario's loop: the peak of |(e^{iω} − 1) G/(1 − G)|,
    where it is reached (Hz), and the sample time (s) that turns samples into time."""

    peak: float  # max over ω of |(e^{iω} − 1) G / (1 − G)|
    peak_hz: float  # where it is reached
    Ts: float

    @property
    def samples(self) -> float:
        """N*: time-varying delays below this many samples are certified."""
        return float("inf") if self.peak == 0 else 1.0 / self.peak

    @property
    def certified_whole_samples(self) -> int:
        """The largest N with N · peak < 1: delays varying over 0 … N samples are certified."""
        n = self.samples
        return int(np.ceil(n) - 1) if np.isfinite(n) else 1000

    def to_json(self) -> dict:
        """The margin in samples and ms with its peak: the core of ``tuning.json``'s ``jitter_margin``
        (:func:`~ribbonopt.control.checks.final.jitter_record` adds the scenario)."""
        return {"method": "small gain on the first difference (discrete-time Kao–Lincoln)",
                "margin_samples": self.samples, "margin_ms": 1e3 * self.samples * self.Ts,
                "certified_whole_samples": self.certified_whole_samples, "peak": self.peak,
                "peak_hz": self.peak_hz}


def _level(loop, w):
    G = loop(np.atleast_1d(w))
    return np.abs((np.exp(1j * np.atleast_1d(w)) - 1) * G / (1 - G))


def jitter_margin(sp: SampledPlant, params: ControllerParams, n: int = 20000) -> JitterMargin:
    """The margin of one scenario's closed loop (which must be stable: the criterion
    perturbs a stable loop)."""
    w = frequency_grid(sp, n)
    loop = loop_response(sp, params)
    y = _level(loop, w)
    i = int(np.argmax(y))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
    best_w, best = w[i], y[i]
    if hi > lo:  # the grid's best, refined between its neighbours
        r = minimize_scalar(lambda x: -_level(loop, x)[0], bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-10 * max(hi, 1e-9)})
        if -r.fun > best:
            best_w, best = float(r.x), float(-r.fun)
    return JitterMargin(float(best), float(best_w / (2 * np.pi * sp.Ts)), sp.Ts)
