"""Comfort and actuator assessment of a simulated time history."""

from __future__ import annotations

import numpy as np

from ribbonopt.codes import CodeOptions, verdict
from ribbonopt.codes.hivoss import COMFORT_LIMITS_M_PER_S2
from ribbonopt.codes.hivoss import hivoss_class as comfort_class

__all__ = ["comfort_class", "running_rms", "assess", "COMFORT_LIMITS_M_PER_S2"]


def running_rms(a: np.ndarray, window_samples: int) -> np.ndarray:
    """RMS over a trailing window (the first window−1 samples use what exists)."""
    c = np.concatenate([[0.0], np.cumsum(np.asarray(a, float) ** 2)])
    k = np.arange(1, a.size + 1)
    lo = np.maximum(0, k - window_samples)
    return np.sqrt((c[k] - c[lo]) / (k - lo))


def assess(t: np.ndarray, a_mid: np.ndarray, Ts: float, *, threshold_m_per_s2: float = 0.5,
           code: CodeOptions = CodeOptions()) -> dict:
    """Peak and 1 s rms of the midspan acceleration, the HiVoSS comfort class (always, for
    comparison) and the verdict of the problem's design code."""
    peak = float(np.max(np.abs(a_mid))) if a_mid.size else 0.0
    rms1 = running_rms(a_mid, max(1, int(round(1.0 / Ts))))
    return {"peak_acceleration_m_per_s2": peak, "max_rms_1s_m_per_s2": float(rms1.max()) if rms1.size else 0.0,
            "comfort_class": comfort_class(peak),
            "time_above_threshold_s": float(np.sum(np.abs(a_mid) > threshold_m_per_s2) * Ts),
            "threshold_m_per_s2": threshold_m_per_s2, "verdict": verdict(code, peak)}
