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
    """Cells without the blanks, quotes and CR around them (one look-up per cell; only
    the cells that have them go round again)."""
    for side in (0, 1):
        while True:
            pos = start if side == 0 else np.maximum(end - 1, 0)
            move = _PAD[buf[pos]] & (start < end)
            if not move.any():
                break
            if side == 0:
                start = np.where(move, start + 1, start)
            else:
                end = np.where(move, end - 1, end)
    return start, end


def split_cells(text_bytes: bytes, sep: str, ncols: int, first_line: int, source: str, offset: int = 0) -> Cells:
    """The cells of ``text_bytes[offset:]`` (the body after the header), ``ncols`` per line.

    ``first_line`` is the file's line number of the body's first line (for messages).
    Blank lines, lines of separators only and ``#`` comments are no rows. The bytes are
    not copied (a file that does not end in a newline excepted).
    """
    buf = np.frombuffer(text_bytes if text_bytes.endswith(b"\n") else text_bytes + b"\n", np.uint8)
    pos_t = np.int32 if buf.size < 2**31 - 1 else np.int64  # byte offsets: half the memory where they fit
    parts = []
    sp = ord(sep)
    pads = False  # whether any cell may have blanks, quotes or a CR around it
    for a in range(offset, buf.size, 1 << 22):  # a few megabytes at a time: no text-sized temporaries
        c = buf[a:a + (1 << 22)]
        if sp <= 44:
            # comma and tab sort below every digit, point, sign and letter: one comparison finds
            # the few candidate bytes (with blanks, quotes and CR among them), then their kind
            cand = np.flatnonzero(c <= 44)
            b = c[cand]
            pads = pads or bool((_PAD[b] & (b != sp)).any())
            parts.append((cand[(b == _NL) | (b == sp)] + a).astype(pos_t))
        else:
            small = np.count_nonzero(c < 35)  # newlines, CR, tabs, blanks and quotes sort below '#'
            at = np.flatnonzero((c == _NL) | (c == sp))
            pads = pads or small > np.count_nonzero(c[at] == _NL)
            parts.append((at + a).astype(pos_t))
    marks = np.concatenate(parts) if parts else np.zeros(0, pos_t)
    is_nl = buf[marks] == _NL
    at_nl = np.flatnonzero(is_nl).astype(pos_t)
    del is_nl
    nl = marks[at_nl]
    per_line = np.diff(at_nl, prepend=pos_t(-1)) - 1  # separators on each line
    del at_nl
    line_start = np.concatenate([np.array([offset], pos_t), nl[:-1] + 1])
    length = nl - line_start
    first = buf[line_start]
    # a line no longer than its separators (and a CR) holds nothing; a short one may be blanks
    empty = (length <= per_line + 1) & ((length == per_line) | (buf[nl - 1] == _CR) | _PAD[first]
                                        | (first == ord(sep)))
    for i in np.flatnonzero(~empty & (length <= per_line + 8)):
        empty[i] = not buf[line_start[i]:nl[i]].tobytes().decode("latin-1").replace(sep, "").strip(" \t\r\"")
    keep = ~empty & (first != _HASH)
    del empty, first, length
    bad = keep & (per_line != ncols - 1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ProblemError(f"line {first_line + i} has {int(per_line[i]) + 1} columns; the header has {ncols}",
                           file=source)
    if not keep.any():
        raise ProblemError("the record has a header but no samples", file=source)
    lineno = first_line + np.flatnonzero(keep)
    # a cell ends at a mark and starts after the mark before it (a dropped line's newline too)
    starts = np.concatenate([np.array([offset], pos_t), marks[:-1] + 1])
    if keep.all():
        start, end = starts.reshape(-1, ncols), marks.reshape(-1, ncols)
    else:
        mk = np.repeat(keep, per_line + 1)
        start, end = starts[mk].reshape(-1, ncols), marks[mk].reshape(-1, ncols)
    if pads:
        start, end = _trim(buf, start, end)
    return Cells(buf, start, end, lineno)


_P10 = 10.0 ** np.arange(23)
_CHUNK = 1 << 15  # cells per pass: the working set stays in the cache


def parse_numbers(cells: Cells, cols, source: str, names, point: str = ".") -> np.ndarray:
    """The cells of columns ``cols`` as float, (n_rows, len(cols)); an empty cell is NaN.

    ``point`` is the decimal sign ("," for a decimal comma). A cell that is not a number
    is refused naming its line, column and text.
    """
    cols = list(cols)
    nrows = cells.start.shape[0]
    if not cols:
        return np.zeros((nrows, 0))
    out = np.empty((nrows, len(cols)))
    width = max(int((cells.end[:, c] - cells.start[:, c]).max()) for c in cols)
    if not width:
        out[:] = np.nan
        return out
    # every cell right-aligned in a row of ``width`` bytes: a view, gathered a row at a time
    # (what lies before a cell is masked out in _decimals); the header keeps the body's first
    # cells clear of the buffer's start, else it is padded
    step = max(1, _CHUNK // len(cols))
    # a cell at the very start of the text (a headerless file) has no byte before it: one is put there
    lead = 1 if int(cells.start[0, cols].min()) == 0 else 0
    src = cells.buf if not lead else np.concatenate([np.array([_NL], np.uint8), cells.buf])
    places = np.arange(width, dtype=cells.end.dtype)[:, None]
    for a in range(0, nrows, step):  # a block of rows at a time: no file-sized index arrays
        s = cells.start[a:a + step, cols].ravel() + lead
        e = cells.end[a:a + step, cols].ravel() + lead
        length = e - s
        # every cell right-aligned in ``width`` bytes, all of them in one take; the places
        # before a cell read the byte before it (a separator, newline, blank or quote: no
        # digit, point or sign), so nothing outside a cell needs masking
        at = places + (e - width)[None, :]  # (width, cells): a cell's bytes down a column
        np.maximum(at, (s - 1)[None, :], out=at)
        m = src.take(at)
        val, bad = _decimals(m, length, width, src[s], ord(point))
        val[length == 0] = np.nan
        for i in np.flatnonzero(bad & (length > 0)):  # the few cells that are not plain decimals
            txt = src[s[i]:e[i]].tobytes().decode("utf-8", "replace")
            try:
                val[i] = float(txt.replace(point, ".") if point != "." else txt)
            except ValueError:
                row, c = divmod(int(i), len(cols))
                raise ProblemError(f"line {int(cells.line[a + row])}, column {printable(names[cols[c]])!r}: "
                                   f"{printable(txt)!r} is not a number", file=source) from None
        out[a:a + step] = val.reshape(-1, len(cols))
    return out


def _decimals(m: np.ndarray, length: np.ndarray, width: int, first: np.ndarray,
              point: int = 46) -> tuple[np.ndarray, np.ndarray]:
    """Values of right-aligned cells ``m`` (width, n) and which are not plain decimals.

    The mantissa is accumulated digit by digit (Horner) as an exact integer; the value is
    that integer times a power of ten, one correctly rounded operation (Clinger's fast
    path) where the mantissa has at most 15 digits and the power is within ±22. Work is
    done a byte position at a time over all cells (rows of ``m.T``): numpy is fast along
    long rows, slow at reducing short ones.
    """
    if point != 46:
        m[m == point] = 46
    d = m - np.uint8(48)
    dig = d < 10
    dot = m == 46
    minus = m == 45
    u8 = np.uint8
    known = (dig | dot | minus).view(u8).sum(axis=0, dtype=u8)
    plain = known == length  # digits, point and minus only
    if plain.all():
        return _plain(d, dig, dot, minus, width, first)
    val = np.empty(m.shape[1])
    bad = np.ones(m.shape[1], bool)
    if plain.any():
        k = np.flatnonzero(plain)
        val[k], bad[k] = _plain(d[:, k], dig[:, k], dot[:, k], minus[:, k], width, first[k])
    rest = np.flatnonzero(~plain)
    # the printf %e layout: a mantissa, then e, a sign and two or three digits, at the end
    for ne in (2, 3):
        w = width - ne - 2
        if w < 1 or not rest.size:
            continue
        every = rest.size == m.shape[1]  # all cells in this layout (a %e file): views, not copies
        sub = (lambda a: a) if every else (lambda a: a[..., rest])  # noqa: E731
        me, de = sub(m), sub(d)
        ok = (((me[w] | np.uint8(32)) == 101) & ((me[w + 1] == 45) | (me[w + 1] == 43))
              & (de[w + 2:] < 10).all(axis=0) & (sub(length) > ne + 2))
        if not ok.any():
            continue
        if every and ok.all():
            k, mk, dk, gk = rest, m[:w], d[:w], dig[:w]
        else:
            k = rest[ok]
            mk, dk, gk = m[:w, k], d[:w, k], dig[:w, k]
        dot_k, minus_k = mk == 46, mk == 45
        known_k = (gk | dot_k | minus_k).view(u8).sum(axis=0, dtype=u8)
        ex = np.zeros(k.size, np.int64)
        for j in range(w + 2, width):
            ex = ex * 10 + (d[j] if k is rest and every else d[j, k])
        ex = np.where((m[w + 1] if k is rest and every else m[w + 1, k]) == 45, -ex, ex)
        v, b = _plain(dk, gk, dot_k, minus_k, w, first[k], exp=ex)
        val[k], bad[k] = v, b | (known_k != length[k] - ne - 2)
        rest = rest[~ok]
    if rest.size:  # plus signs, other exponents: the general rules, on these cells only
        inside = np.arange(width, 0, -1)[:, None] <= length[rest][None, :]
        val[rest], bad[rest] = _general(m[:, rest], d[:, rest], dig[:, rest], inside, width, first[rest])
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


def _remainder(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """x mod p for non-negative integers x below 2^53 and powers of ten p: the quotient
    from one rounded division is off by at most one, which one step puts right, and every
    product and difference is exact (a tenth of the time of np.fmod)."""
    with np.errstate(invalid="ignore"):  # a cell too long for the sum (inf) is not plain: its value comes from float()
        b = x - np.floor(x / p) * p
        b += np.where(b < 0, p, 0.0)
        b -= np.where(b >= p, p, 0.0)
    return b


def _plain(d, dig, dot, minus, width, first, exp=None):
    """Cells of digits, at most one point and a leading minus. Every byte but the point
    counts as a digit (those before the first digit add nothing); the point's place is
    then taken out: X = A·10^(f+1) + B for integer part A and f fraction digits B."""
    n = d.shape[1]
    u8 = np.uint8
    dz = d * dig
    x = np.zeros(n)
    frac = np.zeros(n, u8)  # bytes after the point: counted as the point passes
    seen = np.zeros(n, bool)
    for j in range(width):
        x *= 10.0
        x += dz[j]
        frac += seen
        seen |= dot[j]
    n_dot = dot.view(u8).sum(axis=0, dtype=u8)
    p = _P10[np.minimum(frac, 22)]
    b = _remainder(x, p)
    mant = np.where(n_dot > 0, (x - b) / 10.0 + b, x)
    n_mant = dig.view(u8).sum(axis=0, dtype=u8)
    neg = first == 45
    bad = (n_dot > 1) | (n_mant == 0) | (n_mant > 14) | (frac > 22) | (minus.view(u8).sum(axis=0, dtype=u8) != neg)
    if exp is None:
        val = mant / p
    else:  # mantissa × 10^(exponent − fraction digits): still one rounding
        k = exp - frac.astype(np.int64)
        q = _P10[np.minimum(np.abs(k), 22)]
        val = np.where(k < 0, mant / q, mant * q)
        bad |= np.abs(k) > 22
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
    buf = cells.buf if int(s.max()) + width <= cells.buf.size else np.concatenate([cells.buf,
                                                                                  np.full(width, _SP, np.uint8)])
    m = np.lib.stride_tricks.sliding_window_view(buf, width)[s].T.copy()  # (width, n), left-aligned
    for j in range(19, width):  # what lies beyond a cell is no part of it
        if (length <= j).any():
            m[j] = np.where(length <= j, np.uint8(_SP), m[j])
    rows = np.arange(n)

    def digit(c):
        return m[c].astype(np.int64) - 48

    day_first = bool(m[2, 0] == 46)  # dd.mm.yyyy
    ymd_cols = [6, 7, 8, 9, 3, 4, 0, 1] if day_first else [0, 1, 2, 3, 5, 6, 8, 9]
    seps = ((2, 46), (5, 46)) if day_first else ((4, 45), (7, 45))
    dcols = ymd_cols + [11, 12, 14, 15, 17, 18]
    dd = m[dcols] - np.uint8(48)  # the fixed digits, all rows at once
    ok = (length >= 19) & (dd <= 9).all(axis=0)
    for c, allowed in seps + ((13, 58), (16, 58)):
        ok &= m[c] == allowed
    ok &= (m[10] == 84) | (m[10] == 32) | (m[10] == 116)  # T, t or a space
    di = dd.astype(np.int32)
    ymd = di[0] * 10000000 + di[1] * 1000000 + di[2] * 100000 + di[3] * 10000 + di[4] * 1000 + di[5] * 100 \
        + di[6] * 10 + di[7]
    hh, mm, ss = di[8] * 10 + di[9], di[10] * 10 + di[11], di[12] * 10 + di[13]
    # the date changes a few times in a record at most: its day number only where it does
    change = np.concatenate([[0], np.flatnonzero(np.diff(ymd)) + 1])
    yc = ymd[change].astype(np.int64)
    Y, Mo, D = yc // 10000, yc // 100 % 100, yc % 100
    okd = (Mo >= 1) & (Mo <= 12) & (D >= 1) & (D <= 31)
    days = np.repeat(_days_from_civil(Y, Mo, D), np.diff(np.concatenate([change, [n]])))
    ok &= np.repeat(okd, np.diff(np.concatenate([change, [n]]))) & (hh <= 24) & (mm <= 59) & (ss <= 60)
    # fractional seconds: a point or comma at 19, then a run of digits
    has_frac = ((m[19] == 46) | (m[19] == 44)) if width > 19 else np.zeros(n, bool)
    L0 = int(length[0])
    if bool(np.all(length == L0)) and (has_frac.all() or not has_frac.any()):
        # one layout for every row (a fixed-width writer, the usual case): the fraction's
        # digits and the zone sit at the same place in every row
        nf = 0
        if has_frac[0]:
            while 20 + nf < L0 and 48 <= int(m[20 + nf, 0]) <= 57:
                nf += 1
        fd = m[20:20 + nf] - np.uint8(48)
        ok &= (fd <= 9).all(axis=0) if nf else ~has_frac
        frac = np.zeros(n)
        for k in range(nf):
            frac += fd[k] * 10.0 ** -(k + 1)
        nfrac = np.full(n, nf)
        z = np.full(n, 20 + nf if nf else 19)
    else:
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

    if same_z and bool(np.all(length == z0)):  # no zone in any row: the clock as written
        utc = np.zeros(n, bool)
        off_sign = np.zeros(n, np.int64)
        oh = om = 0
    elif same_z and bool(np.all(length == z0 + 1)) and bool(np.all(m[z0] == 90)):  # Z on every row
        utc = np.ones(n, bool)
        off_sign = np.zeros(n, np.int64)
        oh = om = 0
    else:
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
    whole = days * 86400 + (hh * 3600 + mm * 60 + ss).astype(np.int64) - off_sign * (oh * 3600 + om * 60)
    seconds = (whole - whole[0]).astype(float) + (frac - frac[0])
    first = np.datetime64(int(whole[0]), "s") + np.timedelta64(int(round(frac[0] * 1e6)), "us")
    iso = np.datetime_as_string(first, unit="us" if nfrac.max() > 0 else "s") + ("Z" if zoned[0] else "")
    return DateTimes(seconds, iso, "UTC" if zoned[0] else "none", int(nfrac.max()))
