"""Cells of delimited text read as numbers and date-times, vectorised over the bytes.

A monitoring export holds tens of thousands of rows; a Python loop per row (or per
cell) would cost more than the whole analysis. The text is taken as one ``uint8`` array:
cells are the runs between separators and line ends, and every cell's value is summed
from its digits with cumulative sums, so the cost is a few passes over the bytes.

* :func:`split_cells` finds the cells of every line (blank and ``#`` lines left out) and
  checks that every line has as many as the header.
* :func:`parse_numbers` reads decimal numbers (sign, point, exponent). Mantissas of up
  to 15 digits with exponents within ±22 are exact before one division by a power of
  ten, so the result is the correctly rounded value ``float()`` gives; the few cells
  that are not plain decimals (``NaN``, ``inf``, 16+ digits) go through ``float()``.
* :func:`parse_datetimes` reads ISO 8601 date-times (``T`` or a space, fractional
  seconds of any length, ``Z`` or an offset ``±hh:mm``/``±hhmm``, or no zone), and the
  day-first ``dd.mm.yyyy hh:mm:ss`` German loggers write, to seconds.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers.raw import printable

__all__ = ["Cells", "split_cells", "parse_numbers", "parse_datetimes", "DateTimes", "looks_like_datetime"]

_NL, _CR, _SP, _QUOTE, _HASH = 10, 13, 32, 34, 35
_DATETIME = re.compile(r"^\s*\"?\s*(\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}:\d{2}|\d{2}\.\d{2}\.\d{4}[T ]\d{2}:\d{2}:\d{2})")


def looks_like_datetime(cell: str) -> bool:
    return bool(_DATETIME.match(cell))


@dataclass(frozen=True)
class Cells:
    """Where the cells are: ``start``/``end`` (n_rows, n_cols) byte offsets into ``buf``
    (end exclusive, quotes, blanks and CR trimmed), ``line`` the 1-based line number in
    the file of every row."""

    buf: np.ndarray
    start: np.ndarray
    end: np.ndarray
    line: np.ndarray


_PAD = np.zeros(256, bool)
_PAD[[_SP, _QUOTE, _CR, 9]] = True  # blanks, quotes and CR around a cell are not its text


def _trim(buf: np.ndarray, start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cells without the blanks, quotes and CR around them (one look-up per cell and pass)."""
    for _ in range(4):  # buf ends in a newline: start is inside it, end - 1 too (or -1, the newline)
        move = (start < end) & _PAD[buf[start]]
        if not move.any():
            break
        start = start + move
    for _ in range(4):
        move = (end > start) & _PAD[buf[end - 1]]
        if not move.any():
            break
        end = end - move
    return start, end


def split_cells(text_bytes: bytes, sep: str, ncols: int, first_line: int, source: str) -> Cells:
    """The cells of ``text_bytes`` (the body after the header), ``ncols`` per line.

    ``first_line`` is the file's line number of the body's first line (for messages).
    Blank lines, lines of separators only and ``#`` comments are no rows.
    """
    buf = np.frombuffer(text_bytes, np.uint8)
    if buf.size == 0 or buf[-1] != _NL:
        buf = np.concatenate([buf, np.array([_NL], np.uint8)])
    marks = np.flatnonzero((buf == _NL) | (buf == ord(sep)))  # one pass over the bytes for both
    is_nl = buf[marks] == _NL
    nl, sep_pos = marks[is_nl], marks[~is_nl]
    line_start = np.concatenate([[0], nl[:-1] + 1])
    per_line = np.diff(np.concatenate([[0], np.searchsorted(sep_pos, nl)]))
    length = nl - line_start
    first = buf[np.minimum(line_start, buf.size - 1)]
    # a line no longer than its separators (and a CR) holds nothing; a short one may be blanks
    empty = (length <= per_line + 1) & ((length == per_line) | (buf[np.maximum(nl - 1, 0)] == _CR)
                                        | _PAD[first] | (first == ord(sep)))
    for i in np.flatnonzero(~empty & (length <= per_line + 8)):
        empty[i] = not buf[line_start[i]:nl[i]].tobytes().decode("latin-1").replace(sep, "").strip(" \t\r\"")
    keep = ~empty & (first != _HASH)
    bad = keep & (per_line != ncols - 1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ProblemError(f"line {first_line + i} has {int(per_line[i]) + 1} columns; the header has {ncols}",
                           file=source)
    ls, le = line_start[keep], nl[keep]
    if ls.size == 0:
        raise ProblemError("the record has a header but no samples", file=source)
    lineno = first_line + np.flatnonzero(keep)
    if ncols > 1:
        sep_kept = sep_pos[np.repeat(keep, per_line)].reshape(-1, ncols - 1)
        start = np.column_stack([ls, sep_kept + 1])
        end = np.column_stack([sep_kept, le])
    else:
        start, end = ls[:, None], le[:, None]
    st, en = _trim(buf, start.ravel(), end.ravel())
    return Cells(buf, st.reshape(start.shape), en.reshape(end.shape), lineno)


_P10 = 10.0 ** np.arange(23)
_CHUNK = 1 << 14  # cells per pass: the working set stays in the cache


def parse_numbers(cells: Cells, cols, source: str, names) -> np.ndarray:
    """The cells of columns ``cols`` as float, (n_rows, len(cols)); an empty cell is NaN.

    A cell that is not a number is refused naming its line, column and text.
    """
    cols = list(cols)
    if not cols:
        return np.zeros((cells.start.shape[0], 0))
    s = cells.start[:, cols].ravel()
    e = cells.end[:, cols].ravel()
    length = e - s
    width = int(length.max()) if length.size else 0
    out = np.empty(s.size)
    bad = np.zeros(s.size, bool)
    if width:
        # every cell right-aligned in a row of ``width`` bytes: a view, gathered a row at a time
        padded = np.concatenate([np.full(width, _SP, np.uint8), cells.buf])
        windows = np.lib.stride_tricks.sliding_window_view(padded, width)
        for a in range(0, s.size, _CHUNK):
            b = min(a + _CHUNK, s.size)
            out[a:b], bad[a:b] = _decimals(windows[e[a:b]], length[a:b], width, cells.buf[s[a:b]])
    out[length == 0] = np.nan
    for i in np.flatnonzero(bad & (length > 0)):  # the few cells that are not plain decimals
        txt = cells.buf[s[i]:e[i]].tobytes().decode("utf-8", "replace")
        try:
            out[i] = float(txt)
        except ValueError:
            row, c = divmod(int(i), len(cols))
            raise ProblemError(f"line {int(cells.line[row])}, column {printable(names[cols[c]])!r}: {printable(txt)!r} "
                               "is not a number", file=source) from None
    return out.reshape(-1, len(cols))


def _decimals(m: np.ndarray, length: np.ndarray, width: int, first: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values of right-aligned cells ``m`` (n, width) and which are not plain decimals.

    The mantissa is accumulated digit by digit (Horner) as an exact integer; the value is
    that integer times a power of ten, one correctly rounded operation (Clinger's fast
    path) where the mantissa has at most 15 digits and the power is within ±22. Work is
    done a byte position at a time over all cells (rows of ``m.T``): numpy is fast along
    long rows, slow at reducing short ones.
    """
    inside = np.arange(width, 0, -1, dtype=np.int16)[:, None] <= length.astype(np.int16)[None, :]
    m = np.where(inside, m.T, np.uint8(0))  # (width, n); what lies before a cell is no part of it
    d = m - np.uint8(48)
    dig = d < 10
    dot = m == 46
    minus = m == 45
    known = (dig | dot | minus).sum(axis=0, dtype=np.int16)
    plain = known == length  # digits, point and minus only
    val, bad = _plain(d, dig, dot, minus, width, first)
    bad |= ~plain
    if not plain.all():  # exponents and plus signs: the general rules, on these cells only
        rest = np.flatnonzero(~plain)
        val[rest], bad[rest] = _general(m[:, rest], d[:, rest], dig[:, rest], inside[:, rest], width, first[rest])
    return val, bad


def _horner(digits: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The integer the digits spell (other bytes skipped), a byte position at a time."""
    f10 = (digits.view(np.uint8) * np.uint8(9) + np.uint8(1)).astype(np.float64)
    dz = (d * digits).astype(np.float64)
    mant = np.zeros(d.shape[1])
    for j in range(d.shape[0]):
        mant *= f10[j]
        mant += dz[j]
    return mant


def _plain(d, dig, dot, minus, width, first):
    """Cells of digits, at most one point and a leading minus. Every byte but the point
    counts as a digit (those before the first digit add nothing); the point's place is
    then taken out: X = A·10^(f+1) + B for integer part A and f fraction digits B."""
    n = d.shape[1]
    dz = d * dig
    x = np.zeros(n)
    for j in range(width):
        x *= 10.0
        x += dz[j]
    n_dot = dot.sum(axis=0, dtype=np.int16)
    frac = np.where(n_dot > 0, width - 1 - (dot * np.arange(width, dtype=np.int16)[:, None]).sum(axis=0), 0)
    p = _P10[np.minimum(frac, 22)]
    b = np.fmod(x, p)
    mant = np.where(n_dot > 0, (x - b) / 10.0 + b, x)
    n_mant = dig.sum(axis=0, dtype=np.int16)
    val = mant / p
    neg = first == 45
    bad = (n_dot > 1) | (n_mant == 0) | (n_mant > 14) | (frac > 22) | (minus.sum(axis=0, dtype=np.int16) != neg)
    return np.where(neg, -val, val), bad


def _general(m, d, dig, inside, width, first):
    n = m.shape[1]
    col = np.arange(width)[:, None]
    dot = (m == 46) & inside
    sign = ((m == 45) | (m == 43)) & inside
    is_e = ((m | np.uint8(32)) == 101) & inside
    n_e = is_e.sum(axis=0, dtype=np.int16)
    epos = np.where(n_e > 0, (is_e * col).sum(axis=0), width)
    after = col > epos[None, :]
    mant_dig = dig & ~after
    exp = _horner(dig & after, d)
    exp = np.where((sign & (m == 45) & after).any(axis=0), -exp, exp)
    exp_sign = (sign & after).sum(axis=0, dtype=np.int16)
    n_dot = dot.sum(axis=0, dtype=np.int16)
    dpos = (dot * col).sum(axis=0)
    frac = np.where(n_dot > 0, epos - dpos - 1, 0)
    mant = _horner(mant_dig, d)
    n_mant = mant_dig.sum(axis=0, dtype=np.int16)
    k = (exp - frac).astype(np.int64)
    p = _P10[np.minimum(np.abs(k), 22)]
    val = np.where(k < 0, mant / p, mant * p)
    first_sign = (first == 45) | (first == 43)
    other = (inside & ~(dig | dot | sign | is_e)).any(axis=0)
    bad = other | (n_dot > 1) | (n_e > 1) | (n_mant == 0) | (n_mant > 15) | (np.abs(k) > 22) \
        | (sign.sum(axis=0, dtype=np.int16) != first_sign + exp_sign) | ((n_e > 0) & ((dig & after).sum(axis=0, dtype=np.int16) == 0)) \
        | ((n_dot > 0) & (dpos > epos)) \
        | (exp_sign > 1) | ((exp_sign > 0) & ~sign[np.minimum(epos + 1, width - 1), np.arange(n)])
    return np.where(first == 45, -val, val), bad


def fraction_digits(cells: Cells, col: int, rows) -> list[int]:
    """How many digits follow the decimal point in the given rows of a column."""
    out = []
    for r in rows:
        txt = cells.buf[cells.start[r, col]:cells.end[r, col]].tobytes().decode("ascii", "replace")
        m = re.search(r"[.,](\d+)", txt)
        out.append(len(m.group(1)) if m else 0)
    return out


@dataclass(frozen=True)
class DateTimes:
    """Date-times of a column: ``seconds`` since the first, and what was found."""

    seconds: np.ndarray
    start_iso: str  # the first sample, as ISO 8601 (UTC when the column carries zones)
    zone: str  # "UTC" (zones given and applied) or "none" (local time as written)
    fraction_digits: int  # the most digits of a fractional second in the column


def _days_from_civil(y, m, d):
    """Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm)."""
    y = y - (m <= 2)
    era = np.floor_divide(y, 400)
    yoe = y - era * 400
    doy = (153 * (m + np.where(m > 2, -3, 9)) + 2) // 5 + d - 1
    doe = yoe * 365 + yoe // 4 - yoe // 100 + doy
    return era * 146097 + doe - 719468


def parse_datetimes(cells: Cells, col: int, source: str, name: str) -> DateTimes:
    """The date-times of column ``col`` as seconds since its first value.

    Every field sits at a fixed byte position (ISO 8601 and dd.mm.yyyy both fix them up
    to the seconds); the fraction and the zone that follow are read a byte position at a
    time over all rows, so the work is a few dozen operations on vectors of rows.
    """
    s, e = cells.start[:, col], cells.end[:, col]
    n = s.size
    length = e - s
    width = max(int(length.max()), 19)
    padded = np.concatenate([cells.buf, np.full(width, _SP, np.uint8)])
    m = np.lib.stride_tricks.sliding_window_view(padded, width)[s].T.copy()  # (width, n), left-aligned
    for j in range(19, width):  # what lies beyond a cell is no part of it
        m[j][length <= j] = _SP
    rows = np.arange(n)

    def digit(c):
        return m[c].astype(np.int64) - 48

    day_first = bool(m[2, 0] == 46)  # dd.mm.yyyy
    layout = {"Y": (6, 4), "M": (3, 2), "D": (0, 2)} if day_first else {"Y": (0, 4), "M": (5, 2), "D": (8, 2)}
    seps = ({2: (46,), 5: (46,)} if day_first else {4: (45,), 7: (45,)}) | {10: (84, 32, 116), 13: (58,), 16: (58,)}
    ok = length >= 19
    fields = {}
    for k, (p, w) in list(layout.items()) + [("h", (11, 2)), ("m", (14, 2)), ("s", (17, 2))]:
        v = np.zeros(n, np.int64)
        for c in range(p, p + w):
            dc = digit(c)
            ok &= (dc >= 0) & (dc <= 9)
            v = v * 10 + dc
        fields[k] = v
    for c, allowed in seps.items():
        ok &= np.isin(m[c], allowed)
    Y, Mo, D, hh, mm, ss = (fields[k] for k in ("Y", "M", "D", "h", "m", "s"))
    ok &= (Mo >= 1) & (Mo <= 12) & (D >= 1) & (D <= 31) & (hh <= 24) & (mm <= 59) & (ss <= 60)
    # fractional seconds: a point or comma at 19, then a run of digits
    has_frac = ((m[19] == 46) | (m[19] == 44)) if width > 19 else np.zeros(n, bool)
    run = has_frac.copy()
    nfrac = np.zeros(n, np.int64)
    frac = np.zeros(n)
    for j in range(20, width):
        dj = digit(j)
        run &= (dj >= 0) & (dj <= 9)
        if not run.any():
            break
        nfrac += run
        frac += np.where(run, dj, 0) * 10.0 ** (19 - j)
    ok &= ~has_frac | (nfrac > 0)
    z = np.where(has_frac, 20 + nfrac, 19)  # where a zone would start

    z0 = int(z[0])
    same_z = bool(np.all(z == z0))  # one layout for every row (the usual case): plain slices

    def at(k):
        if same_z:
            return m[z0 + k] if z0 + k < width else np.full(n, _SP, np.uint8)
        return np.where(z + k < width, m[np.minimum(z + k, width - 1), rows], _SP)

    def zdig(k):
        v = at(k).astype(np.int64) - 48
        return v, (v >= 0) & (v <= 9)

    c0 = at(0)
    utc = c0 == 90  # Z
    off_sign = np.where(c0 == 43, 1, np.where(c0 == 45, -1, 0))
    colon = at(3) == 58
    (h1, g1), (h2, g2), (a3, g3), (a4, g4), (a5, g5) = (zdig(k) for k in (1, 2, 3, 4, 5))
    oh = h1 * 10 + h2
    om = np.where(colon, a4 * 10 + a5, a3 * 10 + a4)
    zlen = np.where(utc, 1, np.where(off_sign != 0, np.where(colon, 6, 5), 0))
    offset_ok = (off_sign == 0) | (g1 & g2 & np.where(colon, g4 & g5, g3 & g4) & (oh <= 14) & (om <= 59))
    ok &= offset_ok & (z + zlen == length)  # nothing after the zone
    if not ok.all():
        i = int(np.argmin(ok))
        txt = cells.buf[s[i]:e[i]].tobytes().decode("utf-8", "replace")
        raise ProblemError(f"line {int(cells.line[i])}: {printable(txt)!r} in the time column {printable(name)!r} is not "
                           "an ISO 8601 date-time (yyyy-mm-ddThh:mm:ss[.fff][Z|±hh:mm], 'T' or a space)",
                           file=source, key=printable(name))
    zoned = utc | (off_sign != 0)
    if zoned.any() and not zoned.all():
        i = int(np.argmin(zoned)) if zoned[0] else int(np.argmax(zoned))
        raise ProblemError(f"line {int(cells.line[i])}: the time column {printable(name)!r} mixes date-times with and "
                           "without a zone; give every one a zone (Z, ±hh:mm) or none", file=source, key=printable(name))
    whole = _days_from_civil(Y, Mo, D) * 86400 + hh * 3600 + mm * 60 + ss - off_sign * (oh * 3600 + om * 60)
    seconds = (whole - whole[0]).astype(float) + (frac - frac[0])
    first = np.datetime64(int(whole[0]), "s") + np.timedelta64(int(round(frac[0] * 1e6)), "us")
    iso = np.datetime_as_string(first, unit="us" if nfrac.max() > 0 else "s") + ("Z" if zoned[0] else "")
    return DateTimes(seconds, iso, "UTC" if zoned[0] else "none", int(nfrac.max()))
