"""When an estimate is known well enough to be written: one rule for fitted parameters
and for modal damping.

An estimate whose 95 % interval reaches zero, or reaches further than
:data:`MAX_HALF_WIDTH` of its value either way, is not determined by the data: its sign
or its size is open. A fitted parameter like that keeps its prior value in the
identified problem file, a damping like that is not written at all, and both are warnings
(docs/identify.md).
"""

from __future__ import annotations

import math

__all__ = ["MAX_HALF_WIDTH", "determined", "why_undetermined"]

#: the largest half-width of a 95 % interval, relative to its value, that is written
MAX_HALF_WIDTH = 0.5


def why_undetermined(value: float, ci95) -> str:
    """Empty when ``value`` with its 95 % interval ``ci95`` is determined, else why not."""
    lo, hi = (float(c) for c in ci95)
    v = float(value)
    if not (math.isfinite(v) and math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
        return "it has no 95 % interval"
    if lo <= 0.0 <= hi or v <= 0.0:
        return "its 95 % interval includes 0"
    half = max(v - lo, hi - v)
    if half > MAX_HALF_WIDTH * v:
        return f"its 95 % interval reaches ±{100 * half / v:.0f} % of its value (more than ±{100 * MAX_HALF_WIDTH:g} %)"
    return ""


def determined(value: float, ci95) -> bool:
    return not why_undetermined(value, ci95)
