"""Where a record's impacts are, whether it starts with a release, and how loud its noise is
(what kind of record it is: :mod:`~ribbonopt.identify.classify`).

* **Impacts** (hammer, heel drop): the high-passed record, each channel scaled by its
  median level, jumps within 10 ms to at least six times its rms over the preceding
  0.3 s, and the band-limited response over the next second stands 10 dB above the
  band-limited level before. Hits closer than 0.25 s (a bouncing hammer) are one impact.
  A DC step is broadband too, but excites nothing in the band, so the second test
  refuses it.
* **Release**: no impact, but the band level peaks in the first 30 % of the record and
  the tenth after the peak stands 10 dB above the last quarter (a sandbag released, a
  person stopping).
* **Noise floor in a band**: the band-passed rms before the first impact where 0.5 s of
  quiet exists; else the noise density of the record's last quarter around the band,
  the found modes' spectral lines taken out (:func:`noise_floor`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal as sig
from scipy.ndimage import maximum_filter1d, uniform_filter1d

__all__ = ["Excitation", "detect_impacts", "detect_release", "noise_floor", "band_rms_envelope"]


@dataclass(frozen=True)
class Excitation:
    kind: str  # "hammer", "release", "forced" (a free tail may follow) or "ambient"
    onsets: tuple[int, ...]  # sample index of each impact (or the release)
    peaks_m_per_s2: tuple[float, ...]  # largest |acceleration| over the channels within 20 ms of each onset
    fs: float

    @property
    def times_s(self) -> tuple[float, ...]:
        return tuple(i / self.fs for i in self.onsets)


def _highpass(y: np.ndarray, fs: float, f: float) -> np.ndarray:
    sos = sig.butter(2, f, btype="highpass", fs=fs, output="sos")
    return sig.sosfiltfilt(sos, y, axis=0)


def band_rms_envelope(x: np.ndarray, fs: float, band: tuple[float, float], window_s: float) -> np.ndarray:
    hi = min(band[1], 0.45 * fs)
    sos = sig.butter(4, [band[0], hi], btype="bandpass", fs=fs, output="sos")
    xb = sig.sosfiltfilt(sos, x, axis=0)
    w = max(1, int(window_s * fs))
    return np.sqrt(uniform_filter1d(xb**2, w, axis=0, mode="nearest"))


def detect_impacts(y: np.ndarray, fs: float, band: tuple[float, float]) -> tuple[list[int], list[float]]:
    """Sample index and peak |acceleration| (within 20 ms) of every impulse in y (n, channels)."""
    n = y.shape[0]
    yh = _highpass(y, fs, max(0.5 * band[0], 0.05))
    scale = np.median(np.abs(yh), axis=0)
    scale[scale == 0] = 1.0
    e = np.max(np.abs(yh) / scale[None, :], axis=1)
    w_on = max(1, int(0.01 * fs))
    w_pre = max(4, int(0.3 * fs))
    env = maximum_filter1d(e, w_on, origin=-(w_on // 2))  # max over the next 10 ms
    c = np.concatenate([[0.0], np.cumsum(e * e)])
    idx = np.arange(n)
    lo = np.clip(idx - w_pre, 0, n)
    pre = np.sqrt((c[idx] - c[lo]) / np.maximum(idx - lo, 1))
    cand = (idx >= w_pre) & (env > 6 * pre) & (pre > 0)
    # band-limited level: 1 s after against 0.3 s before
    band_env = np.sqrt(np.sum(band_rms_envelope(yh, fs, band, 0.3) ** 2, axis=1))
    onsets, peaks = [], []
    starts = np.flatnonzero(cand & ~np.concatenate([[False], cand[:-1]]))
    for s in starts:
        s = int(s + np.argmax(e[s:s + w_on + 1] > 6 * pre[s]))  # the window looked ahead: the first loud sample
        if onsets and s - onsets[-1] < 0.25 * fs:
            continue
        before = band_env[max(0, s - int(0.2 * fs))]
        after = np.max(band_env[s:min(n, s + int(1.0 * fs))])
        if after < 10 ** (10 / 20) * before:
            continue  # broadband but nothing rings in the band: a DC step or a spike
        onsets.append(int(s))
        peaks.append(float(np.max(np.abs(y[s:min(n, s + int(0.02 * fs))]))))
    return onsets, peaks


def detect_release(y: np.ndarray, fs: float, band: tuple[float, float]) -> tuple[int, float] | None:
    """(sample, peak) of a release: the band level peaks in the first 30 % of the record and
    the tenth of the record after the peak stands 10 dB above its last quarter (single 1 s
    windows of a stationary response scatter by more than 10 dB, so whole stretches are
    compared); None otherwise."""
    n = y.shape[0]
    yh = _highpass(y, fs, max(0.5 * band[0], 0.05))
    env1 = np.sqrt(np.sum(band_rms_envelope(yh, fs, band, 1.0) ** 2, axis=1))
    edge = int(min(1.0 * fs, n // 10))
    body = env1[edge:n - edge] if n > 2 * edge + 2 else env1
    kmax = int(np.argmax(body)) + (edge if n > 2 * edge + 2 else 0)
    if kmax < 0.3 * n:
        early = np.sqrt(np.mean(env1[kmax:kmax + max(1, n // 10)] ** 2))
        late = np.sqrt(np.mean(env1[-max(1, n // 4):] ** 2))
        if early > 10 ** (10 / 20) * late:
            return kmax, float(np.max(np.abs(y[kmax])))
    return None


def noise_floor(x: np.ndarray, x_band: np.ndarray, fs: float, exc: Excitation, band: tuple[float, float],
                mode_hz=()) -> tuple[float, str]:
    """RMS of the noise in a band (m/s²) and where it was taken.

    Before the first impact where 0.5 s of quiet exists: the band-passed rms there. The
    zero-phase band-pass smears an impact backwards by a few of its time constants (about
    1/bandwidth), so that part ends 6/bandwidth before the impact. Otherwise from the
    record's last quarter, where lightly damped modes still ring: its spectrum with the
    found modes' lines taken out gives the noise density around the band, times the band's
    width.
    """
    bw = band[1] - band[0]
    if exc.onsets:
        first = exc.onsets[0] - int(max(0.05, 6.0 / bw) * fs)
        if first >= 0.6 * fs:
            return float(np.sqrt(np.mean(x_band[int(0.1 * fs):first] ** 2))), "before the first impact"
    tail = x[-max(int(0.25 * x.size), 16):]
    nper = max(16, tail.size // 4)
    f, P = sig.welch(tail, fs=fs, nperseg=nper)
    df = f[1] - f[0]
    near = (f >= 0.5 * band[0]) & (f <= min(2 * band[1], 0.45 * fs))
    for fm in mode_hz:
        near &= np.abs(f - fm) > 3 * df
    if near.sum() < 3:
        near = f > 0
    return float(np.sqrt(np.median(P[near]) * bw)), "the record's last quarter (spectrum without the modes' lines)"
