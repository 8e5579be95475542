"""Blocks of missing samples in a record: which may be interpolated, and where a record
is split instead.

Linear interpolation over a gap of g seconds departs from a sine of period T by up to
1 − cos(π g / T) of its amplitude: 5 % for g = T/10. A longer block interpolated into a
decay is a straight line where the structure rang, and the decay analysis reads it as
damping (108 missing samples, 0.9 % of a hammer record, made ζ₁ 1.340 % of a 0.176 %
record). So a gap longer than :data:`MAX_GAP_PERIODS` of the shortest period analysed is
not repaired: the record is split there and its longest piece without such a gap is kept.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_GAP_PERIODS", "longest_gap_s", "longest_clean_piece"]

#: The longest run of missing samples interpolated, as a fraction of the shortest period
#: analysed (the period of the band's upper edge); a single missing sample always is.
MAX_GAP_PERIODS = 0.1


def longest_gap_s(max_frequency_hz: float) -> float:
    """The longest gap (s) interpolated when modes up to ``max_frequency_hz`` are analysed."""
    return MAX_GAP_PERIODS / max_frequency_hz


def _runs(mask: np.ndarray) -> np.ndarray:
    """(start, stop) of each run of True in a 1-D mask, as an (runs, 2) array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.column_stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)])


def longest_clean_piece(missing: np.ndarray, max_gap_samples: int) -> tuple[tuple[int, int], list[tuple[int, int]]]:
    """The samples [start, stop) of the longest stretch with no gap longer than
    ``max_gap_samples``, and the long gaps found (start, stop), for ``missing`` (n, channels):
    True where a sample is NaN or Inf. A sample is in a gap when any channel misses it."""
    runs = _runs(np.asarray(missing).any(axis=1))
    long = [(int(a), int(b)) for a, b in runs if b - a > max_gap_samples]
    n = missing.shape[0]
    bounds = [0] + [x for gap in long for x in gap] + [n]
    pieces = [(bounds[i], bounds[i + 1]) for i in range(0, len(bounds), 2)]
    return max(pieces, key=lambda p: p[1] - p[0]), long
