"""What kind of record it is, from the signal, and where the structure vibrates freely.

Kinds (:data:`KINDS`): **hammer** (impulses, each followed by a free decay), **release**
(one release, then a free decay), **forced** (sustained excitation: a shaker, a roller, a
walking or jumping test; possibly a free decay after it stops) and **ambient**
(stationary response, no free decay). The figures, all from the record band-limited to
the analysis band (channels summed in energy), are in :class:`RecordKind` ``figures``:

* impulsiveness: the impulses found (:func:`~ribbonopt.identify.impacts.detect_impacts`),
  the crest factor (peak / rms) and the kurtosis of the band signal (3 for a Gaussian
  stationary response, 1.5 for a sinusoid, far above 3 for impacts);
* envelope decay after each impulse (from ``FREE_WAIT_S`` after it to the next impulse): the slope of the fitted log-envelope (1/s),
  its R², and the ratio of the rms of the stretch's last third to its first. A stretch
  is **free** when the slope is negative and the ratio below 0.5, or below 0.95 with the
  log-envelope a straight line (R² ≥ 0.8: a lightly damped mode that has not died out);
* stationarity: the rms in 20 windows over the record, their coefficient of variation
  and Kendall's trend test (τ, p); and the level of the first window against the median
  (a quiet lead-in: excitation that starts during the record);
* a free tail: where the record reaches above the band (its sampling rate above 3.5 ×
  the band's top), the stop of a broadband drive, whose direct response there, where
  no mode rings, vanishes at once: after the last 50 ms window at 0.75 × the median
  level above the band, at least 0.5 s below 0.6 × it over which the band envelope
  falls. Otherwise the longest final stretch (0.5 s to 40 % of the record) whose
  log-envelope falls along a straight line (R² ≥ 0.9) to below half its start, faster
  than 99 % of the stretches of the same length before it.

Decision: free impulse stretches make a hammer record; impulses the response does not
decay from are excitation (four or more: forced, a walking or jumping test); a release
is an early peak 10 dB above the last quarter that decays freely; otherwise a free tail,
a quiet lead-in or a trend make the record forced, and a stationary one is ambient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal as sig
from scipy import stats

from ribbonopt.errors import ProblemError
from ribbonopt.identify.impacts import Excitation, detect_impacts, detect_release

__all__ = ["KINDS", "RecordKind", "classify_record", "FREE_WAIT_S"]

#: The kinds a user may name with ``--kind`` and what each means for the analysis.
KINDS = {
    "hammer": "impulses, each followed by a free decay: decay analysis per impact, SSI-cov beside it",
    "release": "one release, then a free decay: decay analysis, SSI-cov beside it",
    "forced": "sustained excitation (shaker, roller, walking or jumping): SSI-cov; decay analysis on a free tail only",
    "ambient": "stationary response, no free decay: SSI-cov",
}
#: The envelope after an impulse is judged from this long after it: the impulse itself is
#: not free vibration.
FREE_WAIT_S = 0.1
_WINDOWS = 20


@dataclass(frozen=True)
class RecordKind:
    """The record's kind, the figures it was told from and the free stretches.

    ``free`` holds (start, stop) sample indices where the structure vibrates freely;
    ``excitation`` the impulses (hammer), the release, or none; ``source`` is "signal" or
    "given" (``--kind``); ``reason`` one sentence from the figures.
    """

    kind: str
    source: str
    reason: str
    figures: dict
    free: tuple[tuple[int, int], ...]
    excitation: Excitation
    notes: tuple[str, ...] = field(default=())

    def free_s(self, fs: float) -> list[list[float]]:
        return [[a / fs, b / fs] for a, b in self.free]

    def to_json(self, fs: float) -> dict:
        return {"kind": self.kind, "from": self.source, "reason": self.reason, "figures": self.figures,
                "free_stretches_s": self.free_s(fs)}


def _band_energy(y: np.ndarray, fs: float, band) -> np.ndarray:
    hi = min(band[1], 0.45 * fs)
    sos = sig.butter(4, [band[0], hi], btype="bandpass", fs=fs, output="sos")
    return sig.sosfiltfilt(sos, y, axis=0)


def _window_rms(e2: np.ndarray, w: int) -> np.ndarray:
    k = e2.size // w
    return np.sqrt(e2[: k * w].reshape(k, w).mean(axis=1)) if k else np.sqrt([e2.mean()])


def _log_fit(r: np.ndarray, dt: float) -> tuple[float, float]:
    """Slope (1/s) and R² of ln r against time."""
    ok = r > 0
    if ok.sum() < 3:
        return 0.0, 0.0
    t = np.arange(r.size)[ok] * dt
    lr = np.log(r[ok])
    A = np.column_stack([np.ones_like(t), t])
    coef, *_ = np.linalg.lstsq(A, lr, rcond=None)
    res = lr - A @ coef
    tot = float(np.sum((lr - lr.mean()) ** 2))
    return float(coef[1]), (1.0 - float(res @ res) / tot) if tot > 0 else 0.0


def _stretch_figures(e2: np.ndarray, fs: float, a: int, b: int) -> dict:
    w = max(1, int(max(0.05, (b - a) / fs / 30) * fs))
    r = _window_rms(e2[a:b], w)
    third = max(1, r.size // 3)
    early, late = float(np.sqrt(np.mean(r[:third] ** 2))), float(np.sqrt(np.mean(r[-third:] ** 2)))
    slope, r2 = _log_fit(r, w / fs)
    return {"late_to_early_rms": late / early if early > 0 else 1.0, "envelope_slope_per_s": slope, "envelope_r2": r2}


def _is_free(f: dict) -> bool:
    return f["envelope_slope_per_s"] < 0 and (f["late_to_early_rms"] < 0.5
                                              or (f["late_to_early_rms"] < 0.95 and f["envelope_r2"] >= 0.8))


def _line_fits(lr: np.ndarray, dt: float, starts: np.ndarray, stops: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Slope (1/s) and R² of straight lines through lr[a:b] for every (a, b) in (starts,
    stops), by cumulative sums: all stretches of a long record at once."""
    t = np.arange(lr.size) * dt
    c = [np.concatenate([[0.0], np.cumsum(v)]) for v in (t, lr, t * t, lr * lr, t * lr)]
    m = (stops - starts).astype(float)
    st, sl, stt, sll, stl = (v[stops] - v[starts] for v in c)
    vt, vl, cov = stt - st * st / m, sll - sl * sl / m, stl - st * sl / m
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(vt > 0, cov / vt, 0.0)
        r2 = np.where((vt > 0) & (vl > 0), cov * cov / (vt * vl), 0.0)
    return slope, r2


def _drive_stop(r: np.ndarray, ra: np.ndarray, lr: np.ndarray, dt: float) -> tuple[int, dict] | None:
    """Where a broadband drive stops: above the band, where no mode rings, its direct
    response vanishes at once. The last 50 ms window at three quarters of the record's
    median level there; after it at least 0.5 s below 0.6 × that median (4.4 dB down),
    over which the band envelope falls."""
    n = r.size
    pre = float(np.median(ra))
    loud = np.flatnonzero(ra >= 0.75 * pre)
    if not loud.size or pre <= 0:
        return None
    start = int(loud[-1]) + 1
    m = n - start
    if m * dt < 0.5 or m > 0.4 * n or float(np.median(ra[start:])) >= 0.6 * pre:
        return None
    a, b = _line_fits(lr, dt, np.array([start]), np.array([n]))
    tenth = max(1, m // 10)
    drop = float(np.mean(r[-tenth:]) / np.mean(r[start:start + tenth]))
    if not (a[0] < 0 and drop < 0.8):
        return None
    return start, {"free_tail_s": m * dt, "free_tail_slope_per_s": float(a[0]), "free_tail_r2": float(b[0]),
                   "free_tail_end_to_start": drop, "above_band_after_stop": float(np.median(ra[start:]) / pre)}


def _free_tail(e2: np.ndarray, fs: float, above2: np.ndarray | None) -> tuple[int, dict] | None:
    """Start index and figures of a free decay at the record's end, or None.

    Where the record reaches above the band: after a broadband drive stops
    (:func:`_drive_stop`). Otherwise, or without such a stop, the longest final stretch
    (at least 0.5 s, at most 40 % of the record) whose log-envelope (rms in 50 ms
    windows) is a falling straight line (R² ≥ 0.9), that ends below half its start, and
    that falls faster than 99 % of the stretches of the same length before it (a
    sustained response's envelope dips by chance, rarely like that; of a long random
    record's many dips some fall faster than a free decay, so this alone may miss a
    tail, never invent one often)."""
    w = max(1, int(0.05 * fs))
    r = _window_rms(e2, w)[:-1]  # the last window holds the zero-phase filters' end
    dt = w / fs
    lr = np.log(np.maximum(r, 1e-300))
    n = r.size
    if above2 is not None:
        got = _drive_stop(r, _window_rms(above2, w)[:-1], lr, dt)
        if got is not None:
            return got[0] * w, got[1]
    shortest, longest = int(np.ceil(0.5 / dt)), int(0.4 * n)
    if longest < shortest:
        return None
    starts = n - np.arange(shortest, longest + 1)
    sl_all, q_all = _line_fits(lr, dt, starts, np.full(starts.size, n))
    ok = np.flatnonzero((sl_all < 0) & (q_all >= 0.9))
    if not ok.size:
        return None
    k = int(ok[-1])  # the longest
    start, m = int(starts[k]), n - int(starts[k])
    sl, q = float(sl_all[k]), float(q_all[k])
    tenth = max(1, m // 10)
    drop = float(np.mean(r[-tenth:]) / np.mean(r[start:start + tenth]))
    if drop >= 0.5:
        return None
    before = np.arange(0, n - 2 * m + 1, max(1, m // 8))
    if before.size:
        others, _ = _line_fits(lr, dt, before, before + m)
        if sl >= np.quantile(others, 0.01):
            return None
    return start * w, {"free_tail_s": m * dt, "free_tail_slope_per_s": sl, "free_tail_r2": q,
                       "free_tail_end_to_start": drop}


def classify_record(y: np.ndarray, fs: float, band: tuple[float, float], *, kind: str = "auto",
                    source: str = "") -> RecordKind:
    """The kind of a record y (n, channels), high-passed, in the analysis band (Hz).

    ``kind``: "auto" (from the signal) or one of :data:`KINDS` (given: the figures are
    still computed and reported, and the free stretches are those the kind implies)."""
    if kind != "auto" and kind not in KINDS:
        raise ProblemError(f"record kind {kind!r}; allowed: auto, {', '.join(KINDS)}", key="kind")
    n = y.shape[0]
    yb = _band_energy(y, fs, band)
    e2 = np.sum(yb**2, axis=1)
    rms = np.sqrt(np.mean(yb**2, axis=0))
    rms[rms == 0] = 1.0
    figures: dict = {
        "crest_factor": float(np.max(np.max(np.abs(yb), axis=0) / rms)),
        "kurtosis": float(np.max(stats.kurtosis(yb, axis=0, fisher=False))),
    }
    onsets, peaks = detect_impacts(y, fs, band)
    figures["impulses"] = len(onsets)
    wait = int(FREE_WAIT_S * fs)
    stretches = []
    for k, on in enumerate(onsets):
        stop = onsets[k + 1] if k + 1 < len(onsets) else n
        a = min(on + wait, stop - 1)
        stretches.append((a, stop, _stretch_figures(e2, fs, a, stop) if stop - a > int(0.2 * fs) else None))
    figures["impulse_stretches"] = [None if f is None else {k: round(v, 4) for k, v in f.items()} for *_, f in stretches]
    # a free stretch is handed on from its impulse: the decay windows make their own wait
    free_imp = [(onsets[k], b) for k, (a, b, f) in enumerate(stretches) if f is not None and _is_free(f)]
    figures["free_impulses"] = len(free_imp)
    wr = _window_rms(e2, max(1, n // _WINDOWS))
    med = float(np.median(wr))
    tau, p = stats.kendalltau(np.arange(wr.size), wr)
    figures.update({"rms_cv": float(np.std(wr) / np.mean(wr)) if np.mean(wr) > 0 else 0.0,
                    "rms_trend_tau": float(tau) if math.isfinite(tau) else 0.0,
                    "rms_trend_p": float(p) if math.isfinite(p) else 1.0,
                    "lead_in_to_median": float(wr[0] / med) if med > 0 else 1.0})
    trend = figures["rms_trend_p"] < 1e-3 and abs(figures["rms_trend_tau"]) > 0.5
    notes = []
    rel = detect_release(y, fs, band) if not onsets else None
    above2 = None
    if 0.45 * fs > 1.6 * band[1]:
        sos = sig.butter(4, 1.25 * band[1], btype="highpass", fs=fs, output="sos")
        above2 = np.sum(sig.sosfiltfilt(sos, y, axis=0) ** 2, axis=1)
    tail = _free_tail(e2, fs, above2)
    if tail is not None:
        figures.update({k: round(v, 4) for k, v in tail[1].items()})
    none = Excitation("ambient", (), (), fs)
    if kind == "auto":
        kind, reason, free, exc = _decide(figures, onsets, peaks, stretches, free_imp, rel, tail, trend, e2, fs, n, none)
        how = "signal"
    else:
        reason, free, exc, notes = _given(kind, figures, onsets, peaks, stretches, free_imp, e2, fs, n, tail, none, source)
        how = "given"
    figures = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in figures.items()}
    return RecordKind(kind, how, reason, figures, tuple(free), exc, tuple(notes))


def _fmt(f: dict) -> str:
    return (f"late/early rms {f['late_to_early_rms']:.2f}, log-envelope slope {f['envelope_slope_per_s']:.3g}/s "
            f"(R² {f['envelope_r2']:.2f})")


def _decide(fig, onsets, peaks, stretches, free_imp, rel, tail, trend, e2, fs, n, none):
    impuls = f"crest factor {fig['crest_factor']:.3g}, kurtosis {fig['kurtosis']:.3g}"
    if free_imp:
        keep = [k for k, (a, b, f) in enumerate(stretches) if f is not None and _is_free(f)]
        exc = Excitation("hammer", tuple(onsets), tuple(peaks), fs)
        worst = max((stretches[k][2] for k in keep), key=lambda f: f["late_to_early_rms"])
        why = (f"{len(onsets)} impulse(s) ({impuls}); the response decays freely after {len(keep)} of them "
               f"(worst: {_fmt(worst)})")
        return "hammer", why, free_imp, exc
    if onsets and len(onsets) >= 4:
        f = max((s[2] for s in stretches if s[2] is not None), key=lambda f: f["late_to_early_rms"], default=None)
        why = (f"{len(onsets)} impulses ({impuls}) the response does not decay from"
               + (f" ({_fmt(f)})" if f else "") + ": sustained impulsive excitation (walking, jumping)")
        free = [(tail[0], n)] if tail is not None else []
        return "forced", why + _tail_words(fig, tail), free, Excitation("forced", (), (), fs)
    if rel is not None:
        a = rel[0]
        f = _stretch_figures(e2, fs, a, n)
        fig["release_stretch"] = {k: round(v, 4) for k, v in f.items()}
        if _is_free(f):
            exc = Excitation("release", (a,), (rel[1],), fs)
            return "release", (f"the band level peaks at {a / fs:.3g} s, 10 dB above the last quarter, and decays "
                               f"freely from there ({_fmt(f)}); no impulse"), [(a, n)], exc
    glitch = (f"; {len(onsets)} impulse(s) the response does not ring down from (glitches or footsteps)"
              if onsets else "")
    if tail is not None or trend or fig["lead_in_to_median"] < 0.25:
        parts = []
        if fig["lead_in_to_median"] < 0.25:
            parts.append(f"the excitation starts during the record (first window at {fig['lead_in_to_median']:.2f} "
                         "of the median rms)")
        if trend:
            parts.append(f"its level trends (Kendall τ {fig['rms_trend_tau']:.2f}, p {fig['rms_trend_p']:.2g})")
        if tail is not None:
            parts.append("it ends in a free decay")
        free = [(tail[0], n)] if tail is not None else []
        return "forced", "sustained response: " + "; ".join(parts) + _tail_words(fig, tail) + glitch, free, \
            Excitation("forced", (), (), fs)
    why = (f"stationary response: rms over {_WINDOWS} windows varies by {100 * fig['rms_cv']:.0f} % (CV), no trend "
           f"(Kendall τ {fig['rms_trend_tau']:.2f}, p {fig['rms_trend_p']:.2g}), no free decay ({impuls})" + glitch)
    return "ambient", why, [], none


def _tail_words(fig, tail) -> str:
    if tail is None:
        return "; no free tail"
    return (f"; free tail of {fig['free_tail_s']:.3g} s (log-envelope slope {fig['free_tail_slope_per_s']:.3g}/s, "
            f"R² {fig['free_tail_r2']:.2f}, ending at {fig['free_tail_end_to_start']:.2f} of its start)")


def _given(kind, fig, onsets, peaks, stretches, free_imp, e2, fs, n, tail, none, source):
    notes = []
    what = f"given as {kind} (--kind)"
    if kind == "hammer":
        if not onsets:
            raise ProblemError("--kind hammer: no impulse found in the record (none jumps to six times the rms "
                               "before it with the band ringing 10 dB above its level before); give --kind release, "
                               "forced or ambient", file=source, key="kind")
        free = [(onsets[k], b) for k, (a, b, _) in enumerate(stretches) if b - a > int(0.2 * fs)]
        for k, (a, b, f) in enumerate(stretches):
            if f is not None and not _is_free(f):
                notes.append(f"--kind hammer: the response after impulse {k + 1} ({onsets[k] / fs:.3f} s) does not "
                             f"decay freely ({_fmt(f)}); its decay estimates are made because the kind was given")
        return what, free, Excitation("hammer", tuple(onsets), tuple(peaks), fs), notes
    if kind == "release":
        env = np.sqrt(np.convolve(e2, np.ones(max(1, int(fs))) / max(1, int(fs)), mode="same"))
        a = int(np.argmax(env[: max(1, int(0.5 * n))]))
        return what + f"; release taken at the level's peak, {a / fs:.3g} s", [(a, n)], \
            Excitation("release", (a,), (float(np.sqrt(e2[a])),), fs), notes
    if kind == "forced":
        return what + _tail_words(fig, tail), [(tail[0], n)] if tail is not None else [], \
            Excitation("forced", (), (), fs), notes
    return what, [], none, notes
