"""The sampled vibration controller: velocity estimate, fractional delay line, gain.

δF_ref,a = −σ_a g_a · v̂_a(t − τ), where v̂ is a velocity estimate from the measured
acceleration of the actuator's sensor (Tustin discretisation of a band-limited
integrator), and τ is realised by a delay line with third-order Lagrange interpolation
(continuous in τ). σ_a = ±1 makes positive gains add damping to mode 1 (see
:func:`damping_signs`).

Filters (s-domain, ω_h = 2π highpass_hz, ω_l = 2π lowpass_hz):

* ``velocity``:      H(s) = s / (s + ω_h)² · ω_l / (s + ω_l)      (≈ 1/s between the corners)
* ``acceleration``:  H(s) = (1/ω_ref) s / (s + ω_h) · ω_l / (s + ω_l)  (a delayed acceleration,
  scaled by the reference mode-1 frequency so g keeps its unit N s/m)

The first-order low-pass ω_l/(s + ω_l) is the default low-pass stage; ``lowpass_kind``
replaces it by another low-pass of :data:`~ribbonopt.control.loop.filters.FILTER_KINDS`
(corner ω_l, its further parameters in ``lowpass_args``) and ``stages`` multiply more
(notches, band-passes), see :mod:`ribbonopt.control.loop.filters`. The default
structure keeps the closed forms above, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

from ribbonopt.control.loop.filters import FilterStage, stage_sections

__all__ = ["ControllerParams", "filter_tf", "filter_discrete", "filter_sections", "filter_stages", "filter_ss_continuous", "structure_json",
           "lagrange_taps",
           "controller_ss", "LAGRANGE_ORDER"]

LAGRANGE_ORDER = 3


@dataclass(frozen=True)
class ControllerParams:
    """The sampled controller's numbers (see the module docstring): per actuator a gain (N s/m)
    and a sign, the delay τ (s), the filter's corners (Hz), its variant and the acceleration
    variant's reference frequency (Hz), and the sample time (s)."""

    gains_Ns_per_m: tuple[float, ...]
    delay_s: float
    highpass_hz: float
    lowpass_hz: float
    variant: Literal["velocity", "acceleration"] = "velocity"
    reference_hz: float = 1.33  # ω_ref of the acceleration variant
    signs: tuple[float, ...] = (1.0,)
    sample_time_s: float = 1e-3
    #: the low-pass stage's kind (its corner is ``lowpass_hz``) and its further values
    lowpass_kind: str = "first_order"
    lowpass_args: tuple[float, ...] = ()
    stages: tuple[FilterStage, ...] = ()  # further stages, multiplied

    def with_(self, **kw) -> "ControllerParams":
        """A copy with the fields ``kw`` replaced (TypeError for a field it does not have)."""
        return replace(self, **kw)

    @property
    def default_filter(self) -> bool:
        """Today's structure: the first-order low-pass and nothing more."""
        return self.lowpass_kind == "first_order" and not self.stages

    @property
    def filter_values(self) -> tuple[float, ...]:
        """The filter's values beyond the corner: the low-pass's further ones, then each stage's."""
        return tuple(self.lowpass_args) + tuple(v for st in self.stages for v in st.values)

    def with_filter_values(self, values) -> "ControllerParams":
        """This design with :attr:`filter_values` replaced (same order)."""
        values = [float(v) for v in values]
        k = len(self.lowpass_args)
        args, rest = tuple(values[:k]), values[k:]
        stages = []
        for st in self.stages:
            n = len(st.values)
            stages.append(FilterStage(st.kind, tuple(rest[:n])))
            rest = rest[n:]
        return replace(self, lowpass_args=args, stages=tuple(stages))

    @property
    def structure(self) -> str:
        """The structure's name as a structure string (docs/control.md)."""
        parts = [self.lowpass_kind] + [f"{st.kind}@{st.values[0]:.4g}hz" for st in self.stages]
        return "+".join(parts)


def structure_json(p: ControllerParams) -> dict:
    """The structure's fields of tuning.json's ``filter`` (none for today's structure, whose
    file is unchanged)."""
    if p.default_filter:
        return {}
    return {"structure": p.structure, "lowpass_kind": p.lowpass_kind, "lowpass_args": list(p.lowpass_args),
            "stages": [{"kind": st.kind, "values": list(st.values)} for st in p.stages]}


def filter_stages(p: ControllerParams) -> list[tuple[str, tuple]]:
    """Every stage as (kind, values), the low-pass first (its frequency ``lowpass_hz``)."""
    return [(p.lowpass_kind, (p.lowpass_hz, *p.lowpass_args))] + [(st.kind, st.values) for st in p.stages]


def _core_tf(p: ControllerParams) -> tuple[np.ndarray, np.ndarray]:
    """The variant's band-limited integrator without the low-pass."""
    wh = 2 * np.pi * p.highpass_hz
    if p.variant == "velocity":
        return np.array([1.0, 0.0]), np.polymul([1.0, wh], [1.0, wh])
    return np.array([1.0 / (2 * np.pi * p.reference_hz), 0.0]), np.array([1.0, wh])


def _section_in_s(n, d, w0: float) -> tuple[np.ndarray, np.ndarray]:
    """A normalised section N(s/ω₀)/D(s/ω₀) as polynomials in s (highest power first)."""
    def scale(c):
        c = np.asarray(c, float)
        return c / w0 ** np.arange(len(c) - 1, -1, -1)
    return scale(n), scale(d)


def _stage_s_sections(p: ControllerParams) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for kind, values in filter_stages(p):
        w0 = 2 * np.pi * float(values[0])
        out += [_section_in_s(n, d, w0) for n, d in stage_sections(kind, values[1:])]
    return out


def filter_tf(p: ControllerParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous numerator and denominator (highest power first) of H(s)."""
    if not p.default_filter:
        num, den = _core_tf(p)
        for n, d in _stage_s_sections(p):
            num, den = np.polymul(num, n), np.polymul(den, d)
        return num, den
    wh, wl = 2 * np.pi * p.highpass_hz, 2 * np.pi * p.lowpass_hz
    if p.variant == "velocity":
        num = np.array([wl, 0.0])
        den = np.polymul(np.polymul([1.0, wh], [1.0, wh]), [1.0, wl])
    else:
        w0 = 2 * np.pi * p.reference_hz
        num = np.array([wl / w0, 0.0])
        den = np.polymul([1.0, wh], [1.0, wl])
    return num, den


def filter_discrete(p: ControllerParams):
    """Tustin (bilinear, no prewarp) discretisation: (num_z, den_z) in powers of z⁻¹; the
    product of :func:`filter_sections` (the same map, as Tustin is a substitution)."""
    if not p.default_filter:
        b, a = np.array([1.0]), np.array([1.0])
        for bs, as_ in filter_sections(p):
            b, a = np.polymul(b, bs), np.polymul(a, as_)
        return b, a
    num, den = filter_tf(p)
    return sig.bilinear(num, den, fs=1.0 / p.sample_time_s)


def filter_sections(p: ControllerParams) -> list[tuple[np.ndarray, np.ndarray]]:
    """The discrete filter as the C code runs it: a head of order ≤ 3 (the core and the
    stages' first-order sections), then one biquad per second-order section, each
    (b, a) in powers of z⁻¹ with a[0] = 1. The default structure is the head alone."""
    if p.default_filter:
        return [filter_discrete(p)]
    fs = 1.0 / p.sample_time_s
    num, den = _core_tf(p)
    biquads = []
    for n, d in _stage_s_sections(p):
        if len(d) == 2:
            num, den = np.polymul(num, n), np.polymul(den, d)
        else:
            biquads.append(sig.bilinear(n, d, fs=fs))
    if len(den) > 4:
        raise ValueError(f"structure {p.structure}: a head of order {len(den) - 1} (at most 3 first-order sections)")
    return [sig.bilinear(num, den, fs=fs)] + [tuple(np.asarray(x, float) for x in q) for q in biquads]


def filter_ss_continuous(p: ControllerParams):
    """(A, B, C, D) of H(s): the core and each section in series (default: tf2ss of H)."""
    if p.default_filter:
        return sig.tf2ss(*filter_tf(p))
    return _series_ss([_core_tf(p)] + _stage_s_sections(p))


def _series_ss(sections) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The sections (b, a) in series as one discrete state space, section by section
    (better conditioned than the product polynomial's companion form)."""
    A, B, C, D = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    for b, a in sections:
        Ak, Bk, Ck, Dk = sig.tf2ss(b, a)
        n, k = A.shape[0], Ak.shape[0]
        A = np.block([[A, np.zeros((n, k))], [Bk @ C, Ak]])
        B = np.vstack([B, Bk @ D])
        C = np.hstack([Dk @ C, Ck])
        D = Dk @ D
    return A, B, C, D


def lagrange_taps(delay_samples: float, order: int = LAGRANGE_ORDER) -> tuple[int, np.ndarray]:
    """Interpolation weights w over x[k-n0 … k-n0-order] for a delay of ``delay_samples``.

    The stencil is centred on the delay where the line allows it; at a node the weights
    are exact (one 1, the rest 0), so the line is continuous in the delay.
    """
    d = float(delay_samples)
    n0 = max(0, int(np.floor(d)) - (order - 1) // 2)
    nodes = n0 + np.arange(order + 1)
    w = np.ones(order + 1)
    for j in range(order + 1):
        for m in range(order + 1):
            if m != j:
                w[j] *= (d - nodes[m]) / (nodes[j] - nodes[m])
    return n0, w


def controller_ss(p: ControllerParams, n_taps: int | None = None):
    """Discrete state space of the whole controller, per actuator, stacked.

    Input: the actuators' sensor readings (m/s²); output: δF_ref (N). States: filter
    states, then the delay line holding past filter outputs. Returns (A, B, C, D).
    """
    if p.default_filter:
        Af, Bf, Cf, Df = sig.tf2ss(*filter_discrete(p))
    else:
        Af, Bf, Cf, Df = _series_ss(filter_sections(p))
    n0, w = lagrange_taps(p.delay_s / p.sample_time_s)
    L = n_taps or (n0 + len(w))
    if n0 + len(w) > L:
        raise ValueError(f"delay {p.delay_s} s needs {n0 + len(w)} taps, line has {L}")
    # delay line d_k = [v_{k-1}, …, v_{k-L}];  output uses v_{k-j} for j = n0 … n0+order
    nf = Af.shape[0]
    blocks = []
    for g, s in zip(p.gains_Ns_per_m, p.signs):
        A = np.zeros((nf + L, nf + L))
        B = np.zeros((nf + L, 1))
        C = np.zeros((1, nf + L))
        A[:nf, :nf], B[:nf, 0] = Af, Bf[:, 0]
        A[nf, :nf], B[nf, 0] = Cf[0], Df[0, 0]  # v_k enters the line
        for i in range(1, L):
            A[nf + i, nf + i - 1] = 1.0
        D = np.zeros((1, 1))
        for j, wj in zip(range(n0, n0 + len(w)), w):
            if j == 0:
                C[0, :nf] += wj * Cf[0]
                D[0, 0] += wj * Df[0, 0]
            else:
                C[0, nf + j - 1] += wj
        blocks.append((A, B, -s * g * C, -s * g * D))

    return (sla.block_diag(*[b[0] for b in blocks]), sla.block_diag(*[b[1] for b in blocks]),
            sla.block_diag(*[b[2] for b in blocks]), sla.block_diag(*[b[3] for b in blocks]))
