"""Delimited text (CSV): comma, semicolon or tab, decimal point or decimal comma.

The layout: optional ``#`` comment lines, one header line ``time [s], name [unit], …``
(time in s or ms), then one row per sample. The separator is the one that splits the
header and the first data row into the same number of cells; a decimal comma is taken
when the separator is not a comma and the numbers carry commas. Parsing is numpy's C
reader (``np.loadtxt``), so 600 000 rows × 3 channels read in under a second.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers.raw import RawRecord, printable, text_lines, split_header

__all__ = ["read_delimited"]

_SEPARATORS = {",": "comma", ";": "semicolon", "\t": "tab"}
_NUMBER_COMMA = re.compile(r"^\s*[-+]?\d+,\d*([eE][-+]?\d+)?\s*$")


def _first_lines(text: str, count: int) -> list[tuple[int, str]]:
    out = []
    start = 0
    lineno = 0
    while len(out) < count and start < len(text):
        end = text.find("\n", start)
        end = len(text) if end < 0 else end
        line = text[start:end].rstrip("\r")
        lineno += 1
        if line.strip() and not line.lstrip().startswith("#"):
            out.append((lineno, line))
        start = end + 1
    return out


def _choose_separator(header: str, row: str, source: str) -> str:
    fits = [s for s in _SEPARATORS if header.count(s) >= 1 and header.count(s) == row.count(s)]
    if not fits:
        # a single column has no separator at all: one time column and nothing measured
        if not any(s in header for s in _SEPARATORS):
            raise ProblemError("the header has a single column: a record needs a time column and at least one channel "
                               "(separators: comma, semicolon or tab)", file=source)
        raise ProblemError("the header and the first row split into different numbers of columns with every separator "
                           f"(comma, semicolon, tab); header {printable(header)!r}, first row {printable(row)!r}", file=source)
    # a semicolon or tab that fits wins over a comma that fits (the comma is then the decimal sign)
    for s in ("\t", ";", ","):
        if s in fits:
            return s
    return fits[0]


def read_delimited(text: str, source: str) -> RawRecord:
    head = _first_lines(text, 3)
    if not head:
        raise ProblemError("the record is empty", file=source)
    if len(head) < 2:
        raise ProblemError("the record has a header but no samples", file=source)
    (hline_no, header), (_, row) = head[0], head[1]
    sep = _choose_separator(header, row, source)
    cells = [c.strip() for c in row.split(sep)]
    decimal_comma = sep != "," and any(_NUMBER_COMMA.match(c) for c in cells)
    cols = [h.strip() for h in header.split(sep)]
    tname, tunit = split_header(cols[0], source, "s")
    if tunit not in ("s", "ms"):
        raise ProblemError(f"unknown time unit {printable(tunit)!r}; allowed: s, ms", file=source, key=printable(cols[0]))
    names, units = [], []
    for h in cols[1:]:
        n, u = split_header(h, source, None)
        names.append(n)
        units.append(u)
    body_start = _offset_after_line(text, hline_no)
    arr = _parse_numbers(text, body_start, sep, len(cols), source, decimal_comma)
    notes = []
    if decimal_comma:
        notes.append("decimal comma read as a decimal point")
    t = arr[:, 0] * (1e-3 if tunit == "ms" else 1.0)
    last = _last_line(text).replace(",", ".")
    # %g-style writers print fewer decimals as time grows: the coarsest of first and last row
    res = max(_resolution(row.split(sep)[0].strip().replace(",", ".")), _resolution(last.split(sep)[0].strip()))
    return RawRecord(t, arr[:, 1:], tuple(names), tuple(units), f"csv ({_SEPARATORS[sep]}-separated)", tuple(notes),
                     res * (1e-3 if tunit == "ms" else 1.0))


def _offset_after_line(text: str, lineno: int) -> int:
    pos = 0
    for _ in range(lineno):
        nxt = text.find("\n", pos)
        if nxt < 0:
            return len(text)
        pos = nxt + 1
    return pos


def _last_line(text: str) -> str:
    end = len(text.rstrip())
    return text[text.rfind("\n", 0, end) + 1:end]


def _parse_numbers(text: str, start: int, sep: str, ncols: int, source: str, decimal_comma: bool) -> np.ndarray:
    try:
        arr = np.loadtxt(text_lines(text, start, decimal_comma), delimiter=sep, comments=None, dtype=float, ndmin=2)
    except ValueError:
        # empty cells (a missing sample) are not numbers to the fast reader: read again,
        # slowly, with empty meaning NaN, and name the first cell that is not a number
        arr = _parse_slowly(text[start:].replace(",", ".") if decimal_comma else text[start:], sep, ncols, source)
    if arr.size == 0:
        raise ProblemError("the record has a header but no samples", file=source)
    if arr.shape[1] != ncols:
        raise ProblemError(f"rows have {arr.shape[1]} columns; the header has {ncols}", file=source)
    return arr


def _parse_slowly(body: str, sep: str, ncols: int, source: str) -> np.ndarray:
    rows = []
    for i, line in enumerate(body.splitlines()):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = line.split(sep)
        if len(cells) != ncols:
            raise ProblemError(f"data row {i + 1} has {len(cells)} columns; the header has {ncols}", file=source)
        row = []
        for c in cells:
            c = c.strip()
            if not c:
                row.append(math.nan)
                continue
            try:
                row.append(float(c))
            except ValueError:
                raise ProblemError(f"data row {i + 1}: {printable(c)!r} is not a number", file=source) from None
        rows.append(row)
    if not rows:
        raise ProblemError("the record has a header but no samples", file=source)
    return np.array(rows, float)


def _resolution(cell: str) -> float:
    """The size of the last printed digit of a number such as '0.000137' (1e-6)."""
    m = re.match(r"^[-+]?\d*\.(\d+)$", cell)
    return 10.0 ** -len(m.group(1)) if m else 0.0
