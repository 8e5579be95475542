"""Measured acceleration records: reading them (:mod:`ribbonopt.identify.readers`) and cleaning them.

``read_record(path)`` returns a :class:`Record` in SI units on a uniform time base, with
a list of what was cleaned (``notes``, shown in the report). What is safe to fix is
fixed and noted; what is not is refused with :class:`ribbonopt.errors.ProblemError`
naming the file, the channel and the problem:

* fixed and noted: offset and linear trend; a jittery time column (resampled onto the
  mean step); a few isolated NaN/Inf samples (interpolated); a block of them longer than a
  tenth of the shortest period analysed (the record is split there, its longest piece kept:
  identify/gaps.py); mains hum at 50/60 Hz and
  its harmonics (notched); channels in g or mm/s² (converted to m/s²);
* noted: clipped samples (runs at the channel's extreme; the decay window avoids them);
  an all-zero channel when other channels carry data (it is dropped);
* refused: an empty record or a single sample, time going backwards or standing still,
  gaps of more than five steps, an unknown unit, more than 1 % non-finite samples, a
  value beyond any accelerometer (MAX_ACCELERATION_M_PER_S2), a record where every
  channel is zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.signal as sig

from ribbonopt.errors import ProblemError
from ribbonopt.identify.gaps import MAX_GAP_PERIODS, longest_clean_piece, longest_gap_s
from ribbonopt.identify.readers import printable, read_raw

__all__ = ["Record", "read_record", "read_records", "clean_record", "UNIT_FACTORS", "parse_unit"]

G0 = 9.80665
#: The largest |acceleration| a record may hold: shock accelerometers reach 10⁵ g, so a
#: larger value is a unit slip, a wrong column or garbage, not a measurement.
MAX_ACCELERATION_M_PER_S2 = 1e6
#: Quality factor of the mains notches: −3 dB width f/Q (1.7 Hz at 50 Hz).
NOTCH_Q = 30.0
#: Accepted units of acceleration and their factor to m/s².
UNIT_FACTORS = {"m/s^2": 1.0, "m/s2": 1.0, "m/s²": 1.0, "ms-2": 1.0, "m s-2": 1.0, "g": G0, "mm/s^2": 1e-3,
                "mm/s2": 1e-3, "mm/s²": 1e-3, "mg": G0 * 1e-3}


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
                "cleaning": list(self.notes)}


def parse_unit(label: str, source: str, channel: str) -> float:
    u = label.strip().lower().replace(" ", "").replace("**", "^")
    for k, v in UNIT_FACTORS.items():
        if u == k.replace(" ", ""):
            return v
    raise ProblemError(f"unknown unit {printable(label)!r} of channel {printable(channel)!r}; allowed: "
                       f"{', '.join(UNIT_FACTORS)}", file=source, key=printable(channel))


def read_records(path: str | Path, *, mains_hz: float | None = None, max_frequency_hz: float | None = None) -> list[Record]:
    """Every record in a file (an .lvm file may hold several segments), cleaned
    (``max_frequency_hz``: see :func:`clean_record`)."""
    out = []
    raws = read_raw(path)
    count = len(raws)
    for k in range(count):
        r = raws[k]
        raws[k] = None  # a large record is not held twice while it is cleaned
        src = str(path) if count == 1 else f"{path}#segment{k + 1}"
        out.append(clean_record(src, r.t_s, r.data, list(r.channels), list(r.units), mains_hz=mains_hz,
                                time_resolution_s=r.time_resolution_s, format=r.format, notes=r.notes,
                                max_frequency_hz=max_frequency_hz))
    return out


def read_record(path: str | Path, *, mains_hz: float | None = None, max_frequency_hz: float | None = None) -> Record:
    """The file's one record; a file with several (non-contiguous .lvm segments) is refused here."""
    recs = read_records(path, mains_hz=mains_hz, max_frequency_hz=max_frequency_hz)
    if len(recs) > 1:
        raise ProblemError(f"the file holds {len(recs)} records (segments that do not continue in time); "
                           "read them with read_records", file=str(path))
    return recs[0]


def clean_record(source: str, t, data, names, units, *, mains_hz: float | None = None, time_resolution_s: float = 0.0,
                 format: str = "", notes=(), max_frequency_hz: float | None = None) -> Record:
    """A record in m/s² on a uniform time base; what was repaired is noted, what cannot be is refused.

    ``time_resolution_s`` is the rounding of the file's time values: deviations from a
    uniform grid within it are rounding (the step is then taken from the first and last
    sample), larger ones are jitter (resampled). ``max_frequency_hz``: the upper edge of the
    band to be analysed, which sets the longest gap of missing samples that is interpolated
    (identify/gaps.py; default: 0.45 of the sample rate).
    """
    t = np.asarray(t, float)
    data = np.asarray(data, float).reshape(t.size, -1) if t.size else np.zeros((0, len(names)))
    notes: list[str] = list(notes)
    if t.size == 0 or data.shape[1] == 0:
        raise ProblemError("the record is empty", file=source)
    if t.size < 2:
        raise ProblemError("the record has a single sample; a decay needs many periods", file=source)
    if not np.all(np.isfinite(t)):
        raise ProblemError("the time column has non-finite values", file=source, key="time")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise ProblemError(f"time goes backwards or stands still at sample {i + 1} "
                           f"({t[i]:.6g} s → {t[i + 1]:.6g} s)", file=source, key="time")
    step = float(np.median(dt))
    mean_step = float((t[-1] - t[0]) / (t.size - 1))
    off_grid = float(np.max(np.abs(t - (t[0] + mean_step * np.arange(t.size)))))
    # rounding moves each sample by half a digit, and the first and last sample tilt the grid by as much
    if time_resolution_s > 0 and off_grid <= 1.5 * time_resolution_s + 1e-9 * mean_step:
        # the file rounds its time values: the step is what first and last sample say
        if abs(step / mean_step - 1) > 1e-6:
            notes.append(f"time values rounded to {time_resolution_s:.1g} s: step {mean_step * 1e3:.7g} ms from the "
                         "first and last sample")
        t = t[0] + mean_step * np.arange(t.size)
        dt = np.diff(t)
        step = mean_step
    if np.max(dt) > 5 * step:
        i = int(np.argmax(dt))
        raise ProblemError(f"a gap of {dt[i]:.4g} s (median step {step:.4g} s) at {t[i]:.6g} s; "
                           "split the record at the gap", file=source, key="time")
    seen = set()
    for n in names:
        if n in seen:  # results, pairing and the report are per channel name
            raise ProblemError(f"channel name {n!r} appears twice; give each column its own name", file=source, key=n)
        seen.add(n)
    factors = [parse_unit(u, source, n) for n, u in zip(names, units)]
    _check_magnitudes(data, factors, names, units, t, source)
    data = np.array(data, float)  # one contiguous copy, converted in place
    data *= np.asarray(factors)[None, :]
    for n, u in zip(names, units):
        if parse_unit(u, source, n) != 1.0:
            notes.append(f"channel {n}: converted from {u} to m/s²")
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
            notes.append(f"channel {n}: {int(mask.sum())} clipped samples (at {x[mask][0]:.4g} m/s²); "
                         "the analysis window starts after them")
        clipped.append(mask)
    # jitter: resample onto the mean step
    jitter = float(np.max(np.abs(dt - step)) / step)
    if jitter > 1e-6:
        tu = t[0] + step * np.arange(int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1)
        data = np.column_stack([np.interp(tu, t, data[:, j]) for j in range(data.shape[1])])
        clipped = [np.interp(tu, t, m.astype(float)) > 0 for m in clipped]
        notes.append(f"time column not uniform (max deviation {100 * jitter:.2g} % of the step): "
                     f"resampled onto {step * 1e3:.6g} ms")
        t = tu
    # offset and linear trend
    for j, n in enumerate(names):
        x = data[:, j]
        tc = t - t.mean()
        c0, c1 = float(x.mean()), float(tc @ x / (tc @ tc))  # least-squares line, in closed form
        rms = float(np.std(x)) or 1.0
        if abs(c0) > 1e-3 * rms or abs(c1) * (t[-1] - t[0]) > 1e-3 * rms:
            notes.append(f"channel {n}: offset {c0:.3g} m/s² and trend {c1:.3g} m/s³ removed")
        x -= c0
        x -= c1 * tc
    # mains hum
    fs = 1.0 / step
    notched: set[float] = set()
    for j, n in enumerate(names):
        fr, P = _psd_for_lines(data[:, j], fs)
        removed = []
        for base in ((mains_hz,) if mains_hz else (50.0, 60.0)):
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
                  tuple(sorted(notched)))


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


def _check_magnitudes(data: np.ndarray, factors, names, units, t: np.ndarray, source: str) -> None:
    """Refuse an acceleration no sensor measures, before any arithmetic on it: a value near
    1e306 overflows the unit conversion, the squares of the spectra and the SVD (which then
    fails), with a screenful of RuntimeWarnings on the way."""
    for j, (n, f) in enumerate(zip(names, factors)):
        x = data[:, j]
        too_big = np.abs(x) > MAX_ACCELERATION_M_PER_S2 / f  # NaN compares False: left to the repair below
        if too_big.any():
            i = int(np.argmax(too_big))
            raise ProblemError(f"sample {i + 1} (at {t[i]:.6g} s) is {x[i]:.4g} {printable(units[j])}, beyond any "
                               f"accelerometer; allowed |a| up to {MAX_ACCELERATION_M_PER_S2:g} m/s² "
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
