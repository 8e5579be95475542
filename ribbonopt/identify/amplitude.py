"""Frequency and damping as functions of amplitude, from sliding windows of one decay.

Real bridges soften or stiffen: their frequency drifts by a few per cent while the
response decays, and one constant-frequency fit then reports an interval far narrower
than the drift. Here the band-passed decay's analytic signal (Hilbert) is cut into
windows of ``cycles`` periods (half overlapping); in each, straight lines through the
unwrapped phase and the log envelope give ω and σ, so f = ω/2π and ζ = σ/√(σ² + ω²), at
the window's mean amplitude a. A trend of f (or ζ) against a is significant when the
straight line through (a, f) has a slope t-statistic above 4 and changes f by more than
0.3 % (ζ by more than 15 %) over the amplitudes seen; each window is weighted by its
amplitude, since noise moves a window's estimate by about σ_noise / a.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal as sig

__all__ = ["AmplitudeDependence", "amplitude_dependence"]


@dataclass(frozen=True)
class AmplitudeDependence:
    amplitude_m_per_s2: np.ndarray  # (k,) window mean envelope
    frequency_hz: np.ndarray  # (k,)
    zeta: np.ndarray  # (k,)
    t_s: np.ndarray  # (k,) window centres
    frequency_drifts: bool
    zeta_drifts: bool

    @property
    def frequency_range_hz(self) -> tuple[float, float]:
        return float(np.min(self.frequency_hz)), float(np.max(self.frequency_hz))

    @property
    def zeta_range(self) -> tuple[float, float]:
        return float(np.min(self.zeta)), float(np.max(self.zeta))

    def to_json(self) -> dict:
        return {"amplitude_m_per_s2": self.amplitude_m_per_s2.tolist(), "frequency_hz": self.frequency_hz.tolist(),
                "zeta": self.zeta.tolist(), "t_s": self.t_s.tolist(), "frequency_drifts": self.frequency_drifts,
                "zeta_drifts": self.zeta_drifts}


def _trend(a: np.ndarray, v: np.ndarray, rel: float) -> bool:
    if a.size < 4 or np.ptp(a) == 0:
        return False
    # noise moves a window's estimate by about σ/a: weight each window by its amplitude
    A = np.column_stack([np.ones_like(a), a]) * a[:, None]
    coef, *_ = np.linalg.lstsq(A, v * a, rcond=None)
    r = v * a - A @ coef
    s2 = float(r @ r) / max(1, a.size - 2)
    cov = s2 * np.linalg.inv(A.T @ A)
    tstat = abs(coef[1]) / math.sqrt(cov[1, 1]) if cov[1, 1] > 0 else math.inf
    change = abs(coef[1]) * np.ptp(a) / abs(np.mean(v))
    return bool(tstat > 4 and change > rel)


def amplitude_dependence(t: np.ndarray, x_band: np.ndarray, f0_hz: float, window: tuple[int, int], *,
                         noise_rms: float, cycles: float = 6.0) -> AmplitudeDependence | None:
    """Sliding-window f and ζ over the decay window of a band-passed channel; None when
    the window holds fewer than three windows of ``cycles`` periods above 10 × the noise."""
    fs = 1.0 / float(t[1] - t[0])
    i0, i1 = window
    z = sig.hilbert(x_band[i0:i1])
    env = np.abs(z)
    ph = np.unwrap(np.angle(z))
    w = int(round(cycles * fs / f0_hz))
    if w < 8:
        return None
    rows = []
    # the analytic signal is unreliable within half a window of the segment's end
    for s in range(0, env.size - w - w // 2 + 1, max(1, w // 2)):
        e = env[s:s + w]
        a = float(np.exp(np.mean(np.log(np.maximum(e, 1e-300)))))
        if a < 10 * noise_rms or (rows and a > 1.1 * rows[-1][0]):
            break  # into the noise, or something else (the next impact) arrives
        tt = (np.arange(w) - 0.5 * w) / fs
        om = np.polyfit(tt, ph[s:s + w], 1)[0]
        sg = -np.polyfit(tt, np.log(np.maximum(e, 1e-300)), 1)[0]
        rows.append((a, om / (2 * math.pi), sg / math.hypot(sg, om), t[i0 + s + w // 2]))
    if len(rows) < 3:
        return None
    R = np.array(rows)
    return AmplitudeDependence(R[:, 0], R[:, 1], R[:, 2], R[:, 3], _trend(R[:, 0], R[:, 1], 0.003),
                               _trend(R[:, 0], R[:, 2], 0.15))
