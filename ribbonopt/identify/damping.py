"""Modal damping and frequencies from free-decay records, channel by channel.

For each channel the spectrum shows which of the model's modes the record carries (a
peak within ±20 % of the model frequency standing 10× above the local floor); each such
mode gets both estimators of :mod:`ribbonopt.identify.decay` in its own window. A mode
that is there but cannot be estimated (too short, no decay) is reported, not dropped
silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal as sig

from ribbonopt.errors import ProblemError
from ribbonopt.identify.decay import (DecayError, ModalEstimate, analysis_window, bandpass, damped_sine_fit,
                                     log_decrement, noise_in_band_rms)
from ribbonopt.identify.records import Record

__all__ = ["ChannelDamping", "detect_modes", "identify_damping", "ModeResult"]


@dataclass(frozen=True)
class ModeResult:
    mode: int  # 1-based model mode
    model_hz: float
    peak_hz: float
    log_decrement: ModalEstimate | None
    fit: ModalEstimate | None
    problem: str = ""

    def to_json(self) -> dict:
        return {"mode": self.mode, "model_hz": self.model_hz, "peak_hz": self.peak_hz,
                "log_decrement": None if self.log_decrement is None else self.log_decrement.to_json(),
                "damped_sine_fit": None if self.fit is None else self.fit.to_json(), "problem": self.problem}


@dataclass(frozen=True)
class ChannelDamping:
    source: str
    channel: str
    modes: tuple[ModeResult, ...]

    def to_json(self) -> dict:
        return {"file": self.source, "channel": self.channel, "modes": [m.to_json() for m in self.modes]}


def detect_modes(x: np.ndarray, fs: float, model_hz, *, f_max: float = 12.0, rel: float = 0.2):
    """(mode index, peak frequency, search band) of the model modes visible in the record."""
    n = x.size
    nper = min(n, int(fs * 16))
    f, P = sig.welch(x, fs=fs, nperseg=nper)
    out = []
    mh = np.sort(np.asarray(model_hz, float))
    for j, fm in enumerate(model_hz):
        if fm > f_max or fm * (1 + rel) >= 0.5 * fs:
            continue
        # search no further than half-way to the neighbouring model modes
        lower = mh[mh < fm]
        upper = mh[mh > fm]
        lo = max(fm * (1 - rel), 0.5 * (fm + lower[-1]) if lower.size else 0.0)
        hi = min(fm * (1 + rel), 0.5 * (fm + upper[0]) if upper.size else np.inf)
        band = (f > lo) & (f < hi)
        if band.sum() < 3:
            continue
        k = np.nonzero(band)[0][np.argmax(P[band])]
        if k in (np.nonzero(band)[0][0], np.nonzero(band)[0][-1]):
            continue  # the band's maximum at its edge is a neighbour's flank, not a peak
        ring = (f > fm * (1 - 2.5 * rel)) & (f < fm * (1 + 2.5 * rel)) & ~band
        floor = np.median(P[ring]) if ring.any() else np.median(P)
        if P[k] > 10 * floor and 0 < k < f.size - 1:
            a, b, c = np.log(P[k - 1:k + 2])
            d = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
            out.append((j, float(f[k] + d * (f[1] - f[0])), (lo, hi)))
    return out


def identify_damping(rec: Record, model_hz, *, channel: str | None = None, f_max: float = 12.0) -> list[ChannelDamping]:
    fs = rec.sample_rate_hz
    names = [channel] if channel else list(rec.channels)
    out = []
    for name in names:
        x = rec.channel(name)
        j_ch = rec.channels.index(name)
        clipped = rec.clipped[j_ch] if rec.clipped else np.zeros(x.size, bool)
        if rec.duration_s < 1.0 / float(model_hz[0]):
            raise ProblemError(f"channel {name!r}: the record ({rec.duration_s:.3g} s) is shorter than one period of "
                               f"mode 1 ({1.0 / float(model_hz[0]):.3g} s at {float(model_hz[0]):.3g} Hz)",
                               file=rec.source, key=name)
        found = detect_modes(x, fs, model_hz, f_max=f_max)
        first_clean = int(np.nonzero(clipped)[0].max()) + int(0.5 * fs) if clipped.any() else 0
        if not found:
            raise ProblemError(f"channel {name!r}: no mode of the model (≤ {f_max:g} Hz) stands out of the noise",
                               file=rec.source, key=name)
        # (a) the paper's method, mode by mode in its own band and window
        logdec, problems, bands = {}, {}, {}
        for j, fpk, (blo, bhi) in found:
            period = 1.0 / fpk
            if rec.duration_s < period:
                raise ProblemError(f"channel {name!r}: the record ({rec.duration_s:.3g} s) is shorter than one period "
                                   f"of mode {j + 1} ({period:.3g} s)", file=rec.source, key=name)
            band = (max(blo, fpk * 0.75), min(bhi, fpk * 1.25))  # a neighbour never leaks in
            bands[j] = band
            try:
                yb = bandpass(x, fs, fpk, band=band)
                i0, i1 = analysis_window(yb, fs, fpk, noise_rms=noise_in_band_rms(x, fs, fpk))
                i0 = max(i0, first_clean)
                if i1 - i0 < 3 * fs * period:
                    raise DecayError(f"the decay window ({max(i1 - i0, 0) / fs:.2f} s) holds fewer than 3 periods")
                logdec[j] = log_decrement(rec.t_s, x, fpk, window=(i0, i1), band=band)
            except DecayError as exc:
                problems[j] = str(exc)
        # (b) one fit of all the modes' damped sinusoids to the (low-passed) record itself:
        # no band-pass, so no filter transients inside the window
        fits = {}
        ok = [(j, fpk) for j, fpk, _ in found if j not in problems]
        if ok:
            env = np.abs(x)
            i0 = max(first_clean, int(np.argmax(env[: max(1, env.size - int(fs))])) + int(0.05 * fs))
            i1 = x.size - int(0.5 * fs)
            try:
                est = damped_sine_fit(rec.t_s, x, [f for _, f in ok], window=(i0, i1),
                                      zeta0=[max(logdec[j].zeta, 1e-4) for j, _ in ok])
                for (j, fpk), e in zip(ok, est):
                    noise = noise_in_band_rms(x, fs, fpk)
                    if e.amplitude < 5 * noise:
                        problems[j] = (f"too weak to estimate: amplitude {e.amplitude:.3g} m/s² against "
                                       f"{noise:.3g} m/s² noise in its band")
                        logdec.pop(j, None)
                    elif 0 < e.zeta < 0.5:
                        fits[j] = e
                    else:
                        problems[j] = f"the joint fit gave ζ = {e.zeta:.3g}, outside (0, 0.5)"
            except DecayError as exc:
                for j, _ in ok:
                    problems[j] = str(exc)
        results = [ModeResult(j + 1, float(model_hz[j]), fpk, logdec.get(j), fits.get(j), problems.get(j, ""))
                   for j, fpk, _ in found]
        out.append(ChannelDamping(rec.source, name, tuple(results)))
    return out
