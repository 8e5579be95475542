"""Measured acceleration records: reading CSV, LabVIEW .lvm and UFF 58, and cleaning them.

``read_record(path)`` returns a :class:`Record` in SI units on a uniform time base, with
a list of what was cleaned (``notes``, shown in the report). What is safe to fix is
fixed and noted; what is not is refused with :class:`ribbonopt.errors.ProblemError`
naming the file, the channel and the problem:

* fixed and noted: offset and linear trend; a jittery time column (resampled onto the
  mean step); a few isolated NaN/Inf samples (interpolated); mains hum at 50/60 Hz and
  its harmonics (notched); channels in g or mm/s² (converted to m/s²);
* noted: clipped samples (runs at the channel's extreme; the decay window avoids them);
  an all-zero channel when other channels carry data (it is dropped);
* refused: an empty record or a single sample, time going backwards or standing still,
  gaps of more than five steps, an unknown unit, more than 1 % non-finite samples, a
  record where every channel is zero.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.signal as sig

from ribbonopt.errors import ProblemError

__all__ = ["Record", "read_record", "clean_record", "UNIT_FACTORS", "parse_unit"]

G0 = 9.80665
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
                "samples": int(self.t_s.size), "sample_rate_hz": self.sample_rate_hz, "duration_s": self.duration_s,
                "cleaning": list(self.notes)}


def parse_unit(label: str, source: str, channel: str) -> float:
    u = label.strip().lower().replace(" ", "").replace("**", "^")
    for k, v in UNIT_FACTORS.items():
        if u == k.replace(" ", ""):
            return v
    raise ProblemError(f"unknown unit {label!r} of channel {channel!r}; allowed: {', '.join(UNIT_FACTORS)}",
                       file=source, key=channel)


_HEAD = re.compile(r"^\s*(?P<name>[^\[\(]+?)\s*[\[\(](?P<unit>[^\]\)]*)[\]\)]\s*$")


def _split_header(h: str, source: str, default_unit: str | None) -> tuple[str, str]:
    m = _HEAD.match(h)
    if m:
        return m.group("name").strip(), m.group("unit").strip()
    if default_unit is None:
        raise ProblemError(f"column {h!r} has no unit; write it as 'name [m/s^2]' or 'name [g]'", file=source, key=h)
    return h.strip(), default_unit


def _read_csv(path: Path, text: str) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ProblemError("the record is empty", file=str(path))
    dialect = csv.Sniffer().sniff(lines[0], delimiters=",;\t ") if len(lines[0]) > 0 else csv.excel
    rows = list(csv.reader(io.StringIO("\n".join(lines)), dialect))
    header = [h.strip() for h in rows[0]]
    body = rows[1:]
    if not body:
        raise ProblemError("the record has a header but no samples", file=str(path))
    tname, tunit = _split_header(header[0], str(path), "s")
    if tunit not in ("s", "ms"):
        raise ProblemError(f"unknown time unit {tunit!r}; allowed: s, ms", file=str(path), key=header[0])
    names, units = [], []
    for h in header[1:]:
        n, u = _split_header(h, str(path), None)
        names.append(n)
        units.append(u)
    try:
        arr = np.array([[float(v) if v.strip() else math.nan for v in r] for r in body], float)
    except ValueError as exc:
        raise ProblemError(f"a value is not a number ({exc})", file=str(path)) from None
    if arr.ndim != 2 or arr.shape[1] != len(header):
        raise ProblemError(f"rows have different lengths; the header has {len(header)} columns", file=str(path))
    t = arr[:, 0] * (1e-3 if tunit == "ms" else 1.0)
    return t, arr[:, 1:], names, units


def _read_lvm(path: Path, text: str) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
    """LabVIEW measurement text: a file header and a channel header, each ending with
    ***End_of_Header***, then a tab-separated block whose first column is X_Value."""
    if not text.startswith("LabVIEW Measurement"):
        raise ProblemError("not a LabVIEW .lvm file (no 'LabVIEW Measurement' first line)", file=str(path))
    parts = text.split("***End_of_Header***")
    if len(parts) < 3:
        raise ProblemError("the .lvm file has no channel header (two ***End_of_Header*** lines expected)", file=str(path))
    head = parts[1]
    sep = "\t"
    units, names, dt = [], [], None
    for ln in head.splitlines():
        cells = [c.strip() for c in ln.split(sep)]
        if not cells or not cells[0]:
            continue
        key = cells[0]
        if key == "Delta_X":
            dt = [float(c) for c in cells[1:] if c]
        elif key == "Y_Unit_Label":
            units = [c for c in cells[1:] if c]
    block = [ln for ln in parts[2].splitlines() if ln.strip()]
    if not block:
        raise ProblemError("the record is empty", file=str(path))
    cols = [c.strip() for c in block[0].split(sep)]
    if cols[0] != "X_Value":
        raise ProblemError(f"expected the column header 'X_Value …', got {cols[0]!r}", file=str(path))
    names = [c for c in cols[1:] if c and c != "Comment"]
    try:
        arr = np.array([[float(c) for c in ln.split(sep)[: 1 + len(names)]] for ln in block[1:]], float)
    except ValueError as exc:
        raise ProblemError(f"a value is not a number ({exc})", file=str(path)) from None
    if arr.size == 0:
        raise ProblemError("the record has a header but no samples", file=str(path))
    if not units:
        raise ProblemError("no Y_Unit_Label line in the channel header: the unit is unknown", file=str(path))
    if len(units) < len(names):
        units += [units[-1]] * (len(names) - len(units))
    t = arr[:, 0]
    if np.all(t == t[0]) and dt:  # LabVIEW writes X_Value only for the first row of some exports
        t = t[0] + dt[0] * np.arange(arr.shape[0])
    return t, arr[:, 1:], names, units[: len(names)]


def _read_uff(path: Path) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
    try:
        import pyuff
    except ImportError:
        raise ProblemError("reading UFF needs the optional package pyuff: pip install 'ribbonopt[uff]'", file=str(path)) from None
    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as exc:  # pyuff raises bare exceptions on malformed files
        raise ProblemError(f"not a readable UFF file ({exc})", file=str(path)) from None
    if isinstance(sets, dict):  # pyuff returns a lone set unwrapped
        sets = [sets]
    sets = [s for s in sets if s.get("type") == 58]
    if not sets:
        raise ProblemError("no UFF 58 (function at nodal DOF) data set in the file", file=str(path))
    n = min(len(s["data"]) for s in sets)
    t = np.asarray(sets[0]["x"], float)[:n]
    data = np.column_stack([np.asarray(s["data"], float)[:n].real for s in sets])
    names = [str(s.get("id1") or f"node{s.get('rsp_node')}") .strip() for s in sets]
    units = [str(s.get("ordinate_axis_units_lab") or "").strip() for s in sets]
    return t, data, names, units


def read_record(path: str | Path, *, mains_hz: float | None = None) -> Record:
    path = Path(path)
    try:
        if path.suffix.lower() in (".uff", ".unv"):
            t, data, names, units = _read_uff(path)
        else:
            text = path.read_text(encoding="utf-8", errors="replace")
            t, data, names, units = (_read_lvm if path.suffix.lower() == ".lvm" else _read_csv)(path, text)
    except FileNotFoundError:
        raise ProblemError("file not found", file=str(path)) from None
    except IsADirectoryError:
        raise ProblemError("is a folder, not a record", file=str(path)) from None
    return clean_record(str(path), t, data, names, units, mains_hz=mains_hz)


def clean_record(source: str, t, data, names, units, *, mains_hz: float | None = None) -> Record:
    t = np.asarray(t, float)
    data = np.asarray(data, float).reshape(t.size, -1) if t.size else np.zeros((0, len(names)))
    notes: list[str] = []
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
    if np.max(dt) > 5 * step:
        i = int(np.argmax(dt))
        raise ProblemError(f"a gap of {dt[i]:.4g} s (median step {step:.4g} s) at {t[i]:.6g} s; "
                           "split the record at the gap", file=source, key="time")
    factors = [parse_unit(u, source, n) for n, u in zip(names, units)]
    data = data * np.asarray(factors)[None, :]
    for n, u in zip(names, units):
        if parse_unit(u, source, n) != 1.0:
            notes.append(f"channel {n}: converted from {u} to m/s²")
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
        A = np.column_stack([np.ones_like(t), t - t.mean()])
        c = np.linalg.lstsq(A, x, rcond=None)[0]
        rms = float(np.std(x)) or 1.0
        if abs(c[0]) > 1e-3 * rms or abs(c[1]) * (t[-1] - t[0]) > 1e-3 * rms:
            notes.append(f"channel {n}: offset {c[0]:.3g} m/s² and trend {c[1]:.3g} m/s³ removed")
        data[:, j] = x - A @ c
    # mains hum
    fs = 1.0 / step
    for j, n in enumerate(names):
        for base in ((mains_hz,) if mains_hz else (50.0, 60.0)):
            removed = []
            for h in range(1, 6):
                f = base * h
                if f >= 0.45 * fs:
                    break
                if _has_line(data[:, j], fs, f):
                    b, a = sig.iirnotch(f, 30.0, fs)
                    data[:, j] = sig.filtfilt(b, a, data[:, j])
                    removed.append(f)
            if removed:
                notes.append(f"channel {n}: mains hum removed at {', '.join(f'{f:g}' for f in removed)} Hz")
    return Record(source, t, data, tuple(names), tuple(units), tuple(notes), tuple(clipped))


def _has_line(x: np.ndarray, fs: float, f: float) -> bool:
    """A narrow spectral line at f standing 20 dB above its neighbourhood."""
    n = min(x.size, int(fs * 20))
    if n < int(4 * fs / f):
        return False
    fr, P = sig.welch(x[-n:], fs=fs, nperseg=min(n, int(fs * 4)))
    k = int(np.argmin(np.abs(fr - f)))
    band = (np.abs(fr - f) > 1.5) & (np.abs(fr - f) < 6)
    return bool(band.any() and P[max(0, k - 1):k + 2].max() > 100 * np.median(P[band]))
