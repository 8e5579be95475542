"""What every reader returns: columns as found in the file, before units and cleaning."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.io.names import printable

__all__ = ["RawRecord", "split_header", "printable", "text_lines"]


@dataclass(frozen=True)
class RawRecord:
    """One record as a reader found it.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Time of each sample (s), as the file gives it (not yet checked for uniformity).
    data : ndarray, shape (n, channels)
        Samples in the file's units.
    channels, units : tuple of str
        Channel names and the unit label of each.
    format : str
        What was read ("csv", "lvm", "uff58", "tdms"), with its variant.
    notes : tuple of str
        What the reader had to assume or repair (for the report).
    time_resolution_s : float
        The rounding of the time values in the file (0 where exact or unknown); lets the
        cleaning tell rounding from jitter.
    start_time : str
        The first sample as an ISO 8601 date-time, where the file gives date-times or
        epoch time (``t_s`` then counts from it); empty otherwise.
    """

    t_s: np.ndarray
    data: np.ndarray
    channels: tuple[str, ...]
    units: tuple[str, ...]
    format: str
    notes: tuple[str, ...] = field(default=())
    time_resolution_s: float = 0.0
    start_time: str = ""


_HEAD = re.compile(r"^\s*(?P<name>[^\[\(]+?)\s*[\[\(](?P<unit>[^\]\)]*)[\]\)]\s*$")
def split_header(h: str, source: str, default_unit: str | None) -> tuple[str, str]:
    """'name [unit]' or 'name (unit)' → (name, unit)."""
    m = _HEAD.match(h)
    if m:
        return printable(m.group("name").strip()), m.group("unit").strip()
    if default_unit is None:
        raise ProblemError(f"column {printable(h)!r} has no unit; write it as 'name [m/s^2]' or 'name [g]'",
                           file=source, key=printable(h))
    return printable(h.strip()), default_unit


def text_lines(s: str, start: int = 0, decimal_comma: bool = False, chunk: int = 1 << 21):
    """The non-blank lines of a text, for numpy's C reader, a few megabytes at a time:
    io.StringIO would hold the whole text again at four bytes a character (600 000 rows:
    146 MB instead of 23), and a decimal comma becomes a point chunk by chunk, not in a
    copy of the whole text."""
    p, n = start, len(s)
    while p < n:
        q = s.find("\n", min(p + chunk, n))
        q = n if q < 0 else q + 1
        part = s[p:q]
        if decimal_comma:
            part = part.replace(",", ".")
        yield from (ln for ln in part.splitlines() if ln.strip())
        p = q
