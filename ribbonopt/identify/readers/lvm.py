"""LabVIEW Measurement files (.lvm text), in every layout LabVIEW writes.

Recognised by content (the first line ``LabVIEW Measurement``), whatever the file's name.
The file header says ``Separator`` (Tab or Comma), ``Decimal_Separator`` (point or
comma) and ``X_Columns``: ``One`` (one time column), ``Multi`` (a time column before
every channel), ``No`` (no time column: time from the channel header's ``X0`` and
``Delta_X``). A file may hold several segments, each with its own channel header, and
repeated file headers where runs were appended. Contiguous segments with the same
channels are joined; others become records of their own.

Time comes from the X column where there is one: LabVIEW rounds ``Delta_X`` in the
header (0.2 % off at 7 kHz on real files), and the note says so where only the header
exists.

Written here rather than taken from the registry: ``lvm-read`` pickles every file it
reads into a ``.pkl`` beside it and loads such a pickle in preference to the file (code
execution from a planted file), and hands ``X_Columns=Multi`` time columns on as
channels; ``lvmio`` parses the layouts but keeps only ``X0``/``Delta_X`` of a time
column, and parses cell by cell in Python (docs/identify.md has the comparison).
"""

from __future__ import annotations

import math
import re

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers.raw import RawRecord, printable, text_lines

__all__ = ["read_lvm", "is_lvm"]

_MAGIC = "LabVIEW Measurement"
_END = "***End_of_Header***"


def is_lvm(head: str) -> bool:
    return head.lstrip("\ufeff").startswith(_MAGIC)


class _Lines:
    def __init__(self, text: str):
        self.text = text
        self.lines = text.split("\n")
        # character offset of each line's start, for slicing a data block out as one string
        self.offsets = np.concatenate([[0], np.cumsum([len(s) + 1 for s in self.lines])]).astype(np.int64)


def _cells(line: str, sep: str) -> list[str]:
    return [c.strip() for c in line.rstrip("\r").split(sep)]


def _key(line: str) -> str:
    return re.split(r"[\t,]", line.strip(), maxsplit=1)[0].strip()


def read_lvm(text: str, source: str) -> list[RawRecord]:
    text = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
    L = _Lines(text)
    lines = L.lines
    if not is_lvm(lines[0]):
        raise ProblemError(f"not a LabVIEW .lvm file: the first line is {printable(lines[0])!r}, "
                           f"not {_MAGIC!r}", file=source)
    header, i = _file_header(lines, source)
    sep = {"tab": "\t", "comma": ","}.get(header.get("Separator", "Tab").lower())
    if sep is None:
        raise ProblemError(f"Separator {printable(header['Separator'])!r} in the file header; allowed: Tab, Comma",
                           file=source, key="Separator")
    dec = header.get("Decimal_Separator", ".") or "."
    if dec not in (".", ","):
        raise ProblemError(f"Decimal_Separator {printable(dec)!r}; allowed: '.' or ','", file=source, key="Decimal_Separator")
    if dec == "," and sep == ",":
        raise ProblemError("Decimal_Separator is a comma and so is the Separator: the numbers cannot be read",
                           file=source, key="Decimal_Separator")
    xcols = header.get("X_Columns", "One") or "One"
    if xcols not in ("No", "One", "Multi"):
        raise ProblemError(f"X_Columns {printable(xcols)!r}; allowed: No, One, Multi", file=source, key="X_Columns")
    segments = []
    n = len(lines)
    while i < n:
        line = lines[i]
        if not line.replace(sep, "").strip():
            i += 1
            continue
        if _key(line) == _MAGIC:  # a repeated file header (LabVIEW appended a run)
            _, i = _file_header(lines[i:], source, offset=i)
            continue
        seg, i = _segment(L, i, sep, dec, xcols, source, len(segments) + 1)
        segments.append(seg)
    if not segments:
        raise ProblemError("the .lvm file has no data segment (a channel header ending in ***End_of_Header***, "
                           "a column line and rows)", file=source)
    return _join_contiguous(segments)


def _file_header(lines: list[str], source: str, offset: int = 0) -> tuple[dict, int]:
    fields: dict[str, str] = {}
    sep = "\t"
    for k, line in enumerate(lines[1:], start=1):
        key = _key(line)
        if key == _END:
            return fields, offset + k + 1
        if key == "Separator":
            val = re.split(r"[\t,]", line.strip(), maxsplit=1)
            fields["Separator"] = val[1].strip(" \t,") if len(val) > 1 else ""
            sep = "," if fields["Separator"].lower() == "comma" else "\t"
            continue
        if not key:
            continue
        parts = line.rstrip("\r").split(sep)
        if key == "Decimal_Separator" and sep == "," and line.strip().startswith("Decimal_Separator,,"):
            fields[key] = ","
        else:
            fields[key] = parts[1].strip() if len(parts) > 1 else ""
    raise ProblemError(f"the file header has no {_END} line", file=source, key="header")


def _segment(L: _Lines, i: int, sep: str, dec: str, xcols: str, source: str, number: int):
    lines = L.lines
    head: dict[str, list[str]] = {}
    start = i
    while i < len(lines) and _key(lines[i]) != _END:
        c = _cells(lines[i], sep)
        if c and c[0]:
            head[c[0]] = c[1:]
        i += 1
    if i >= len(lines):
        raise ProblemError(f"segment {number} (line {start + 1}): the channel header has no {_END} line",
                           file=source, key=f"segment {number}")
    i += 1
    while i < len(lines) and not lines[i].replace(sep, "").strip():
        i += 1
    if i >= len(lines):
        raise ProblemError(f"segment {number}: no column line after the channel header", file=source, key=f"segment {number}")
    cols = _cells(lines[i], sep)
    while cols and not cols[-1]:
        cols.pop()
    if cols and cols[-1].lower() == "comment":
        cols.pop()
    x_idx = [k for k, c in enumerate(cols) if c == "X_Value"]
    ch_idx = [k for k, c in enumerate(cols) if c != "X_Value"]
    if not ch_idx:
        raise ProblemError(f"segment {number}: the column line {printable(lines[i])!r} names no channel",
                           file=source, key=f"segment {number}")
    if xcols == "One" and x_idx[:1] != [0]:
        raise ProblemError(f"segment {number}: X_Columns is One but the column line does not start with X_Value "
                           f"(it is {printable(lines[i])!r})", file=source, key="X_Columns")
    if xcols == "Multi" and len(x_idx) != len(ch_idx):
        raise ProblemError(f"segment {number}: X_Columns is Multi but the column line has {len(x_idx)} X_Value columns "
                           f"for {len(ch_idx)} channels", file=source, key="X_Columns")
    first = i + 1
    i = _block_end(L, first, sep)
    if i == first:
        raise ProblemError(f"segment {number}: the channel header is followed by no samples", file=source,
                           key=f"segment {number}")
    block = L.text[L.offsets[first]:L.offsets[i]]
    if dec == ",":
        block = block.replace(",", ".")
    use = x_idx + ch_idx if xcols != "No" else ch_idx
    arr = _numbers(block, sep, use, source, number, first)
    names = tuple(printable(cols[k]) for k in ch_idx)
    units = _per_channel(head, "Y_Unit_Label", len(ch_idx))
    if units is None:
        raise ProblemError(f"segment {number}: no Y_Unit_Label line in the channel header: the unit is unknown",
                           file=source, key="Y_Unit_Label")
    notes = []
    nx = len(x_idx) if xcols != "No" else 0
    data = arr[:, nx:]
    dx_text = _per_channel(head, "Delta_X", len(ch_idx))
    if xcols == "No":
        x0 = _number(_per_channel(head, "X0", len(ch_idx)), 0, dec, "X0", source, number, default=0.0)
        dx = _number(dx_text, 0, dec, "Delta_X", source, number, default=None)
        if dx is None or not dx > 0:
            raise ProblemError(f"segment {number}: X_Columns is No and the channel header has no positive Delta_X: "
                               "the sample time is unknown", file=source, key="Delta_X")
        t = x0 + dx * np.arange(data.shape[0])
        digit = _digit(dx_text[0].replace(",", "."))
        off = f"up to {100 * 0.5 * digit / dx:.2g} % off the real step" if digit else "its rounding unknown"
        notes.append(f"no time column: time from the header's X0 and Delta_X ({dx_text[0]} s, {off})")
        resolution = 0.0
    else:
        X = arr[:, :nx]
        t = X[:, 0]
        resolution = max(_digit(_first_cell(lines[k], sep, x_idx[0]).replace(",", ".")) for k in (first, i - 1))
        if nx > 1:
            dev = np.max(np.abs(X - X[:, :1]))
            if dev > max(2 * resolution, 1e-12):
                raise ProblemError(f"segment {number}: the channels' time columns differ by up to {dev:.3g} s: channels "
                                   "sampled on different time bases cannot be analysed together", file=source,
                                   key="X_Value")
        if dx_text and dx_text[0]:
            dx_head = _number(dx_text, 0, dec, "Delta_X", source, number, default=None)
            if dx_head is not None and dx_head <= 0:
                notes.append(f"the header's Delta_X ({dx_text[0]} s) is not a positive step; the time column was used")
            elif dx_head and data.shape[0] > 2:
                step = (t[-1] - t[0]) / (t.size - 1)
                if abs(dx_head / step - 1) > 1e-4:
                    notes.append(f"the header's Delta_X ({dx_text[0]} s) is {100 * (dx_head / step - 1):+.2g} % off the "
                                 f"step of the time column ({step:.6g} s); the time column was used")
    return RawRecord(t, data, names, tuple(printable(u) for u in units), f"lvm (X_Columns={xcols}, separator "
                     f"{'tab' if sep == chr(9) else 'comma'}, decimal {'comma' if dec == ',' else 'point'})",
                     tuple(notes), resolution), i


def _ends_block(line: str, sep: str) -> bool:
    """A blank line (separators and spaces only) or a new channel or file header ends a
    segment's samples."""
    return not line.replace(sep, "").strip() or _key(line) in ("Channels", _MAGIC)


#: Lines that may end a segment's samples (a superset of :func:`_ends_block`, which has the
#: last word), by separator: ``\s`` and ``str.strip`` agree on what is a space.
_STOP = {sep: re.compile(rf"^(?:[^\S\n]|{re.escape(sep)})*$|^[^\S\n]*(?:Channels|{re.escape(_MAGIC)})[^\S\n]*(?:[\t,]|$)", re.M)
         for sep in ("\t", ",")}


def _block_end(L: _Lines, first: int, sep: str) -> int:
    """The index of the first line from ``first`` on that ends the samples (len(lines) if
    none does). A regex search over the text finds the candidates: testing each of a 12 s
    7.3 kHz record's 87 600 lines in Python took 0.35 s, 40 % of reading the file."""
    if first >= len(L.lines):
        return len(L.lines)
    pos = int(L.offsets[first])
    while True:
        m = _STOP[sep].search(L.text, pos)
        if m is None:
            return len(L.lines)
        k = int(np.searchsorted(L.offsets, m.start(), side="right")) - 1
        if _ends_block(L.lines[k], sep):
            return k
        pos = int(L.offsets[k + 1])


def _first_cell(line: str, sep: str, k: int) -> str:
    c = line.split(sep)
    return c[k].strip() if k < len(c) else ""


def _per_channel(head: dict, key: str, n: int) -> list[str] | None:
    v = head.get(key)
    if v is None:
        return None
    v = [c for c in v if c != ""]
    if not v:
        return None
    return v + [v[-1]] * (n - len(v)) if len(v) < n else v[:n]


def _number(cells, k, dec, key, source, number, default):
    if not cells:
        return default
    s = cells[k].replace(",", ".") if dec == "," else cells[k]
    try:
        v = float(s)
    except ValueError:
        raise ProblemError(f"segment {number}: {key} {printable(cells[k])!r} is not a number", file=source, key=key) from None
    if not math.isfinite(v):
        raise ProblemError(f"segment {number}: {key} {printable(cells[k])!r} is not finite", file=source, key=key)
    return v


def _digit(cell: str) -> float:
    m = re.match(r"^[-+]?\d*\.(\d+)$", cell.strip())
    return 10.0 ** -len(m.group(1)) if m else 0.0


def _numbers(block: str, sep: str, use: list[int], source: str, number: int, first_line: int) -> np.ndarray:
    try:
        arr = np.loadtxt(text_lines(block), delimiter=sep, usecols=use, comments=None, dtype=float, ndmin=2)
    except ValueError:
        rows = []
        for r, ln in enumerate(block.split("\n")):
            if not ln.strip():
                continue
            c = ln.split(sep)
            row = []
            for k in use:
                cell = c[k].strip() if k < len(c) else ""
                try:
                    row.append(float(cell) if cell else math.nan)
                except ValueError:
                    raise ProblemError(f"segment {number}, line {first_line + r + 1}: {printable(cell)!r} is not a number",
                                       file=source, key=f"segment {number}") from None
            rows.append(row)
        arr = np.array(rows, float).reshape(-1, len(use))
    return arr


def _join_contiguous(segs: list[RawRecord]) -> list[RawRecord]:
    out = [segs[0]]
    for s in segs[1:]:
        p = out[-1]
        step = (p.t_s[-1] - p.t_s[0]) / max(p.t_s.size - 1, 1)
        same = s.channels == p.channels and s.units == p.units
        if same and step > 0 and abs(s.t_s[0] - (p.t_s[-1] + step)) <= 0.5 * step:
            out[-1] = RawRecord(np.concatenate([p.t_s, s.t_s]), np.vstack([p.data, s.data]), p.channels, p.units,
                                p.format, tuple(dict.fromkeys(p.notes + s.notes)), max(p.time_resolution_s, s.time_resolution_s))
        else:
            out.append(s)
    if len(out) > 1:
        out = [RawRecord(r.t_s, r.data, r.channels, r.units, r.format,
                         r.notes + (f"segment {k + 1} of {len(out)} in the file (segments that do not continue in time are "
                                    "analysed as records of their own)",), r.time_resolution_s)
               for k, r in enumerate(out)]
    elif len(segs) > 1:
        out = [RawRecord(out[0].t_s, out[0].data, out[0].channels, out[0].units, out[0].format,
                         out[0].notes + (f"{len(segs)} contiguous segments joined",), out[0].time_resolution_s)]
    return out
