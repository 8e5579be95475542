"""Delimited text (CSV): comma, semicolon or tab, decimal point or decimal comma.

The layout: optional ``#`` comment lines, one header line ``time, name [unit], …``, then
one row per sample. The separator is the one that splits the header and the first data
row into the same number of cells; a decimal comma is taken when the separator is not a
comma and the numbers carry commas. Cells may be quoted, lines may end in CRLF.

The first column is time, under any header (``time [s]``, ``Time (-)``, ``timestamp``,
``Datetime``, ``Date/Time`` …), as

* ISO 8601 date-times (``T`` or a space, fractional seconds of any length, ``Z``, an
  offset ``±hh:mm``/``±hhmm`` or no zone) or ``dd.mm.yyyy hh:mm:ss``: read as seconds
  from the first (offsets applied; without a zone, the clock as written);
* numbers in the header's unit (s, ms, µs, min); without one, seconds, or milliseconds
  when the header says ms or the values are at least 1e11 (epoch milliseconds: a count
  of seconds that large would be the year 5138). Values of at least 1e8 are epoch time
  (after 1973): the record then counts from its first sample.

A file whose first line is numbers has no header: its units are given with ``units``
(``--units s,g,g,g``), its channels are named ch1, ch2 … The cells are read by
:mod:`~ribbonopt.identify.readers.cells` (vectorised: 72 000 rows × 5 columns in tens
of milliseconds).
"""

from __future__ import annotations

import re

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers.cells import (fraction_digits, looks_like_datetime, parse_datetimes, parse_numbers,
                                              split_cells)
from ribbonopt.identify.readers.raw import RawRecord, printable, split_header

__all__ = ["read_delimited", "TIME_UNITS"]

_SEPARATORS = {",": "comma", ";": "semicolon", "\t": "tab"}
_NUMBER_COMMA = re.compile(r"^\s*\"?[-+]?\d+,\d*([eE][-+]?\d+)?\"?\s*$")
_NUMBER = re.compile(r"^\s*\"?\s*[-+]?(\d+[.,]?\d*|[.,]\d+)([eE][-+]?\d+)?\s*\"?\s*$|^\s*\"?(nan|NaN|-?inf)\"?\s*$")
#: Units of a numeric time column and their factor to seconds.
TIME_UNITS = {"s": 1.0, "sec": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9, "min": 60.0}
#: Labels that say "no unit" (the column's content says what it is).
_NO_UNIT = {"", "-", "1", "utc", "local", "iso", "iso8601", "iso 8601", "datetime", "date-time", "date/time"}
_EPOCH_S = 1e8  # 1973-03-03: a time column that large counts from 1970
_EPOCH_MS = 1e11  # as seconds, the year 5138: milliseconds
_MS_NAME = re.compile(r"(^|[^a-z])(ms|msec|millis|milliseconds?)($|[^a-z])", re.I)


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


def _is_data(cells: list[str]) -> bool:
    """A line of numbers (the first may be a date-time): a file without a header."""
    return bool(cells) and (looks_like_datetime(cells[0]) or bool(_NUMBER.match(cells[0]))) and \
        all(_NUMBER.match(c) or not c.strip() for c in cells[1:])


def _unquote(h: str) -> str:
    h = h.strip()
    return h[1:-1].strip() if len(h) >= 2 and h[0] == h[-1] == '"' else h


def read_delimited(content: str | bytes, source: str, units=None, decode=None) -> RawRecord:
    """The record in ``content``: text, or the file's bytes (``decode`` turns its first
    lines into text; the body is read as bytes, its numbers being ASCII)."""
    if isinstance(content, bytes):
        cut = content.find(b"\n", min(len(content), 1 << 16))
        text = decode(content[:len(content) if cut < 0 else cut])
        bom = 3 if content[:3] == b"\xef\xbb\xbf" else 0
    else:
        text = content
    head = _first_lines(text, 3)
    if not head:
        raise ProblemError("the record is empty", file=source)
    (hline_no, header) = head[0]
    guess = [c for c in re.split("[,;\t]", header)]
    headerless = _is_data(guess) or _is_data(header.split(";")) or _is_data(header.split("\t"))
    if not headerless and len(head) < 2:
        raise ProblemError("the record has a header but no samples", file=source)
    row = header if headerless else head[1][1]
    sep = _choose_separator(header, row, source)
    cells = [_unquote(c) for c in row.split(sep)]
    decimal_comma = sep != "," and any(_NUMBER_COMMA.match(c) for c in cells)
    ncols = len(cells)
    notes = []
    if headerless:
        if units is None:
            raise ProblemError(f"the file has no header line (its first line is numbers: {printable(header[:60])!r}); "
                               "give the unit of every column, time first, with --units (for example --units "
                               f"s,{','.join(['g'] * max(1, ncols - 1))}), or write a header line such as "
                               f"'time [s]{sep}a1 [g]'", file=source, key="units")
        cols = ["time"] + [f"ch{j}" for j in range(1, ncols)]
        notes.append(f"no header line: columns named {', '.join(cols)}, units from --units")
    else:
        cols = [_unquote(h) for h in header.split(sep)]
    if units is not None:
        units = [str(u).strip() for u in units]
        if len(units) != ncols:
            raise ProblemError(f"--units gives {len(units)} units ({', '.join(units)}); the file has {ncols} columns, "
                               "time first", file=source, key="units")
    tname, tunit = split_header(cols[0], source, "")
    if units is not None:
        tunit = units[0]
    names, chan_units = [], []
    for j, h in enumerate(cols[1:], start=1):
        if units is not None:
            n = split_header(h, source, "")[0]
            u = units[j]
        else:
            n, u = split_header(h, source, None)
        names.append(n)
        chan_units.append(u)
    if not headerless and units is not None:
        notes.append("units from --units: " + ", ".join(f"{n} [{u}]" for n, u in zip(names, chan_units)))
    body_start = hline_no - 1 if headerless else hline_no
    if isinstance(content, bytes):
        raw, at = content, (_offset_after_line(content, body_start, b"\n") if body_start else bom)
    else:
        raw, at = text[_offset_after_line(text, body_start):].encode("utf-8"), 0
    point = "," if decimal_comma else "."
    if decimal_comma:
        notes.append("decimal comma read as a decimal point")
    cl = split_cells(raw, sep, ncols, body_start + 1, source, offset=at)
    data = parse_numbers(cl, range(1, ncols), source, [tname] + names, point=point)
    t, res, start, tnote = _time_column(cl, tname, tunit, source, point)
    notes.append(tnote) if tnote else None
    return RawRecord(t, data, tuple(names), tuple(chan_units), f"csv ({_SEPARATORS[sep]}-separated)", tuple(notes),
                     res, start)


def _time_column(cl, name: str, unit: str, source: str, point: str = "."):
    """(seconds, resolution, first sample as ISO 8601 or "", a note) of the first column."""
    first = cl.buf[cl.start[0, 0]:cl.end[0, 0]].tobytes().decode("utf-8", "replace")
    if looks_like_datetime(first):
        dt = parse_datetimes(cl, 0, source, name)
        zone = "UTC offsets applied" if dt.zone == "UTC" else "no zone given: the clock as written"
        return dt.seconds, 10.0 ** -dt.fraction_digits, dt.start_iso, \
            f"time column {printable(name)!r}: date-times ({zone}), from {dt.start_iso}"
    u = unit.strip()
    if u.lower() not in _NO_UNIT and u not in TIME_UNITS:
        raise ProblemError(f"unknown time unit {printable(u)!r}; allowed: {', '.join(TIME_UNITS)}, none ('-'), or "
                           "ISO 8601 date-times in the column", file=source, key=printable(name))
    t = parse_numbers(cl, [0], source, [name], point=point)[:, 0]
    if not np.isfinite(t[0]):
        raise ProblemError(f"line {int(cl.line[0])}: the time column {printable(name)!r} is empty", file=source,
                           key=printable(name))
    # %g writers print fewer decimals as time grows: the coarsest of first and last row
    res = max((10.0 ** -d for d in fraction_digits(cl, 0, [0, t.size - 1]) if d > 0), default=0.0)
    if u in TIME_UNITS:
        scale, how = TIME_UNITS[u], u
    elif _MS_NAME.search(name) or abs(t[0]) >= _EPOCH_MS:
        scale, how = 1e-3, "ms"
    else:
        scale, how = 1.0, "s"
    t0 = float(t[0]) * scale
    if abs(t0) < _EPOCH_S:
        return t * scale if scale != 1.0 else t, res * scale, "", ""
    start = np.datetime_as_string(np.datetime64(int(round(t0 * 1e6)), "us"), unit="us") + "Z"
    return (t - t[0]) * scale, res * scale, start, \
        f"time column {printable(name)!r}: epoch {'milliseconds' if how == 'ms' else how} (UTC), from {start}"


def _offset_after_line(text, lineno: int, newline="\n") -> int:
    pos = 0
    for _ in range(lineno):
        nxt = text.find(newline, pos)
        if nxt < 0:
            return len(text)
        pos = nxt + 1
    return pos
