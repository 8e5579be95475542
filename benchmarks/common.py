"""Row type and timing helper shared by the benchmark modules."""

from __future__ import annotations

import time
from dataclasses import dataclass

__all__ = ["Row", "best_time_s", "alternate", "spread"]


@dataclass(frozen=True)
class Row:
    figure: str
    value: float
    unit: str
    baseline: float | None = None  # same unit, measured in the same run
    baseline_what: str = ""
    target: str = ""
    met: bool | None = None

    @property
    def ratio(self) -> float | None:
        if self.baseline is None or self.value == 0:
            return None
        return self.baseline / self.value


def best_time_s(fn, repeat: int = 5, number: int = 1) -> float:
    """Best of ``repeat`` wall-clock timings of ``number`` calls, per call (s)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def alternate(fa, fb, repeat: int = 5) -> tuple[list[float], list[float]]:
    """Wall-clock times of fa and fb, run alternately ``repeat`` times each (a, b, a, b …),
    so that a change in machine load hits both sides alike."""
    ta, tb = [], []
    for _ in range(repeat):
        for f, out in ((fa, ta), (fb, tb)):
            t0 = time.perf_counter()
            f()
            out.append(time.perf_counter() - t0)
    return ta, tb


def spread(ts: list[float]) -> str:
    return f"median of {len(ts)}, {min(ts):.3g}–{max(ts):.3g}"
