"""Measured acceleration records: reading them (:mod:`ribbonopt.identify.readers`) and cleaning them.

``read_record(path)`` returns a :class:`Record` in SI units on a uniform time base, with
a list of what was cleaned (``notes``, shown in the report). What is safe to fix is
fixed and noted; what is not is refused with :class:`ribbonopt.errors.ProblemError`
naming the file, the channel and the problem:

* fixed and noted: offset and linear trend; a few isolated NaN/Inf samples
  (interpolated); a block of them longer than a tenth of the shortest period analysed (the
  record is split there, its longest piece kept: identify/gaps.py); mains hum at 50/60 Hz
  and its harmonics (notched); every channel converted to the SI unit of its quantity
  (:mod:`~ribbonopt.identify.quantities`: g or mm/s² to m/s², µm/m to m/m, kN to N, deg
  to rad …);
* the time column (:mod:`~ribbonopt.identify.timebase`): gaps, repeated stamps and jitter
  noted; the record split at gaps; samples taken as uniform, or interpolated from their
  stamps when ``resample`` is asked;
* noted: clipped samples (runs at the channel's extreme; the decay window avoids them);
  an all-zero channel when other channels carry data (it is dropped); channels that are
  not acceleration (skipped unless named);
* refused: an empty record or a single sample, time going backwards or standing still,
  an unknown unit, more than 1 % non-finite samples, a value beyond any sensor of its
  quantity (MAX_ACCELERATION_M_PER_S2 for acceleration, MAX_SI_MAGNITUDE for the others),
  a record where every channel is zero, a record without an acceleration channel when
  none is named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.signal as sig

from ribbonopt.errors import ProblemError
from ribbonopt.identify.gaps import MAX_GAP_PERIODS, longest_clean_piece, longest_gap_s
from ribbonopt.identify.quantities import G0, QUANTITIES, unit_of
from ribbonopt.identify.readers import printable, read_raw
from ribbonopt.identify.timebase import TimeBase, regularise

__all__ = ["Record", "read_record", "read_records", "clean_record", "UNIT_FACTORS", "parse_unit", "G0"]

#: The largest |acceleration| a record may hold: shock accelerometers reach 10⁵ g, so a
#: larger value is a unit slip, a wrong column or garbage, not a measurement.
MAX_ACCELERATION_M_PER_S2 = 1e6
#: The largest magnitude, in its SI unit, of a channel of another quantity (strain in m/m,
#: force in N, inclination in rad, temperature in K, displacement in m): far beyond any
#: footbridge sensor, and far below where the arithmetic overflows.
MAX_SI_MAGNITUDE = 1e12
#: Quality factor of the mains notches: −3 dB width f/Q (1.7 Hz at 50 Hz).
NOTCH_Q = 30.0
#: Accepted units of acceleration and their factor to m/s² (the other quantities:
#: :data:`ribbonopt.identify.quantities.QUANTITIES`).
UNIT_FACTORS = dict(QUANTITIES[0].units)


@dataclass(frozen=True)
class Record:
    source: str
    t_s: np.ndarray  # (n,), uniform
    data: np.ndarray  # (n, channels), m/s²
    channels: tuple[str, ...]
    units_in: tuple[str, ...]
    notes: tuple[str, ...] = field(default=())
    clipped: tuple[np.ndarray, ...] = field(default=())  # per channel: boolean mask of clipped samples
    format: str = ""  # what the reader found: "csv (semicolon-separated)", "lvm (X_Columns=Multi, …)", …
    notched_hz: tuple[float, ...] = field(default=())  # mains lines notched out of some channel (Q = NOTCH_Q)
    quantities: tuple[str, ...] = field(default=())  # per channel: acceleration, strain … (empty: all acceleration)
    skipped: tuple[str, ...] = field(default=())  # channels of the file not analysed: "name [unit] (quantity)"
    time_base: TimeBase | None = None

    def quantity(self, name: str) -> str:
        return self.quantities[self.channels.index(name)] if self.quantities else "acceleration"

    @property
    def sample_rate_hz(self) -> float:
        return 1.0 / float(self.t_s[1] - self.t_s[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def channel(self, name: str) -> np.ndarray:
        if name not in self.channels:
            raise ProblemError(f"no channel {name!r}; channels: {', '.join(self.channels)}", file=self.source, key="channel")
        return self.data[:, self.channels.index(name)]

    def provenance(self) -> dict:
        return {"file": self.source, "channels": list(self.channels), "units_in": list(self.units_in),
                "format": self.format, "samples": int(self.t_s.size), "sample_rate_hz": self.sample_rate_hz, "duration_s": self.duration_s,
                "cleaning": list(self.notes), "quantities": list(self.quantities or ["acceleration"] * len(self.channels)),
                "skipped_channels": list(self.skipped),
                "time_base": None if self.time_base is None else self.time_base.to_json(),
                "warnings": [n for n in self.notes if _is_warning(n)]}


def _is_warning(note: str) -> bool:
    """Notes that say the file is not what it should be (the rest record routine repairs)."""
    return any(w in note for w in ("gap", "repeated", "jitter", "written twice", "left out", "skipped", "clipped",
                                   "NaN/Inf"))


def parse_unit(label: str, source: str, channel: str) -> float:
    """The factor from ``label`` to the SI unit of its quantity (m/s² for acceleration)."""
    return unit_of(label, source, channel).factor


def _select(raw, src: str, channels) -> tuple[list[int], list[str], list[str]]:
    """(columns analysed, their quantities, the skipped channels described)."""
    kinds = [unit_of(u, src, c).quantity.name for c, u in zip(raw.channels, raw.units)]
    desc = [f"{c} [{u}] ({k})" for c, u, k in zip(raw.channels, raw.units, kinds)]
    if channels:
        missing = [c for c in channels if c not in raw.channels]
        if missing:
            raise ProblemError(f"no channel {missing[0]!r}; channels: {', '.join(desc)}", file=src, key="channel")
        cols = [raw.channels.index(c) for c in channels]
    else:
        cols = [j for j, k in enumerate(kinds) if k == "acceleration"]
        if not cols:
            raise ProblemError("no acceleration channel (m/s², g, mg …); the record's channels: " + ", ".join(desc)
                               + "; name the one to analyse with --channel (it is analysed by SSI)", file=src,
                               key="channel")
    skipped = [desc[j] for j in range(len(kinds)) if j not in cols]
    return cols, [kinds[j] for j in cols], skipped


def read_records(path: str | Path, *, mains_hz: float | None = None, channels=None, units=None,
                 resample: bool = False, max_frequency_hz: float | None = None) -> list[Record]:
    """Every record in a file, cleaned: an .lvm file may hold several segments, and a
    record with gaps in its time column is split at them (:mod:`~ribbonopt.identify.timebase`).

    Parameters
    ----------
    channels : sequence of str, optional
        The channels to analyse, of any quantity; default every acceleration channel
        (the others are named in the notes as skipped).
    units : sequence of str, optional
        The unit of every column, time first, for delimited text without a header
        (``["s", "g", "g"]``); with a header, they replace the header's.
    resample : bool
        Interpolate jittered samples from their time stamps onto a uniform grid (and
        over gaps of up to :data:`~ribbonopt.identify.timebase.FILL_MAX_SAMPLES`
        samples); by default they are taken as uniform.
    max_frequency_hz : float, optional
        The upper edge of the band to be analysed (see :func:`clean_record`).
    """
    out = []
    raws = read_raw(path, units=units)
    count = len(raws)
    for k in range(count):
        r = raws[k]
        raws[k] = None  # a large record is not held twice while it is cleaned
        src = str(path) if count == 1 else f"{path}#segment{k + 1}"
        cols, kinds, skipped = _select(r, src, channels)
        notes = list(r.notes)
        if skipped:
            notes.append("channels skipped (not acceleration; --channel NAME analyses one by SSI): " + ", ".join(skipped))
        data = r.data if len(cols) == r.data.shape[1] else r.data[:, cols]
        parts = regularise(r.t_s, data, source=src, resolution_s=r.time_resolution_s, resample=resample,
                           start=r.start_time)
        for p in parts:
            psrc = src if not p.index else f"{src}#part{p.index}"
            out.append(clean_record(psrc, p.t_s, p.data, [r.channels[j] for j in cols], [r.units[j] for j in cols],
                                    mains_hz=mains_hz, format=r.format, notes=notes + list(p.notes),
                                    time_base=p.time_base, skipped=skipped, uniform=True,
                                    max_frequency_hz=max_frequency_hz))
    return out


def read_record(path: str | Path, *, mains_hz: float | None = None, **options) -> Record:
    """The file's one record; a file with several (non-contiguous .lvm segments, a record
    split at a gap) is refused here. ``options`` as :func:`read_records`."""
    recs = read_records(path, mains_hz=mains_hz, **options)
    if len(recs) > 1:
        raise ProblemError(f"the file holds {len(recs)} records (segments that do not continue in time); "
                           "read them with read_records", file=str(path))
    return recs[0]


def clean_record(source: str, t, data, names, units, *, mains_hz: float | None = None, time_resolution_s: float = 0.0,
                 format: str = "", notes=(), resample: bool = False, time_base: TimeBase | None = None, skipped=(),
                 uniform: bool = False, max_frequency_hz: float | None = None) -> Record:
    """A record in SI units on a uniform time base; what was repaired is noted, what cannot be is refused.

    ``time_resolution_s`` is the rounding of the file's time values: deviations from a
    uniform grid within it are rounding (the step is then taken from the first and last
    sample), larger ones are jitter (:func:`~ribbonopt.identify.timebase.regularise`;
    ``resample`` as there). A gap is refused here: :func:`read_records` splits a record
    at its gaps. ``uniform``: ``t`` is already regular (from ``regularise``).
    ``max_frequency_hz``: the upper edge of the band to be analysed, which sets the longest
    block of missing samples that is interpolated (identify/gaps.py; default: 0.45 of the
    sample rate).
    """
    t = np.asarray(t, float)
    data = np.asarray(data, float).reshape(t.size, -1) if t.size else np.zeros((0, len(names)))
    notes: list[str] = list(notes)
    if t.size == 0 or data.shape[1] == 0:
        raise ProblemError("the record is empty", file=source)
    if t.size < 2:
        raise ProblemError("the record has a single sample; a decay needs many periods", file=source)
    if not uniform:
        parts = regularise(t, data, source=source, resolution_s=time_resolution_s, resample=resample)
        if len(parts) > 1:
            g = parts[0].time_base.gaps[0]
            raise ProblemError(f"a gap of {g.length_s:.4g} s (median step {parts[0].time_base.step_s:.4g} s) at "
                               f"{g.at_s:.6g} s; split the record at the gap (read_records does)", file=source,
                               key="time")
        t, data, time_base = parts[0].t_s, parts[0].data, parts[0].time_base
        notes += [n for n in parts[0].notes if n not in notes]
    step = float((t[-1] - t[0]) / (t.size - 1))
    seen = set()
    for n in names:
        if n in seen:  # results, pairing and the report are per channel name
            raise ProblemError(f"channel name {n!r} appears twice; give each column its own name", file=source, key=n)
        seen.add(n)
    matches = [unit_of(u, source, n) for n, u in zip(names, units)]
    si = [m.quantity.si_unit for m in matches]
    _check_magnitudes(data, matches, names, units, t, source)
    # one copy, column by column contiguous (a strided column makes every dot product slow)
    data = np.array(data, float, order="F")
    for j, (n, u, m) in enumerate(zip(names, units, matches)):
        if m.factor != 1.0 or m.offset:
            data[:, j] *= m.factor
            if m.offset:
                data[:, j] += m.offset
            notes.append(f"channel {n}: converted from {u} to {m.quantity.si_unit}")
    t, data = _split_at_long_gaps(t, data, step, max_frequency_hz, names, source, notes)
    # non-finite samples: a few isolated ones are interpolated
    for j, n in enumerate(names):
        bad = ~np.isfinite(data[:, j])
        if bad.any():
            frac = bad.mean()
            if frac > 0.01:
                raise ProblemError(f"{100 * frac:.1f} % of the samples are NaN or Inf (at most 1 % can be repaired)",
                                   file=source, key=n)
            data[bad, j] = np.interp(t[bad], t[~bad], data[~bad, j])
            notes.append(f"channel {n}: {int(bad.sum())} NaN/Inf samples interpolated")
    # all-zero channels
    zero = [j for j in range(data.shape[1]) if np.all(data[:, j] == 0)]
    if len(zero) == data.shape[1]:
        raise ProblemError("every channel is zero: nothing was measured", file=source, key=names[0])
    if zero:
        for j in zero:
            notes.append(f"channel {names[j]}: all zero, dropped")
        keep = [j for j in range(data.shape[1]) if j not in zero]
        data, names, units = data[:, keep], [names[j] for j in keep], [units[j] for j in keep]
        matches, si = [matches[j] for j in keep], [si[j] for j in keep]
    # clipping: runs of ≥ 3 samples at the channel's extreme
    clipped = []
    for j, n in enumerate(names):
        x = data[:, j]
        mask = np.zeros(x.size, bool)
        for ext in (x.max(), x.min()):
            at = x == ext
            if at.sum() >= 3:
                run = np.convolve(at.astype(int), np.ones(3, int), mode="same") >= 2
                mask |= at & run
        if mask.sum() >= 3:
            notes.append(f"channel {n}: {int(mask.sum())} clipped samples (at {x[mask][0]:.4g} {si[j]}); "
                         "the analysis window starts after them")
        clipped.append(mask)
    # offset and linear trend
    tc = t - t.mean()
    tt = float(np.sum(tc * tc))
    for j, n in enumerate(names):
        x = data[:, j]
        # least-squares line, in closed form (a plain sum: a BLAS dot on a busy machine waits for its threads)
        c0, c1 = float(x.mean()), float(np.sum(tc * x) / tt)
        rms = float(np.std(x)) or 1.0
        if abs(c0) > 1e-3 * rms or abs(c1) * (t[-1] - t[0]) > 1e-3 * rms:
            notes.append(f"channel {n}: offset {c0:.3g} {si[j]} and trend {c1:.3g} {matches[j].quantity.rate_unit} removed")
        x -= c0
        x -= c1 * tc
    # mains hum
    fs = 1.0 / step
    notched: set[float] = set()
    bases = (mains_hz,) if mains_hz else (50.0, 60.0)
    for j, n in enumerate(names):
        if min(bases) >= 0.45 * fs:  # no mains line below the band edge (100 Hz sampling): nothing to look at
            break
        fr, P = _psd_for_lines(data[:, j], fs)
        removed = []
        for base in bases:
            for h in range(1, 6):
                f = base * h
                if f >= 0.45 * fs:
                    break
                if _has_line(fr, P, f):
                    b, a = sig.iirnotch(f, NOTCH_Q, fs)
                    data[:, j] = sig.filtfilt(b, a, data[:, j])
                    removed.append(f)
                    notched.add(f)
        if removed:
            notes.append(f"channel {n}: mains hum removed at {', '.join(f'{f:g}' for f in removed)} Hz")
    return Record(source, t, data, tuple(names), tuple(units), tuple(notes), tuple(clipped), format,
                  tuple(sorted(notched)), tuple(m.quantity.name for m in matches), tuple(skipped), time_base)


def _split_at_long_gaps(t, data, step, max_frequency_hz, names, source, notes):
    """The record's longest piece free of gaps too long to interpolate (identify/gaps.py);
    what was dropped is noted."""
    missing = ~np.isfinite(data)
    if not missing.any():
        return t, data
    f_hi = min(max_frequency_hz or math.inf, 0.45 / step)  # the band's upper edge, at most what the rate resolves
    limit = max(1, int(math.floor(longest_gap_s(f_hi) / step + 1e-9)))
    (a, b), long = longest_clean_piece(missing, limit)
    if not long:
        return t, data
    if b - a < 2:
        raise ProblemError("every stretch between the blocks of missing samples is a sample or less", file=source)
    gaps = "; ".join(f"{t[i]:.6g}–{t[j - 1]:.6g} s ({j - i} samples in "
                     + ", ".join(names[c] for c in np.flatnonzero(missing[i:j].any(axis=0))) + ")" for i, j in long[:3])
    more = f" and {len(long) - 3} more" if len(long) > 3 else ""
    notes.append(f"missing samples {gaps}{more}: longer than {MAX_GAP_PERIODS:g} of the shortest period analysed "
                 f"({1e3 * longest_gap_s(f_hi):.3g} ms at {f_hi:.4g} Hz; at most {limit} sample{'s' * (limit > 1)} "
                 "interpolated), so not interpolated; the record is split there and its longest "
                 f"piece, {t[a]:.6g}–{t[b - 1]:.6g} s, analysed ({t.size - (b - a)} samples left out)")
    return t[a:b], data[a:b]


def _check_magnitudes(data: np.ndarray, matches, names, units, t: np.ndarray, source: str) -> None:
    """Refuse a value no sensor measures, before any arithmetic on it: a value near 1e306
    overflows the unit conversion, the squares of the spectra and the SVD (which then
    fails), with a screenful of RuntimeWarnings on the way."""
    for j, (n, m) in enumerate(zip(names, matches)):
        x = data[:, j]
        accel = m.quantity.name == "acceleration"
        limit = MAX_ACCELERATION_M_PER_S2 if accel else MAX_SI_MAGNITUDE
        # in the file's unit, so that the test itself cannot overflow; NaN compares False (repaired below)
        too_big = np.abs(x) > (limit + abs(m.offset)) / m.factor
        if too_big.any():
            i = int(np.argmax(too_big))
            sensor = "accelerometer" if accel else f"{m.quantity.name} sensor"
            raise ProblemError(f"sample {i + 1} (at {t[i]:.6g} s) is {x[i]:.4g} {printable(units[j])}, beyond any "
                               f"{sensor}; allowed up to {limit:g} {m.quantity.si_unit} "
                               f"({int(too_big.sum())} samples beyond it): check the unit and the column",
                               file=source, key=n)


def _psd_for_lines(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Welch spectrum of the last 20 s at about 0.25 Hz resolution (a power-of-two segment)."""
    n = min(x.size, int(fs * 20))
    nper = min(n, 1 << int(math.ceil(math.log2(max(fs * 4, 8)))))
    return sig.welch(x[-n:], fs=fs, nperseg=nper)


def _has_line(fr: np.ndarray, P: np.ndarray, f: float) -> bool:
    """A narrow spectral line at f standing 20 dB above its neighbourhood."""
    if fr.size < 8 or fr[1] - fr[0] > 0.25 * f:
        return False
    k = int(np.argmin(np.abs(fr - f)))
    band = (np.abs(fr - f) > 1.5) & (np.abs(fr - f) < 6)
    return bool(band.any() and P[max(0, k - 1):k + 2].max() > 100 * np.median(P[band]))
