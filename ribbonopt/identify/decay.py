"""Modal frequency and damping from a free-decay record.

Two estimators, each with an uncertainty:

* :func:`log_decrement` — the paper's method: band-pass around the mode, logarithmic
  decrement Λ of successive peaks (a straight-line fit of ln|peak| against the peak
  count), ζ = Λ / 2π (the small-damping form the paper uses).
* :func:`damped_sine_fit` — a nonlinear least-squares fit (Levenberg–Marquardt, exact
  Jacobian in closed form) of a sum of damped sinusoids to the low-passed record; a
  covariance robust to correlated residuals (Newey–West) gives the confidence intervals.

:func:`analysis_window` chooses where to look: from the envelope's maximum (the impact or
release) to where the envelope sinks to three times the noise floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.signal as sig

__all__ = ["ModalEstimate", "analysis_window", "noise_in_band_rms", "log_decrement", "damped_sine_fit", "DecayError", "bandpass"]

Z95 = 1.959963984540054


class DecayError(ValueError):
    """The record cannot give the estimate asked for (too short, no decay, ...)."""


@dataclass(frozen=True)
class ModalEstimate:
    method: str
    frequency_hz: float
    frequency_ci95_hz: tuple[float, float]
    zeta: float
    zeta_ci95: tuple[float, float]
    window_s: tuple[float, float]
    amplitude: float
    n_cycles: float
    rms_residual: float = float("nan")

    def to_json(self) -> dict:
        from dataclasses import asdict

        d = asdict(self)
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def bandpass(y: np.ndarray, fs: float, f0: float, rel_width: float = 0.25, order: int = 4,
             band: tuple[float, float] | None = None) -> np.ndarray:
    lo, hi = band or (f0 * (1 - rel_width), f0 * (1 + rel_width))
    if hi >= 0.5 * fs:
        raise DecayError(f"the band around {f0:g} Hz reaches the Nyquist frequency {0.5 * fs:g} Hz")
    return sig.sosfiltfilt(_butter_bandpass(order, float(lo), float(hi), float(fs)), y)


@lru_cache(maxsize=256)
def _butter_bandpass(order: int, lo: float, hi: float, fs: float) -> np.ndarray:
    # the design costs as much as the filtering of a few thousand samples; modes reuse bands
    return sig.butter(order, [lo, hi], btype="bandpass", fs=fs, output="sos")


def _envelope(y: np.ndarray) -> np.ndarray:
    return np.abs(sig.hilbert(y))


def noise_in_band_rms(y: np.ndarray, fs: float, f0: float, rel_width: float = 0.25) -> float:
    """RMS of the broadband noise inside the band around f0: the median of the record's
    power spectral density (peaks occupy few bins) times the band's width."""
    f, P = sig.welch(y, fs=fs, nperseg=min(y.size, int(fs * 4)))
    keep = (f > 0.3) & (f < 0.45 * fs)
    return float(np.sqrt(np.median(P[keep]) * 2 * rel_width * f0)) if keep.any() else 0.0


def analysis_window(y_band: np.ndarray, fs: float, f0: float, *, noise_rms: float = 0.0,
                    floor_factor: float = 3.0) -> tuple[int, int]:
    """(start, stop) sample indices: from the envelope's maximum to where the smoothed
    envelope falls below ``floor_factor`` × the noise in the band (or the record's end),
    four periods clear of the band-pass filter's edges."""
    env = _envelope(y_band)
    w = max(1, int(round(fs / f0)))
    smooth = np.convolve(env, np.ones(w) / w, mode="same")
    cycle = int(round(fs / f0))
    # the zero-phase band-pass rings for a few of its time constants at both ends of the
    # record (about 1/bandwidth = 2/f0 each way): stay four periods clear of them
    edge = 4 * cycle
    if len(y_band) <= 2 * edge + 3 * cycle:
        edge = max(cycle // 2, (len(y_band) - 3 * cycle) // 2)
    start = edge + int(np.argmax(smooth[edge: max(edge + 1, len(smooth) - edge)]))
    start = min(start + cycle // 2, len(y_band) - 1)  # skip the filter's rise at an impact
    # the envelope of band-limited noise averages about 1.25 × its rms
    below = np.nonzero(smooth[start:] < floor_factor * 1.25 * noise_rms)[0]
    stop = start + (int(below[0]) if below.size else len(smooth) - start)
    stop = min(stop, len(y_band) - edge)
    return start, stop


def log_decrement(t: np.ndarray, y: np.ndarray, f0_hz: float, *, window: tuple[int, int] | None = None,
                  band: tuple[float, float] | None = None) -> ModalEstimate:
    """The paper's estimator around the mode near ``f0_hz`` (band: the band-pass edges, Hz)."""
    fs = 1.0 / float(np.median(np.diff(t)))
    yb = bandpass(y, fs, f0_hz, band=band)
    i0, i1 = window or analysis_window(yb, fs, f0_hz, noise_rms=noise_in_band_rms(y, fs, f0_hz))
    seg = yb[i0:i1]
    pk, _ = sig.find_peaks(seg, distance=max(1, int(0.6 * fs / f0_hz)))
    if pk.size < 3:
        raise DecayError(f"only {pk.size} peaks of the {f0_hz:g} Hz mode in the window "
                         f"{t[i0]:.2f}–{t[min(i1, len(t) - 1)]:.2f} s; at least 3 are needed")
    # refine each peak by a parabola through its neighbours
    amp, tp = [], []
    for p in pk:
        if 0 < p < len(seg) - 1:
            a, b, c = seg[p - 1], seg[p], seg[p + 1]
            d = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
            amp.append(b - 0.25 * (a - c) * d)
            tp.append(t[i0 + p] + d / fs)
    amp, tp = np.array(amp), np.array(tp)
    keep = amp > 0
    amp, tp = amp[keep], tp[keep]
    if amp.size < 3:
        raise DecayError("fewer than 3 positive peaks in the window")
    k = np.arange(amp.size)
    A = np.column_stack([np.ones_like(k, dtype=float), k])
    # var(ln a) ≈ σ²/a²: weight each peak by its amplitude, or the noisy tail flattens the line
    wts = amp / amp.max()
    Aw, bw = A * wts[:, None], np.log(amp) * wts
    coef, *_ = np.linalg.lstsq(Aw, bw, rcond=None)
    dof = max(1, amp.size - 2)
    s2 = float(np.sum((bw - Aw @ coef) ** 2)) / dof
    cov = s2 * np.linalg.inv(Aw.T @ Aw)
    lam, s_lam = -coef[1], math.sqrt(cov[1, 1])
    zeta, s_zeta = lam / (2 * math.pi), s_lam / (2 * math.pi)
    period = np.diff(tp)
    f = 1.0 / float(np.mean(period))
    s_f = f * float(np.std(period, ddof=1) / np.mean(period) / math.sqrt(period.size)) if period.size > 1 else float("nan")
    return ModalEstimate("log_decrement", f, (f - Z95 * s_f, f + Z95 * s_f), zeta,
                         (zeta - Z95 * s_zeta, zeta + Z95 * s_zeta), (float(t[i0]), float(t[min(i1, len(t) - 1)])),
                         float(amp[0]), float(amp.size - 1))


def _decimate(t: np.ndarray, y: np.ndarray, f_max: float, cutoff_hz: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    fs = 1.0 / float(np.median(np.diff(t)))
    q = max(1, int(fs // (8 * f_max)))
    if q == 1 and cutoff_hz is None:
        return t, y
    cut = min(0.8 * fs / (2 * q), cutoff_hz or 3 * f_max, 0.45 * fs)
    sos = sig.butter(8, cut, fs=fs, output="sos")
    yf = sig.sosfiltfilt(sos, y)
    return t[::q], yf[::q]


def _model_and_jacobian(th: np.ndarray, t: np.ndarray, jacobian: bool = True):
    """Sum of damped sinusoids and offset, θ = (a, b, f, ζ) per mode then the offset; the
    Jacobian in closed form (exact, no differencing), (samples, parameters)."""
    nm = (th.size - 1) // 4
    y = np.full(t.size, th[-1])
    J = np.empty((t.size, th.size)) if jacobian else None
    for m in range(nm):
        a, b, f, z = th[4 * m:4 * m + 4]
        w = 2 * math.pi * f
        r = math.sqrt(max(1 - z * z, 1e-12))
        wd = w * r
        E = np.exp(-z * w * t)
        C, S = np.cos(wd * t), np.sin(wd * t)
        P, Q = a * C + b * S, b * C - a * S  # the oscillation and its quadrature
        y += E * P
        if jacobian:
            J[:, 4 * m] = E * C
            J[:, 4 * m + 1] = E * S
            J[:, 4 * m + 2] = 2 * math.pi * t * E * (-z * P + r * Q)
            J[:, 4 * m + 3] = w * t * E * (-P - (z / r) * Q)
    if jacobian:
        J[:, -1] = 1.0
    return y, J


def damped_sine_fit(t: np.ndarray, y: np.ndarray, f0_hz, *, window: tuple[int, int] | None = None,
                    zeta0=None, max_iter: int = 60, lowpass_hz: float | None = None) -> list[ModalEstimate]:
    """Fit damped sinusoids near the frequencies ``f0_hz`` (one or several) in the window
    (default: chosen on the first mode) of the record low-passed (zero phase, 8th order)
    at ``lowpass_hz`` (default 3 × the highest frequency). Returns one estimate per mode."""
    f0 = np.atleast_1d(np.asarray(f0_hz, float))
    fs = 1.0 / float(np.median(np.diff(t)))
    if window is None:
        window = analysis_window(bandpass(y, fs, float(f0[0])), fs, float(f0[0]),
                                 noise_rms=noise_in_band_rms(y, fs, float(f0[0])))
    i0, i1 = window
    if i1 - i0 < 8 or (t[min(i1, len(t) - 1)] - t[i0]) * f0.min() < 1.0:
        raise DecayError(f"the window {t[i0]:.2f}–{t[min(i1, len(t) - 1)]:.2f} s holds less than one period of {f0.min():g} Hz")
    # low-pass the whole record, then cut the window: the filter's edges stay outside it
    tdec, ydec = _decimate(t, y, float(f0.max()) * 1.3, lowpass_hz)
    keep = (tdec >= t[i0]) & (tdec <= t[min(i1, len(t) - 1)])
    td, yd = tdec[keep] - t[i0], ydec[keep]
    nm = f0.size
    # start: log decrement per mode for ζ, a linear least-squares fit for the amplitudes
    z0 = np.atleast_1d(zeta0) if zeta0 is not None else np.array(
        [max(1e-4, _safe_logdec(t, y, fm, window)) for fm in f0])
    cols = []
    for fm, zm in zip(f0, z0):
        w = 2 * math.pi * fm
        e = np.exp(-zm * w * td)
        cols += [e * np.cos(w * td), e * np.sin(w * td)]
    cols.append(np.ones_like(td))
    ab = np.linalg.lstsq(np.column_stack(cols), yd, rcond=None)[0]
    th = np.concatenate([np.r_[ab[2 * m], ab[2 * m + 1], f0[m], z0[m]] for m in range(nm)] + [[ab[-1]]])
    def Rf(theta):
        return _model_and_jacobian(theta, td, jacobian=False)[0] - yd

    def RJ(theta):  # the residual and its Jacobian from one evaluation of the exponentials
        y_model, Jm = _model_and_jacobian(theta, td)
        return y_model - yd, Jm
    lam = 1e-3
    r, Jm = RJ(th)
    cost = float(np.sum(r ** 2))
    improved = False
    for it in range(max_iter):
        if it:
            r, Jm = RJ(th)
        H = Jm.T @ Jm
        g = Jm.T @ r
        improved = False
        for _ in range(12):
            step = np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-12), -g)
            th_try = th + step
            if np.all(np.abs(th_try[3:-1:4]) < 0.9):
                with np.errstate(over="ignore", invalid="ignore"):
                    c_try = float(np.sum(np.asarray(Rf(th_try)) ** 2))
                if np.isfinite(c_try) and c_try < cost:
                    th, lam, improved = th_try, max(lam / 3, 1e-9), True
                    done = cost - c_try <= 1e-11 * cost  # parameters then settled to ~3e-6 relative
                    cost = c_try
                    break
            lam *= 4
        if not improved or done:
            break
    if improved:  # else r and Jm are still those of θ
        r, Jm = RJ(th)
    dof = max(1, r.size - th.size)
    s2 = float(r @ r) / dof
    cov = _hac_covariance(Jm, r, dof)
    out = []
    for m in range(nm):
        f, z = th[4 * m + 2], th[4 * m + 3]
        sf, sz = math.sqrt(max(cov[4 * m + 2, 4 * m + 2], 0)), math.sqrt(max(cov[4 * m + 3, 4 * m + 3], 0))
        amp = math.hypot(th[4 * m], th[4 * m + 1])
        out.append(ModalEstimate("damped_sine_fit", float(f), (f - Z95 * sf, f + Z95 * sf), float(z),
                                 (z - Z95 * sz, z + Z95 * sz), (float(t[i0]), float(t[min(i1, len(t) - 1)])),
                                 amp, float(f * td[-1]), math.sqrt(s2)))
    return out


def _hac_covariance(J: np.ndarray, r: np.ndarray, dof: int) -> np.ndarray:
    """Parameter covariance robust to correlated residuals (Newey–West, Bartlett weights).

    Filtering and decimation colour the noise, so σ²(JᵀJ)⁻¹ would be too optimistic. The
    lag window reaches twice the lag where the residuals' autocorrelation first falls
    below 0.05.
    """
    n = r.size
    rc = r - r.mean()
    ac = np.correlate(rc, rc, mode="full")[n - 1:] / (rc @ rc if rc @ rc > 0 else 1.0)
    small = np.nonzero(np.abs(ac[1:]) < 0.05)[0]
    L = int(min(n // 4, 2 * (int(small[0]) + 1 if small.size else n // 4)))
    g = J * r[:, None]
    S = g.T @ g
    for lag in range(1, L + 1):
        w = 1.0 - lag / (L + 1)
        G = g[lag:].T @ g[:-lag]
        S += w * (G + G.T)
    S *= n / dof
    Hinv = np.linalg.pinv(J.T @ J)
    return Hinv @ S @ Hinv


def _safe_logdec(t, y, f, window) -> float:
    try:
        return log_decrement(t, y, f).zeta
    except DecayError:
        return 0.01
