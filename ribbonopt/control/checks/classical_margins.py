"""Classical margins of the sampled loop from its frequency response (Bode, Nyquist).

The loop is G(e^{iω}): applied force change → commanded force change, positive feedback
(:func:`~ribbonopt.control.checks.certify.loop_frequency_response`); the closed loop is unstable
where 1 − γ e^{−iωΔ} G = 0. Plotted as L = −G, the usual negative-feedback loop, so the
critical point is −1 and the phase margin is measured from −180°:

* a **gain margin** at every phase crossover (G real and positive): γ = 1/G there, the
  factor on the gain that puts a pole on the unit circle (> 1: an increase; < 1: the
  gain may not fall that far);
* a **phase margin** and **delay margins** at every gain crossover (|G| = 1): the extra
  loop delay Δ⁺ = (∠G mod 2π)/ω and the reduction Δ⁻ = (−∠G mod 2π)/ω that rotate G
  onto +1.

These are the **margins to instability** (a pole on the unit circle); the margins of
:mod:`ribbonopt.control.checks.margins` are the **margins to the floor** (every mode's damping
kept above its floor), the smaller of the two. Its eigenvalue scans to zero damping give
the same first crossings as this frequency response by another route (tested), and
python-control's ``margin`` of ``ro.control_loops(...).open`` gives :meth:`LoopMargins.
nearest_gain_margin` and :meth:`~LoopMargins.nearest_phase_margin` (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.control.checks.certify import frequency_grid, loop_frequency_response
from ribbonopt.control.plant.sampled import SampledPlant
from ribbonopt.control.loop.structure import ControllerParams

__all__ = ["LoopMargins", "loop_margins"]


@dataclass(frozen=True)
class LoopMargins:
    """Gain, phase and delay margins of one scenario's sampled loop at each of its crossovers
    (Hz), with the loop G on the frequency grid (rad/sample) they were read from."""

    w_rad_per_sample: np.ndarray
    G: np.ndarray  # positive-feedback loop on the grid
    Ts: float
    gain_crossover_hz: np.ndarray
    phase_margin_deg: np.ndarray  # 180° + ∠L at each gain crossover, in (−180, 180]
    delay_margin_s: np.ndarray  # extra delay to instability from each gain crossover
    less_delay_margin_s: np.ndarray
    phase_crossover_hz: np.ndarray
    gain_margin: np.ndarray  # 1/G at each phase crossover

    @property
    def min_delay_margin_s(self) -> float:
        """The least extra loop delay (s) that puts a pole on the unit circle; inf without a gain crossover."""
        return float(self.delay_margin_s.min()) if self.delay_margin_s.size else float("inf")

    @property
    def min_less_delay_margin_s(self) -> float:
        """The least cut of the loop delay (s) that puts a pole on the unit circle; inf without a
        gain crossover."""
        return float(self.less_delay_margin_s.min()) if self.less_delay_margin_s.size else float("inf")

    @property
    def gain_margin_up(self) -> float:
        """The least factor > 1 on the gain that puts a pole on the unit circle; inf if none does."""
        up = self.gain_margin[self.gain_margin > 1]
        return float(up.min()) if up.size else float("inf")

    @property
    def gain_margin_down(self) -> float:
        """The factor < 1 nearest 1 that puts a pole on the unit circle (the gain must stay above
        it); 0 when no cut of the gain does."""
        dn = self.gain_margin[self.gain_margin < 1]
        return float(dn.max()) if dn.size else 0.0

    def nearest_gain_margin(self) -> tuple[float, float]:
        """(γ, Hz) of the phase crossover whose gain margin is nearest 1 (up or down): the
        least change of gain that destabilises; python-control's ``margin`` reports it."""
        if not self.gain_margin.size:
            return float("inf"), float("nan")
        i = int(np.argmin(np.abs(np.log(self.gain_margin))))
        return float(self.gain_margin[i]), float(self.phase_crossover_hz[i])

    def nearest_phase_margin(self) -> tuple[float, float]:
        """(degrees, Hz) of the gain crossover whose phase margin is nearest 0° (python-control's)."""
        if not self.phase_margin_deg.size:
            return float("inf"), float("nan")
        i = int(np.argmin(np.abs(self.phase_margin_deg)))
        return float(self.phase_margin_deg[i]), float(self.gain_crossover_hz[i])

    def to_json(self) -> dict:
        """The margins as an entry of ``tuning.json``'s ``loop_margins``: delays in ms, frequencies in
        Hz, None where a margin is infinite or there is no crossover."""
        f = lambda v: None if not np.isfinite(v) else float(v)  # noqa: E731
        (gm, gm_hz), (pm, pm_hz) = self.nearest_gain_margin(), self.nearest_phase_margin()
        return {"gain_margin": f(gm), "gain_margin_hz": f(gm_hz), "phase_margin_deg": f(pm),
                "phase_margin_hz": f(pm_hz),
                "gain_margin_up": f(self.gain_margin_up), "gain_margin_down": f(self.gain_margin_down) or None,
                "delay_margin_ms": f(1e3 * self.min_delay_margin_s),
                "less_delay_margin_ms": f(1e3 * self.min_less_delay_margin_s),
                "gain_crossovers": [{"hz": float(h), "phase_margin_deg": float(p), "delay_margin_ms": 1e3 * float(d),
                                     "less_delay_margin_ms": 1e3 * float(e)}
                                    for h, p, d, e in zip(self.gain_crossover_hz, self.phase_margin_deg,
                                                          self.delay_margin_s, self.less_delay_margin_s)],
                "phase_crossovers": [{"hz": float(h), "gain_margin": float(g)}
                                     for h, g in zip(self.phase_crossover_hz, self.gain_margin)]}


def _crossings(w, y):
    """Where y changes sign between grid points: (i, t) with the zero at w[i] + t (w[i+1] − w[i])."""
    i = np.nonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    t = y[i] / (y[i] - y[i + 1])
    return i, t


def loop_margins(sp: SampledPlant, params: ControllerParams, n: int = 20000) -> LoopMargins:
    """The classical margins of the loop ``params`` closes on ``sp`` (its first input and output:
    the reduced loop's), read off ``n`` points of
    :func:`~ribbonopt.control.checks.certify.frequency_grid`, crossings interpolated between them."""
    w = frequency_grid(sp, n)
    G = loop_frequency_response(sp, params, w)
    Ts = sp.Ts
    # gain crossovers: |G| = 1
    i, t = _crossings(w, np.log(np.abs(G)))
    wc = w[i] + t * (w[i + 1] - w[i])
    Gc = np.exp(np.log(G[i]) + t * (np.log(G[i + 1]) - np.log(G[i])))  # log-linear between the points
    ang = np.angle(Gc)
    omega = wc / Ts
    delay = np.mod(ang, 2 * np.pi) / omega
    less = np.mod(-ang, 2 * np.pi) / omega
    pm = np.degrees(ang)  # 180° + ∠L with L = −G: the angle of G itself
    # phase crossovers: G real positive (Im G changes sign where Re G > 0)
    j, s = _crossings(w, G.imag)
    re = G.real[j] + s * (G.real[j + 1] - G.real[j])
    keep = re > 0
    wp = (w[j] + s * (w[j + 1] - w[j]))[keep]
    return LoopMargins(w, G, Ts, wc / (2 * np.pi * Ts), pm, delay, less, wp / (2 * np.pi * Ts), 1.0 / re[keep])
