"""Modes found in a record, then estimated: the analysis of one measurement file.

1. The record is band-limited: baseline drift and DC steps far below the band are
   removed by a zero-phase high-pass at a quarter of the band's lower edge, and the record is
   decimated to about four times the band's upper edge.
2. Its kind is told from the signal (:mod:`~ribbonopt.identify.classify`: hammer,
   release, forced, ambient, from impulsiveness, the envelope's decay after each impulse
   and stationarity), or given (``kind``); with it, the stretches where the structure
   vibrates freely. A decay estimate comes from those stretches only.
3. **Modes are found in the data**, all channels together, never by looking where the
   model expects them: SSI-cov with automatic selection of the stable poles
   (:mod:`~ribbonopt.identify.ssi`) on the whole record and on the free part; the
   singular values of the spectral matrix (FDD) as a second opinion beside each mode,
   and the picture in the report. Lightly damped poles on the harmonics of one
   fundamental are the excitation's lines (a motor, a roller, a pacing), not modes.
4. **Estimates.** Free stretches: every mode in every stretch and every channel where its
   shape is at least 0.2 of its largest value and it stands 10 × above the noise gets
   the paper's log decrement and a damped-sine fit in its own band and window (from
   three periods after the impact to where its envelope meets the in-band noise floor,
   or the next impact); the fits combine by inverse variance over channels and impacts.
   Where f or ζ drift with amplitude, f(a) and ζ(a) are reported and the intervals
   widened to the drift. SSI-cov over the whole record: intervals from the spread over
   blocks of the record.
5. **Both, per mode** (``method="auto"``): where both analyses apply, each mode carries
   the estimate the record's kind calls for (decay on hammer and release records, SSI-cov
   on forced and ambient ones), the other's figure and the reason
   (:func:`merge_estimates`); a mode SSI-cov finds stable that the decay analysis misses
   or cannot estimate is reported from SSI-cov, marked ``ssi_only``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.signal as sig

from ribbonopt.errors import ProblemError
from ribbonopt.identify.amplitude import AmplitudeDependence, amplitude_dependence
from ribbonopt.identify.decay import DecayError, ModalEstimate, bandpass, damped_sine_fit, log_decrement
from ribbonopt.identify.classify import KINDS, RecordKind, classify_record
from ribbonopt.identify.impacts import Excitation, noise_floor
from ribbonopt.identify.records import NOTCH_Q, Record
from ribbonopt.identify.spectra import SpectralMatrix, SpectralPeak, decimate_to_band, fdd_peaks, mains_lines, spectral_matrix
from ribbonopt.identify.ssi import SSIMode, SSIResult, block_rows_for, mac, ssi_cov
from ribbonopt.problem.schema import IDENTIFICATION_METHODS, IdentificationSpec

__all__ = ["mode_band", "DecayEstimate", "MeasuredMode", "RecordAnalysis", "analyse_record", "METHODS", "DEFAULT_BAND_HZ",
           "KINDS", "merge_estimates", "excitation_lines"]

METHODS = IDENTIFICATION_METHODS
#: Record kinds whose free vibration the decay analysis is made for.
FREE_KINDS = ("hammer", "release")
#: Footbridge vibration that people feel and that loads excite lies below 40 Hz, and
#: 40 Hz stays clear of 50/60 Hz mains; the default does not depend on the model.
DEFAULT_BAND_HZ = IdentificationSpec().band_hz


@dataclass(frozen=True)
class DecayEstimate:
    impact: int  # 1-based
    channel: str
    log_decrement: ModalEstimate | None
    fit: ModalEstimate | None
    problem: str = ""

    def to_json(self) -> dict:
        return {"impact": self.impact, "channel": self.channel,
                "log_decrement": None if self.log_decrement is None else self.log_decrement.to_json(),
                "damped_sine_fit": None if self.fit is None else self.fit.to_json(), "problem": self.problem}


@dataclass(frozen=True)
class MeasuredMode:
    """One mode found in a record, with its estimates.

    ``frequency_hz``, ``zeta`` and their 95 % intervals are the mode's final estimate
    (``method`` says which estimator); ``shape`` is real, one value per channel, largest
    +1. ``problem`` is non-empty when no estimate could be made.
    """

    frequency_hz: float
    zeta: float
    frequency_ci95_hz: tuple[float, float]
    zeta_ci95: tuple[float, float]
    method: str
    shape: np.ndarray
    ssi: SSIMode | None
    fdd_hz: float | None
    decays: tuple[DecayEstimate, ...] = field(default=())
    amplitude: AmplitudeDependence | None = None
    problem: str = ""
    other: dict | None = None  # the other analysis's estimate of the same mode (method, f, ζ, intervals)
    reason: str = ""  # why this estimate is the one used
    ssi_only: bool = False  # found stable by SSI-cov and not estimated by the decay analysis

    @property
    def estimated(self) -> bool:
        return not self.problem and math.isfinite(self.zeta)

    def to_json(self) -> dict:
        f = lambda v: None if not math.isfinite(v) else v  # noqa: E731
        return {"frequency_hz": f(self.frequency_hz), "zeta": f(self.zeta),
                "frequency_ci95_hz": [f(v) for v in self.frequency_ci95_hz], "zeta_ci95": [f(v) for v in self.zeta_ci95],
                "method": self.method, "shape": self.shape.tolist(), "ssi": None if self.ssi is None else self.ssi.to_json(),
                "fdd_hz": self.fdd_hz, "decays": [d.to_json() for d in self.decays],
                "amplitude_dependence": None if self.amplitude is None else self.amplitude.to_json(),
                "problem": self.problem, "other_method": self.other, "reason": self.reason, "ssi_only": self.ssi_only}


@dataclass(frozen=True)
class RecordAnalysis:
    record: Record
    kind: str  # hammer / release / forced / ambient (classify.KINDS)
    method: str  # the analysis the record's kind calls for: decay / ssi / fdd
    band_hz: tuple[float, float]
    excitation: Excitation
    analysed_from_s: float
    spectrum: SpectralMatrix
    fdd: tuple[SpectralPeak, ...]
    ssi: SSIResult
    modes: tuple[MeasuredMode, ...]
    mains_hz: tuple[float, ...]
    noise_source: str
    notes: tuple[str, ...]
    classification: RecordKind | None = None
    methods: tuple[str, ...] = ()  # the analyses run: decay and/or ssi (auto: both where both apply)
    ssi_other: SSIResult | None = None  # auto: the SSI-cov run that is not ``ssi`` (whole record or free part)

    def to_json(self) -> dict:
        cls = self.classification
        return {"file": self.record.source, "kind": self.kind, "method": self.method, "methods": list(self.methods),
                "kind_from": None if cls is None else cls.to_json(self.record.sample_rate_hz),
                "band_hz": list(self.band_hz),
                "impacts_s": list(self.excitation.times_s) if self.kind == "hammer" else [],
                "impact_peaks_m_per_s2": list(self.excitation.peaks_m_per_s2) if self.kind == "hammer" else [],
                "analysed_from_s": self.analysed_from_s, "noise_floor_from": self.noise_source,
                "fdd_peaks_hz": [p.frequency_hz for p in self.fdd], "ssi_block_rows": self.ssi.block_rows,
                "modes": [m.to_json() for m in self.modes], "notes": list(self.notes)}


def _check_band(band, fs, source):
    lo, hi = band
    if not (0 < lo < hi):
        raise ProblemError(f"band {lo:g}:{hi:g} Hz must have 0 < low < high", key="band_hz")
    if lo >= 0.4 * fs:
        raise ProblemError(f"band {lo:g}:{hi:g} Hz starts above 0.4 × the sample rate ({fs:.4g} Hz)", file=source,
                           key="band_hz")
    return lo, min(hi, 0.4 * fs)


def analyse_record(rec: Record, *, band_hz=DEFAULT_BAND_HZ, method: str = "auto", mains_hz: float | None = None,
                   channels=None, kind: str = "auto") -> RecordAnalysis:
    """Find and estimate the modes of one record (see the module's description).

    ``kind``: "auto" (told from the signal, :mod:`~ribbonopt.identify.classify`) or one
    of :data:`~ribbonopt.identify.classify.KINDS`."""
    if method not in METHODS:
        raise ProblemError(f"method {method!r}; allowed: {', '.join(METHODS)}", key="method")
    names = list(channels or rec.channels)
    y = np.column_stack([rec.channel(c) for c in names])
    fs = rec.sample_rate_hz
    lo, hi = _check_band(band_hz, fs, rec.source)
    if rec.duration_s < 3 / lo:
        raise ProblemError(f"the record ({rec.duration_s:.3g} s) is shorter than three periods of the band's lower edge "
                           f"({lo:g} Hz: {3 / lo:.3g} s); give a longer record or raise the band's lower edge (--band)",
                           file=rec.source, key="band_hz")
    notes = []
    if hi < band_hz[1]:
        notes.append(f"band cut to {hi:.4g} Hz (0.4 × the sample rate)")
    if rec.duration_s < 10 / lo:
        notes.append(f"the record ({rec.duration_s:.3g} s) is shorter than ten periods of the band's lower edge: "
                     "the lowest modes may be missed")
    # drift and DC steps far below the band, then the band only
    sos = sig.butter(2, 0.25 * lo, btype="highpass", fs=fs, output="sos")
    y = sig.sosfiltfilt(sos, y, axis=0)
    cls = classify_record(y, fs, (lo, hi), kind=kind, source=rec.source)
    notes += cls.notes
    exc, kind, free = cls.excitation, cls.kind, cls.free
    if method == "decay" and not free:
        raise ProblemError(f"the record holds no free decay (a {kind} record: {cls.reason}): analyse it with "
                           "--method ssi", file=rec.source, key="method")
    mains = tuple(mains_lines(lo, hi, mains_hz))
    run_decay = method == "decay" or (method == "auto" and bool(free))
    primary = "decay" if (method == "decay" or (method == "auto" and kind in FREE_KINDS and free)) else \
        ("fdd" if method == "fdd" else "ssi")
    whole = None
    if method in ("ssi", "fdd", "auto"):
        yd, fsd = decimate_to_band(y, fs, hi)
        spec_w = spectral_matrix(yd, fsd, (lo, hi), resolution_hz=16.0 * fsd / yd.shape[0])
        peaks_w = tuple(fdd_peaks(spec_w, min_prominence_db=6.0, exclude_hz=mains))
        ssi_w = ssi_cov(yd, fsd, band_hz=(lo, hi), blocks=8)
        said: list = []  # the notes of the SSI run whose modes are kept
        found = _modes_of(ssi_w, mains, rec, said, spec_w, peaks_w)
        if kind == "forced" and found:
            ssi_w, found, said = _forced_rows(ssi_w, found, said, yd, fsd, (lo, hi), mains, rec, spec_w, peaks_w)
        for text in said:
            _note(notes, text)
        whole = (spec_w, peaks_w, ssi_w, found)
    if method == "fdd":  # the SSI above stays for the stabilisation diagram of the report
        from ribbonopt.identify.half_power import half_power_modes

        spec, peaks, ssi, _ = whole
        out = [MeasuredMode(m.frequency_hz, m.zeta, m.frequency_ci95_hz, m.zeta_ci95, "fdd_half_power", m.shape, None,
                            m.frequency_hz, problem=m.problem) for m in half_power_modes(spec, list(peaks))]
        return RecordAnalysis(rec, kind, "fdd", (lo, hi), exc, 0.0, spec, peaks, ssi, tuple(out), mains, "",
                              tuple(notes), cls, ("fdd",))
    decay_out, noise_src, part = [], "", None
    if run_decay:
        start = min(free[0][0] + (int(max(0.05, 2.0 / lo) * fs) if exc.kind == "hammer" else 0), y.shape[0] - int(fs))
        yf, fsf = decimate_to_band(y[start:], fs, hi)
        spec_f = spectral_matrix(yf, fsf, (lo, hi), resolution_hz=fsf / yf.shape[0])  # a decay's periodogram is smooth
        peaks_f = tuple(fdd_peaks(spec_f, min_prominence_db=10.0, exclude_hz=mains))
        ssi_f = ssi_cov(yf, fsf, band_hz=(lo, hi), blocks=0)
        cands = _modes_of(ssi_f, mains, rec, notes, spec_f, peaks_f)
        if whole is not None:  # the decay analysis also tries every mode SSI finds in the whole record
            cands += [c for c in whole[3] if all(abs(c[0] / d[0] - 1) > 0.02 for d in cands)]
            cands.sort(key=lambda c: c[0])
        decay_out, noise_src = _decay_estimates(rec, y, names, exc, free, cands, (lo, hi))
        part = (spec_f, peaks_f, ssi_f, start)
    if method == "decay":
        spec, peaks, ssi, start = part
        out = decay_out
    elif method == "ssi" or not run_decay:
        spec, peaks, ssi, _ = whole
        start = 0
        out = [_from_ssi(m, fdd) for _, m, fdd, _ in whole[3]]
    else:
        out = merge_estimates(kind, decay_out, [_from_ssi(m, fdd) for _, m, fdd, _ in whole[3]], len(names), notes)
        spec, peaks, ssi, start = part if primary == "decay" else (*whole[:3], 0)
    methods = tuple(x for x, on in (("decay", run_decay), ("ssi", whole is not None)) if on)
    return RecordAnalysis(rec, kind, primary, (lo, hi), exc, start / fs, spec, peaks, ssi, tuple(out), mains, noise_src,
                          tuple(notes), cls, methods, None if part is None or whole is None else
                          (whole[2] if primary == "decay" else part[2]))


def _forced_rows(ssi_w, found, said, yd, fsd, band, mains, rec, spec, peaks):
    """SSI-cov of a forced record again, its block rows from the lowest mode found rather
    than the band's lower edge.

    A machine's drive of a long record: at the band's rule (100 rows, 1.2 s of lags) the
    shaker record of :mod:`ribbonopt.labdata.hard` split a mode into two stable poles
    over a sixth to a half of the orders, and the median over them put ζ up to 29 % off
    (f 0.35 %) with spurious modes beside the true ones; half a period of the lowest mode
    (28 rows for three channels) gave a scatter of 4.3 % rms over 18 records, about
    the 1/√(2πζfT) the record's length allows (docs/identify.md, "The hard cases").
    """
    rows = block_rows_for(fsd, found[0][0], yd.shape[1])
    if rows >= ssi_w.block_rows:
        return ssi_w, found, said
    again_said: list = []
    again = ssi_cov(yd, fsd, band_hz=band, blocks=8, block_rows=rows)
    kept = _modes_of(again, mains, rec, again_said, spec, peaks)
    if not kept:
        return ssi_w, found, said
    again_said.append(f"forced record: SSI-cov with {rows} block rows (half a period of the lowest mode found, "
                      f"{found[0][0]:.4g} Hz, and what order {max(again.poles.orders)} needs) instead of "
                      f"{ssi_w.block_rows}")
    return again, kept, again_said


def _from_ssi(m: SSIMode, fdd) -> MeasuredMode:
    return MeasuredMode(m.frequency_hz, m.zeta, m.frequency_ci95_hz, m.zeta_ci95, "ssi_cov", m.shape, m, fdd)


def _modes_of(ssi: SSIResult, mains, rec, notes, spec, peaks) -> list:
    """(frequency, SSI mode, FDD peak or None, shape) of the SSI modes that are modes: not
    mains hum, not in a mains notch, not a harmonic of the excitation."""
    kept = []
    for m in ssi.modes:
        hum = [e for e in mains if abs(m.frequency_hz - e) < 0.2 and m.zeta <= 5e-4]
        cut = [e for e in rec.notched_hz if abs(m.frequency_hz - e) < 2 * e / NOTCH_Q]
        if hum:
            _note(notes, f"an undamped SSI pole at {m.frequency_hz:.4g} Hz is mains hum ({hum[0]:g} Hz), not a mode")
        elif cut:
            # the notch took this part of the spectrum out: what SSI finds there is the notch
            _note(notes, f"an SSI pole at {m.frequency_hz:.4g} Hz lies in the notch of the mains line at {cut[0]:g} Hz: "
                  "not taken as a mode (a mode there cannot be identified from this record)")
        else:
            kept.append(m)
    lines = excitation_lines([m.frequency_hz for m in kept], [m.zeta for m in kept])
    if lines:
        f0, idx = lines
        _note(notes, f"SSI poles at {', '.join(f'{kept[i].frequency_hz:.4g}' for i in idx)} Hz (ζ under "
              f"{100 * LINE_ZETA:g} %) are harmonics of {f0:.4g} Hz: lines of the excitation, not modes")
        kept = [m for i, m in enumerate(kept) if i not in idx]
    out = []
    for m in kept:
        near = [p.frequency_hz for p in peaks if abs(p.frequency_hz - m.frequency_hz) <= max(2 * spec.resolution_hz,
                                                                                              0.02 * m.frequency_hz)]
        out.append((m.frequency_hz, m, near[0] if near else None, m.shape))
    out.sort(key=lambda m: m[0])
    return out


def _note(notes: list, text: str) -> None:
    if text not in notes:
        notes.append(text)


#: Poles this lightly damped that fall on the harmonics of one fundamental are excitation.
LINE_ZETA = 0.005


def excitation_lines(freqs_hz, zetas, *, tol: float = 0.005, max_harmonic: int = 8, min_lines: int = 3):
    """(fundamental Hz, indices) of the lightly damped poles (ζ < :data:`LINE_ZETA`) that sit
    within ``tol`` of integer multiples of one fundamental (at least 1 Hz, ``min_lines``
    or more of them): a rotating machine's, a roller's or a pacing's harmonics; None if none."""
    low = [i for i, z in enumerate(zetas) if z < LINE_ZETA]
    best = None
    for i in low:
        for h in range(1, max_harmonic + 1):
            f0 = freqs_hz[i] / h
            if f0 < 1.0:
                break
            on = [j for j in low if abs(freqs_hz[j] / f0 - round(freqs_hz[j] / f0)) * f0 < tol * freqs_hz[j]
                  and 1 <= round(freqs_hz[j] / f0) <= max_harmonic]
            if len(on) >= min_lines and (best is None or len(on) > len(best[1])):
                best = (f0, on)
    return best


def merge_estimates(kind: str, decay: list, ssi: list, channels: int, notes: list | None = None) -> list:
    """Per mode, the decay analysis's and SSI-cov's estimates side by side, one of them used.

    Modes pair one to one, closest first (within 2 % and, with two channels or more, MAC
    above 0.8). A mode both give: where their damping intervals overlap, the one the
    record's kind calls for (decay on hammer and release records, SSI on forced and
    ambient ones); where they do not, the same, with both figures and the reason. A mode
    only SSI finds stable (or the decay analysis could not estimate) is reported from
    SSI, marked. A mode only the decay analysis finds within 3 % of a paired one is that
    mode at another amplitude (a drifting mode splits into poles in the free part's
    SSI): it is left out, with a note."""
    pairs = []
    for i, d in enumerate(decay):
        for j, s in enumerate(ssi):
            df = abs(s.frequency_hz / d.frequency_hz - 1)
            if df < 0.02 and (channels < 2 or float(mac(s.shape[:, None], d.shape[:, None])[0, 0]) > 0.8):
                pairs.append((df, i, j))
    match: dict[int, int] = {}
    for _, i, j in sorted(pairs):
        if i not in match and j not in match.values():
            match[i] = j
    out = [_choose(kind, decay[i], ssi[j]) for i, j in sorted(match.items())]
    paired_hz = [d.frequency_hz for d in out]
    for i, d in enumerate(decay):
        if i in match:
            continue
        near = [f for f in paired_hz if abs(d.frequency_hz / f - 1) < 0.03]
        if near:
            if notes is not None:
                notes.append(f"the decay analysis's pole at {d.frequency_hz:.4g} Hz is the mode at {near[0]:.4g} Hz at "
                             "another amplitude (SSI-cov over the whole record has one pole there): not a mode of its own")
            continue
        out.append(replace(d, reason="found by the decay analysis only; SSI-cov over the whole record has no stable "
                                     "pole there"))
    for j, s in enumerate(ssi):
        if j not in match.values():
            out.append(replace(s, reason="stable in SSI-cov; the decay analysis did not find it", ssi_only=True))
    return sorted(out, key=lambda m: m.frequency_hz)


def _figure(m: MeasuredMode) -> dict:
    f = lambda v: None if not math.isfinite(v) else v  # noqa: E731
    return {"method": m.method, "frequency_hz": f(m.frequency_hz), "zeta": f(m.zeta),
            "frequency_ci95_hz": [f(v) for v in m.frequency_ci95_hz], "zeta_ci95": [f(v) for v in m.zeta_ci95]}


def _choose(kind: str, d: MeasuredMode, s: MeasuredMode) -> MeasuredMode:
    if not d.estimated:
        return replace(s, decays=d.decays, reason=f"from SSI-cov: the decay analysis gave no estimate ({d.problem})",
                       ssi_only=True)
    use_decay = kind in FREE_KINDS
    assumption = ("the structure vibrates freely after the impulses or the release, as the decay analysis assumes; "
                  "SSI-cov assumes a stationary broadband excitation" if use_decay else
                  "the excitation is sustained, as SSI-cov assumes; the decay analysis had only a free tail")
    (a, b), (c, e) = d.zeta_ci95, s.zeta_ci95
    if not all(math.isfinite(v) for v in (a, b, c, e)):
        why = ("SSI-cov has no interval here (the record is too short for its estimate over blocks)"
               if math.isfinite(a) and math.isfinite(b) else "the decay analysis has no interval")
    elif b >= c and e >= a:
        why = "the two agree within their 95 % intervals"
    else:
        why = (f"the two disagree beyond their 95 % intervals (decay ζ {100 * d.zeta:.3g} %, SSI-cov ζ "
               f"{100 * s.zeta:.3g} %)")
    chosen, other = (d, s) if use_decay else (s, d)
    reason = f"{why}; {'decay analysis' if use_decay else 'SSI-cov'} used on a {kind} record: {assumption}"
    return replace(chosen, ssi=s.ssi, fdd_hz=d.fdd_hz if d.fdd_hz is not None else s.fdd_hz, decays=d.decays,
                   amplitude=d.amplitude, other=_figure(other), reason=reason)


def mode_band(f: float, freqs: list[float]) -> tuple[float, float]:
    """The band a mode at f is analysed in: ±25 %, and no further than half-way to its
    neighbours, so a neighbour never leaks in."""
    lower = [x for x in freqs if x < f]
    upper = [x for x in freqs if x > f]
    lo = max(0.75 * f, 0.5 * (f + lower[-1]) if lower else 0.0)
    hi = min(1.25 * f, 0.5 * (f + upper[0]) if upper else math.inf)
    return lo, hi


def _decay_estimates(rec, y, names, exc: Excitation, free, modes, band):
    # decays are estimated at about eight times the band's top, not at the hammer's kHz
    fs0 = rec.sample_rate_hz
    y, fs = decimate_to_band(y, fs0, 2 * band[1])
    q = int(round(fs0 / fs))
    t = rec.t_s[0] + np.arange(y.shape[0]) / fs
    n = y.shape[0]
    exc = Excitation(exc.kind, tuple(i // q for i in exc.onsets), exc.peaks_m_per_s2, fs)
    # free stretches only, each numbered by its impulse (or 1: the release, the free tail)
    stretches = [(exc.onsets.index(a // q) + 1 if a // q in exc.onsets else k + 1, a // q, min(b // q, n))
                 for k, (a, b) in enumerate(free)]
    freqs = [m[0] for m in modes]
    shapes = [m[3] for m in modes]
    clipped_until = 0
    if rec.clipped:
        for c in names:
            mask = rec.clipped[rec.channels.index(c)]
            if mask.any():
                clipped_until = max(clipped_until, int(np.flatnonzero(mask).max()) // q + int(0.05 * fs))
    noise_src = ""
    ests: list[list[DecayEstimate]] = [[] for _ in modes]
    best_amp: list = [None] * len(modes)
    analysable = [i for i, f0 in enumerate(freqs) if mode_band(f0, freqs)[1] < 0.45 * fs]
    for k, on, nxt in stretches:
        for j, c in enumerate(names):
            found = {}
            for i in analysable:
                if abs(shapes[i][j]) < 0.2:
                    continue  # near a node of the mode: its band there holds mostly the neighbours' leakage
                got = _mode_window(t, y[:, j], fs, exc, on, nxt, freqs, i, clipped_until)
                if got is None:
                    continue
                if isinstance(got, str):
                    ests[i].append(DecayEstimate(k, c, None, None, got))
                    continue
                found[i] = got
                noise_src = got[5]
            if found:
                _joint_fit(t, y[:, j], found, freqs, shapes, j, band, k, c, ests, best_amp)
    out = [_combine(f0, ssim, fdd, shape, ests[i], best_amp[i], t, y, fs, mode_band(f0, freqs))
           for i, (f0, ssim, fdd, shape) in enumerate(modes) if i in analysable]
    return out, noise_src


def _mode_window(t, x, fs, exc, on, nxt, freqs, i, clipped_until):
    """(i0, i1, floor, log decrement or problem, start amplitude, floor source) of mode i
    after one impact in one channel; a string when the window is too short; None when
    the mode does not stand 10 × above the noise there."""
    f0 = freqs[i]
    mb = mode_band(f0, freqs)
    period = 1.0 / f0
    n = x.size
    xb = bandpass(x, fs, f0, band=mb)
    floor, src = noise_floor(x, xb, fs, exc, mb, freqs)
    i0 = on + int(max(0.02, 3 * period) * fs) if exc.kind in ("hammer", "forced") else on + int(period * fs)
    i0 = max(i0, clipped_until if clipped_until > on else 0)
    edge = int(max(4 * period, 4 / (mb[1] - mb[0])) * fs)  # the zero-phase band-pass rings ~1/bandwidth at the end
    if i0 >= min(nxt, n) - 8:
        return None
    env = np.abs(sig.hilbert(xb[i0:min(nxt, n)]))
    w = max(1, int(round(fs / f0)))
    smooth = np.convolve(env, np.ones(w) / w, mode="same")
    if smooth[: w * 2].max() < 10 * floor:
        return None
    below = np.flatnonzero(smooth < 3 * 1.25 * floor)
    i1 = i0 + (int(below[0]) if below.size else env.size)
    # the zero-phase band-pass also smears the next impact backwards by about 4/bandwidth
    i1 = min(i1, nxt - int(max(2 * period, 4 / (mb[1] - mb[0])) * fs), n - edge)
    if i1 - i0 < 3 * period * fs:
        return f"the decay window ({max(i1 - i0, 0) / fs:.2f} s) holds fewer than 3 periods"
    # the narrow band-pass rings for about 4/bandwidth after the impact: the peaks the log
    # decrement reads start after that (the fit's wider band needs no such wait)
    i0_ld = max(i0, on + int(4 / (mb[1] - mb[0]) * fs))
    try:
        ld = log_decrement(t, xb, f0, window=(i0_ld if i1 - i0_ld >= 3 * period * fs else i0, i1), band=mb)
    except DecayError as e:
        ld = str(e)
    return i0, i1, floor, ld, float(smooth[0]), src


def _joint_fit(t, x, found, freqs, shapes, j, band, k, c, ests, best_amp):
    """Per mode, a damped-sine fit on the record band-passed over [0.6 f, 1.8 f], of the
    mode and of every found neighbour the channel carries in that band.

    The band is wide so that the band-pass's own transient after an impact (about four
    of its time constants, 4/bandwidth) dies within the three periods the window skips;
    the mode's narrow analysis band would distort the first seconds of a low mode's
    decay (−3 % in ζ₁ of the model's release). The neighbours are fitted, not filtered."""
    fs = 1.0 / float(t[1] - t[0])
    for i in sorted(found):
        f0 = freqs[i]
        lo, hi = 0.6 * f0, 1.8 * f0
        # no neighbour on a band edge, half in and half out: the edge moves past it
        for fm in sorted(freqs):
            if hi / 1.25 < fm < 1.25 * hi:
                hi = 1.25 * fm
            if lo / 1.25 < fm < 1.25 * lo:
                lo = fm / 1.25
        lo, hi = max(lo, 0.5 * band[0]), min(hi, 0.45 * fs)
        ids = [m for m in range(len(freqs)) if lo < freqs[m] < hi and (m == i or abs(shapes[m][j]) >= 0.1)]
        i0, i1, floor, ld, amp, _ = found[i]
        mb = mode_band(f0, freqs)
        try:
            xw = bandpass(x, fs, f0, band=(lo, hi))
            z0 = [max(ld.zeta, 1e-4) if (m == i and not isinstance(ld, str)) else 0.01 for m in ids]
            fits = damped_sine_fit(t, xw, [freqs[m] for m in ids], window=(i0, i1), zeta0=z0)
            ft = fits[ids.index(i)]
            prob = ld if isinstance(ld, str) else ""
            if not (0 < ft.zeta < 0.5) or not (mb[0] < ft.frequency_hz < mb[1]):
                prob, ft = f"the damped-sine fit gave f = {ft.frequency_hz:.4g} Hz, ζ = {ft.zeta:.3g}", None
        except DecayError as e:
            prob, ft = str(e), None
        ests[i].append(DecayEstimate(k, c, None if isinstance(ld, str) else ld, ft, prob))
        if ft is not None and (best_amp[i] is None or amp > best_amp[i][0]):
            best_amp[i] = (amp, j, (i0, i1), floor)


def _combine(f0, ssim, fdd, shape, ests, best_amp, t, y, fs, mb) -> MeasuredMode:
    fits = [e.fit for e in ests if e.fit is not None]
    if not fits:
        # SSI's damping of a decay that has not died out is biased (the correlations of a
        # decaying signal over a finite record are not those of the system): no fallback
        why = next((e.problem for e in ests if e.problem), "no channel carries the mode 10 × above its noise after an impact")
        return MeasuredMode(f0, math.nan, (math.nan, math.nan), (math.nan, math.nan), "none", shape, ssim, fdd,
                            tuple(ests), None, f"no estimate: {why}")
    z = np.array([e.zeta for e in fits])
    f = np.array([e.frequency_hz for e in fits])
    sz = np.array([max((e.zeta_ci95[1] - e.zeta_ci95[0]) / (2 * 1.96), 1e-9) for e in fits])
    sf = np.array([max((e.frequency_ci95_hz[1] - e.frequency_ci95_hz[0]) / (2 * 1.96), 1e-12) for e in fits])
    wz, wf = 1 / sz**2, 1 / sf**2
    zbar, fbar = float(np.sum(wz * z) / wz.sum()), float(np.sum(wf * f) / wf.sum())
    hz, hf = 1.96 / math.sqrt(wz.sum()), 1.96 / math.sqrt(wf.sum())
    # estimates that disagree beyond their intervals: the interval covers their spread
    if len(fits) > 1:
        hz = max(hz, 1.96 * float(np.std(z, ddof=1)) / math.sqrt(len(fits)))
        hf = max(hf, 1.96 * float(np.std(f, ddof=1)) / math.sqrt(len(fits)))
    fci, zci = (fbar - hf, fbar + hf), (zbar - hz, zbar + hz)
    amp = None
    if best_amp is not None:
        _, j, win, floor = best_amp
        xb = bandpass(y[:, j], fs, f0, band=mb)
        amp = amplitude_dependence(t, xb, fbar, win, noise_rms=floor)
        if amp is not None:
            if amp.frequency_drifts:
                a, b = amp.frequency_range_hz
                fci = (min(fci[0], a), max(fci[1], b))
            if amp.zeta_drifts:
                a, b = amp.zeta_range
                zci = (min(zci[0], a), max(zci[1], b))
    return MeasuredMode(fbar, zbar, fci, zci, "damped_sine_fit", shape, ssim, fdd, tuple(ests), amp, "")
