"""Frequency-domain decomposition with half-power damping (``method = "fdd"``): the
classical peak-picking estimator, kept as simple as it is in the textbooks so that it
is a real second method and not a copy of SSI.

Each peak of the first singular value of the cross-spectral matrix is a mode: its
frequency is the (parabolically refined) peak, its shape the first singular vector
there, and its damping comes from the half-power points of the singular value,
ζ = (f₂ − f₁) / (2 f₀) (for a lightly damped mode the power spectrum of its response
falls to half its peak at f₀ (1 ± ζ)). The points are interpolated linearly between
bins. The Hann window widens a peak by about 1.5 bins, so a peak narrower than
:data:`MIN_BINS` bins is not given a damping (the record is too short for it).

Intervals (95 %) add the bin width to the scatter of a Welch estimate of K averages,
whose relative standard deviation is 1/√K. On a Lorentzian peak of half-power width W
that moves each half-power point by about (W/2)/√K, and the half level itself (half the
peak, which scatters as much) by as much again, so σ(W) ≈ W √(1.5/K) and σ(f₀) ≈
(W/2)/√K. This is an approximation (neighbouring bins are correlated, the peak is not
quite Lorentzian); SSI (``method = "ssi"``) gives intervals from blocks of the record.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.identify.spectra import SpectralMatrix, SpectralPeak

__all__ = ["HalfPowerMode", "half_power_modes", "MIN_BINS"]

#: Half-power bandwidth, in bins, below which the window's own width dominates.
MIN_BINS = 4.0


@dataclass(frozen=True)
class HalfPowerMode:
    frequency_hz: float
    zeta: float  # nan with a ``problem``
    frequency_ci95_hz: tuple[float, float]
    zeta_ci95: tuple[float, float]
    shape: np.ndarray
    problem: str = ""


def _crossing(f, s, k, half, step) -> float | None:
    j = k
    while 0 <= j + step < s.size and s[j + step] > half:
        j += step
    if not 0 <= j + step < s.size:
        return None
    a, b = s[j], s[j + step]  # a > half >= b
    return float(f[j] + (f[j + step] - f[j]) * (a - half) / (a - b))


def half_power_modes(spec: SpectralMatrix, peaks: list[SpectralPeak]) -> list[HalfPowerMode]:
    f, s1, df = spec.f_hz, spec.singular_values[:, 0], spec.resolution_hz
    out = []
    for p in peaks:
        k = int(np.argmin(np.abs(f - p.frequency_hz)))
        half = 0.5 * s1[k]
        f1, f2 = _crossing(f, s1, k, half, -1), _crossing(f, s1, k, half, +1)
        fci = (p.frequency_hz - 0.5 * df, p.frequency_hz + 0.5 * df)
        if f1 is None or f2 is None:
            out.append(HalfPowerMode(p.frequency_hz, float("nan"), fci, (float("nan"),) * 2, p.shape,
                                     "a half-power point lies outside the analysed band"))
            continue
        width = f2 - f1
        if width < MIN_BINS * df:
            out.append(HalfPowerMode(p.frequency_hz, float("nan"), fci, (float("nan"),) * 2, p.shape,
                                     f"the peak is {width / df:.1f} bins wide at half power (at least {MIN_BINS:g} "
                                     f"needed at Δf = {df:.3g} Hz): give a longer record for its damping"))
            continue
        zeta = width / (2 * p.frequency_hz)
        K = max(spec.averages, 1)
        df0 = 0.5 * df + 1.96 * 0.5 * width / np.sqrt(K)
        dz = (np.sqrt(2) * 0.5 * df + 1.96 * width * np.sqrt(1.5 / K)) / (2 * p.frequency_hz)
        out.append(HalfPowerMode(p.frequency_hz, float(zeta), (p.frequency_hz - df0, p.frequency_hz + df0),
                                 (float(max(zeta - dz, 0.0)), float(zeta + dz)), p.shape))
    return out
