"""The spectral matrix of a multi-channel record and its singular values (FDD).

All channels together: at every frequency the cross-spectral matrix G(f) (Welch, Hann
window, half overlap) and its singular values; a mode shows as a peak of the first,
its shape as the first singular vector there (frequency domain decomposition, Brincker
et al. 2001). The peaks are a second opinion beside SSI and the picture in the report;
with the resolution of a few-second record FDD gives no damping, so none is claimed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal as sig

__all__ = ["SpectralMatrix", "spectral_matrix", "SpectralPeak", "fdd_peaks", "decimate_to_band", "mains_lines"]


@dataclass(frozen=True)
class SpectralMatrix:
    """Singular values of the cross-spectral matrix.

    f_hz : (nf,) frequencies (Hz) inside the analysed band.
    singular_values : (nf, channels), descending, (m/s²)²/Hz.
    first_vectors : (nf, channels) complex, the first singular vector at each frequency.
    resolution_hz : the Welch bin width; averages : segments averaged.
    """

    f_hz: np.ndarray
    singular_values: np.ndarray
    first_vectors: np.ndarray
    resolution_hz: float
    averages: int


@dataclass(frozen=True)
class SpectralPeak:
    frequency_hz: float
    height: float  # first singular value at the peak
    prominence_db: float
    shape: np.ndarray  # (channels,) real, largest component +1


def decimate_to_band(y: np.ndarray, fs: float, f_hi: float) -> tuple[np.ndarray, float]:
    """Zero-phase low-pass and down-sample so that the sample rate is at least 4 × f_hi
    (the SSI and FDD work on the band, not on the hammer's kilohertz)."""
    q = max(1, int(fs // (4 * f_hi)))
    if q == 1:
        return y, fs
    sos = sig.butter(8, 0.8 * fs / (2 * q), fs=fs, output="sos")
    return sig.sosfiltfilt(sos, y, axis=0)[::q], fs / q


def spectral_matrix(y: np.ndarray, fs: float, band_hz: tuple[float, float], *, resolution_hz: float | None = None) -> SpectralMatrix:
    """Welch cross-spectral matrix of ``y`` (n, channels) in the band; the resolution
    defaults to an eighth of the record (at least 8 averages with half overlap) but no
    coarser than 1 % of the band's lower edge where the record is long enough."""
    n, m = y.shape
    want = resolution_hz or max(0.01 * band_hz[0], 8.0 / (n / fs) * 0.5)
    nper = min(n, 1 << int(math.ceil(math.log2(max(16, fs / want)))))
    step = nper // 2
    frames = np.lib.stride_tricks.sliding_window_view(y, nper, axis=0)[::step]  # (segments, channels, nper)
    win = sig.windows.hann(nper, sym=False)
    X = np.fft.rfft((frames - frames.mean(axis=-1, keepdims=True)) * win, axis=-1)
    f = np.fft.rfftfreq(nper, 1.0 / fs)
    keep = (f >= band_hz[0]) & (f <= band_hz[1])
    X = X[:, :, keep]
    scale = 2.0 / (fs * np.sum(win**2) * frames.shape[0])
    G = np.einsum("sif,sjf->fij", X, X.conj()) * scale
    U, S, _ = np.linalg.svd(G)
    return SpectralMatrix(f[keep], S, U[:, :, 0], fs / nper, int(frames.shape[0]))


def _real_shape(v: np.ndarray) -> np.ndarray:
    k = int(np.argmax(np.abs(v)))
    r = np.real(v * np.exp(-1j * np.angle(v[k])))
    return r / r[k]


def fdd_peaks(spec: SpectralMatrix, *, min_prominence_db: float = 6.0, exclude_hz=()) -> list[SpectralPeak]:
    """Peaks of the first singular value that stand ``min_prominence_db`` above their
    surroundings; lines at ``exclude_hz`` (mains) are not modes."""
    if spec.f_hz.size < 5:
        return []
    s1 = 10 * np.log10(np.maximum(spec.singular_values[:, 0], 1e-300))
    pk, props = sig.find_peaks(s1, prominence=min_prominence_db, distance=2)
    out = []
    df = spec.resolution_hz
    for k, prom in zip(pk, props["prominences"]):
        if any(abs(spec.f_hz[k] - e) <= 2 * df for e in exclude_hz):
            continue
        # parabolic refinement of the peak on the dB curve
        d = 0.0
        if 0 < k < s1.size - 1:
            a, b, c = s1[k - 1:k + 2]
            den = a - 2 * b + c
            d = 0.5 * (a - c) / den if den != 0 else 0.0
        out.append(SpectralPeak(float(spec.f_hz[k] + d * df), float(spec.singular_values[k, 0]), float(prom),
                                _real_shape(spec.first_vectors[k])))
    return out


def mains_lines(f_lo: float, f_hi: float, mains_hz: float | None = None) -> list[float]:
    """The mains frequencies and harmonics inside a band (50 and 60 Hz unless one is given)."""
    bases = (mains_hz,) if mains_hz else (50.0, 60.0)
    return sorted({b * h for b in bases for h in range(1, 40) if f_lo <= b * h <= f_hi})
