"""Deck coordinates of a plate chain: where a position lies, where the posts stand.

Pure numpy; no CasADi. Positions are measured along the straight reference chain from
the left bearing (m).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["ChainLayout", "DeckPoint"]


@dataclass(frozen=True)
class DeckPoint:
    """A deck position on plate ``plate`` (0-based) at fraction ``xi`` of its length."""

    plate: int
    xi: float


@dataclass(frozen=True)
class ChainLayout:
    plate_lengths_m: tuple[float, ...]

    @property
    def n_plates(self) -> int:
        return len(self.plate_lengths_m)

    @property
    def length_m(self) -> float:
        return float(sum(self.plate_lengths_m))

    @cached_property
    def joint_positions_m(self) -> np.ndarray:
        """Joint abscissae x_0 = 0 … x_N = L_T, shape (N+1,); read-only (it is cached, and
        every scenario's model locates its people on it)."""
        return _read_only(np.concatenate([[0.0], np.cumsum(self.plate_lengths_m)]))

    def locate(self, position_m: float) -> DeckPoint:
        """Plate and fraction of a deck position; raises ``ValueError`` off the deck."""
        x = self.joint_positions_m
        if not (0.0 <= position_m <= x[-1]) or not np.isfinite(position_m):
            raise ValueError(f"position {position_m} m is off the deck (0 to {x[-1]:.4g} m)")
        i = int(np.searchsorted(x, position_m, side="right") - 1)
        i = min(max(i, 0), self.n_plates - 1)
        return DeckPoint(i, float((position_m - x[i]) / self.plate_lengths_m[i]))

    def interpolation_matrix(self, positions_m) -> np.ndarray:
        """Rows r with z(s) = r @ q for joint heights q (inner joints), shape (n, N-1)."""
        s = np.atleast_1d(np.asarray(positions_m, dtype=float))
        x = self.joint_positions_m
        if not np.all(np.isfinite(s)) or np.any(s < 0.0) or np.any(s > x[-1]):
            bad = s[~(np.isfinite(s) & (s >= 0.0) & (s <= x[-1]))][0]
            raise ValueError(f"position {bad} m is off the deck (0 to {x[-1]:.4g} m)")
        i = np.clip(np.searchsorted(x, s, side="right") - 1, 0, self.n_plates - 1)
        xi = (s - x[i]) / np.asarray(self.plate_lengths_m)[i]
        rows = np.zeros((s.size, self.n_plates + 1))
        k = np.arange(s.size)
        rows[k, i] += 1.0 - xi
        rows[k, i + 1] += xi
        return rows[:, 1:-1]

    def interpolation_row(self, position_m: float) -> np.ndarray:
        """Row r with z(position) = r @ q, shape (N-1,)."""
        return self.interpolation_matrix(position_m)[0]

    def mirror_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Interpolation matrices at 201 sample points and at their mirror images (read-only)."""
        return self._mirror_rows

    @cached_property
    def _mirror_rows(self) -> tuple[np.ndarray, np.ndarray]:
        # every modal analysis types its modes with these: build them once per layout
        s = np.linspace(0.0, self.length_m, 201)
        return _read_only(self.interpolation_matrix(s)), _read_only(self.interpolation_matrix(self.length_m - s))

    def post_positions_m(self, post_fractions: tuple[float, ...]) -> np.ndarray:
        x = self.joint_positions_m
        return np.array(
            [x[i] + f * self.plate_lengths_m[i] for i in range(self.n_plates) for f in post_fractions]
        )


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a
