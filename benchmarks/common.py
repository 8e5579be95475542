"""Row type and timing helper shared by the benchmark modules."""

from __future__ import annotations

import time
from dataclasses import dataclass

__all__ = ["Row", "best_time_s"]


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
