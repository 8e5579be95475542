"""The time column of a record checked: gaps, repeated time stamps and jitter.

A monitoring system time-stamps its samples with a computer clock; the samples
themselves come from the converter's clock, uniform. So the time stamps of a good
record jitter around a uniform grid, now and then one repeats (two samples stamped
alike, the next one late), a row may be written twice, and a stretch of samples may be
lost (a gap). The rules, with the nominal step ``h`` the median interval:

* **gap**: an interval longer than :data:`GAP_STEPS` × h that neither neighbour makes up
  (with either neighbour it is still longer than ``GAP_STEPS + 1`` steps); the samples
  missing are ``round(interval / h) − 1``. The record is split at gaps (each part is
  analysed as a record of its own; parts shorter than :data:`MIN_PART_FRACTION` of the
  longest are left out). With ``resample``, gaps of up to :data:`FILL_MAX_SAMPLES`
  missing samples are filled by interpolation instead.
* **repeat**: a time stamp equal to the one before. A repeated row (its samples equal
  too) is dropped; a repeated stamp with new samples is stamp jitter.
* **jitter**: the largest distance of a stamp from the uniform grid fitted to its part,
  beyond 1.5 × the file's time resolution (less is the rounding of the printed value).
  By default the samples are taken as uniform (the converter's clock); with
  ``resample`` they are interpolated from their stamps onto the grid.
* time going backwards is refused.

Everything found is a note (a warning of the identification) and a figure of
:class:`TimeBase` (the record's ``time_base`` in the JSON).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.errors import ProblemError

__all__ = ["Gap", "TimeBase", "Part", "regularise", "GAP_STEPS", "FILL_MAX_SAMPLES", "MIN_PART_FRACTION"]

#: An interval this many nominal steps long (and not made up by a neighbour) is a gap.
GAP_STEPS = 1.5
#: With ``resample``, gaps of at most this many missing samples are interpolated over.
FILL_MAX_SAMPLES = 5
#: Parts (between gaps) shorter than this fraction of the longest part are left out.
MIN_PART_FRACTION = 0.25


@dataclass(frozen=True)
class Gap:
    at_s: float  # time of the last sample before the gap, from the record's start
    length_s: float  # the interval
    missing: int  # samples missing

    def to_json(self) -> dict:
        return {"at_s": self.at_s, "length_s": self.length_s, "missing_samples": self.missing}


@dataclass(frozen=True)
class TimeBase:
    """What the time column held (figures of the whole record, before it was split)."""

    step_s: float
    gaps: tuple[Gap, ...] = ()
    repeated_stamps: int = 0  # stamps equal to the one before, with new samples
    duplicate_rows: int = 0  # rows written twice (dropped)
    jitter_max_s: float = 0.0  # largest distance of a stamp from the uniform grid
    resampled: bool = False
    start: str = ""  # the first stamp as a date-time, when the file gives one
    parts: int = 1
    left_out: tuple[str, ...] = ()

    def to_json(self) -> dict:
        return {"start": self.start or None, "step_s": self.step_s, "gaps": [g.to_json() for g in self.gaps],
                "repeated_stamps": self.repeated_stamps, "duplicate_rows": self.duplicate_rows,
                "jitter_max_s": self.jitter_max_s,
                "jitter_percent_of_step": 100 * self.jitter_max_s / self.step_s if self.step_s else None,
                "resampled": self.resampled, "parts": self.parts, "left_out": list(self.left_out)}


@dataclass(frozen=True)
class Part:
    """A stretch of the record on a uniform time base."""

    t_s: np.ndarray
    data: np.ndarray
    notes: tuple[str, ...]
    time_base: TimeBase
    index: int = 0  # 1-based when the record was split, else 0


def _fmt_at(t0: float, start: str) -> str:
    return f"{t0:.6g} s" + (f" after {start}" if start else "")


def regularise(t, data, *, source: str, resolution_s: float = 0.0, resample: bool = False,
               start: str = "") -> list[Part]:
    """The record's parts on uniform time bases (one part when there is no gap)."""
    t = np.asarray(t, float)
    data = np.asarray(data, float)
    n = t.size
    if not np.all(np.isfinite(t)):
        raise ProblemError("the time column has non-finite values", file=source, key="time")
    dt = np.diff(t)
    if np.any(dt < 0):
        i = int(np.argmax(dt < 0))
        raise ProblemError(f"time goes backwards at sample {i + 1} ({t[i]:.6g} s → {t[i + 1]:.6g} s)", file=source,
                           key="time")
    notes: list[str] = []
    # rows written twice: same stamp, same samples
    rep = np.flatnonzero(dt == 0)
    dup = np.zeros(0, int)
    if rep.size:
        same = np.all((data[rep + 1] == data[rep]) | (np.isnan(data[rep + 1]) & np.isnan(data[rep])), axis=1)
        dup = rep[same] + 1
        if dup.size:
            notes.append(f"{dup.size} rows written twice (same time stamp, same samples; first at "
                         f"{_fmt_at(t[dup[0]] - t[0], start)}): dropped")
            keep = np.ones(n, bool)
            keep[dup] = False
            t, data = t[keep], data[keep]
            n = t.size
            dt = np.diff(t)
    if n < 2:
        raise ProblemError("the record has a single sample; a decay needs many periods", file=source)
    h = float(np.median(dt))
    if h <= 0:  # stamps coarser than the sampling: most of them repeat
        h = float((t[-1] - t[0]) / (n - 1))
        if h <= 0:
            raise ProblemError(f"time stands still: every sample is stamped {t[0]:.6g} s", file=source, key="time")
    repeats = int(np.count_nonzero(dt == 0))
    if repeats:
        i = int(np.argmax(dt == 0))
        notes.append(f"{repeats} repeated time stamps with new samples (first at {_fmt_at(t[i] - t[0], start)}): "
                     "stamp jitter; " + ("the samples are interpolated from their stamps" if resample else
                                         "the samples are taken as uniform"))
    # gaps: long intervals that neither neighbour makes up
    prev = np.concatenate([[h], dt[:-1]])
    nxt = np.concatenate([dt[1:], [h]])
    is_gap = (dt > GAP_STEPS * h) & (dt + prev > (GAP_STEPS + 1) * h) & (dt + nxt > (GAP_STEPS + 1) * h)
    gi = np.flatnonzero(is_gap)
    gaps = tuple(Gap(float(t[i] - t[0]), float(dt[i]), max(1, int(round(dt[i] / h)) - 1)) for i in gi)
    split_at = [int(i) for i, g in zip(gi, gaps) if not (resample and g.missing <= FILL_MAX_SAMPLES)]
    if gaps:
        filled = len(gaps) - len(split_at)
        shown = ", ".join(f"{g.length_s:.4g} s at {_fmt_at(g.at_s, start)} ({g.missing} samples missing)"
                          for g in gaps[:3]) + (f" and {len(gaps) - 3} more" if len(gaps) > 3 else "")
        what = []
        if filled:
            what.append(f"{filled} of at most {FILL_MAX_SAMPLES} missing samples interpolated over (resample)")
        if split_at:
            what.append(f"the record is split at {'them' if len(split_at) > 1 else 'it'} into "
                        f"{len(split_at) + 1} parts, each analysed as a record"
                        + ("" if resample else f" (--resample interpolates over gaps of up to {FILL_MAX_SAMPLES} "
                           "missing samples)"))
        notes.append(f"{len(gaps)} gap{'s' if len(gaps) > 1 else ''} in the time column (step {h * 1e3:.6g} ms): "
                     f"{shown}; " + "; ".join(what))
    bounds = [0] + [i + 1 for i in split_at] + [n]
    spans = [(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    longest = max(t[b - 1] - t[a] for a, b in spans)
    left_out = tuple(f"{t[a] - t[0]:.6g}–{t[b - 1] - t[0]:.6g} s" for a, b in spans
                     if len(spans) > 1 and (t[b - 1] - t[a] < MIN_PART_FRACTION * longest or b - a < 2))
    if left_out:
        notes.append(f"parts shorter than {100 * MIN_PART_FRACTION:g} % of the longest left out: {', '.join(left_out)}")
    kept = [(a, b) for a, b in spans if not (len(spans) > 1 and (t[b - 1] - t[a] < MIN_PART_FRACTION * longest
                                                                  or b - a < 2))]
    parts = []
    jitter_all = 0.0
    made = []
    for a, b in kept:
        tp, yp = t[a:b], data[a:b]
        m = tp.size
        if resample and any(a <= i < b - 1 for i in gi):
            # filled gaps: the grid is the nominal step, counted from the part's first stamp
            k = np.round((tp - tp[0]) / h).astype(np.int64)
            step = float((tp[-1] - tp[0]) / k[-1]) if k[-1] > 0 else h
        else:
            k = np.arange(m)
            step = float((tp[-1] - tp[0]) / (m - 1)) if m > 1 else h
        grid = tp[0] + step * k
        off = float(np.max(np.abs(tp - grid))) if m else 0.0
        rounded = resolution_s > 0 and off <= 1.5 * resolution_s + 1e-9 * step
        jitter = 0.0 if rounded or off <= 1e-6 * step else off
        jitter_all = max(jitter_all, jitter)
        pn: list[str] = []
        if rounded and abs(h / step - 1) > 1e-6:
            pn.append(f"time values rounded to {resolution_s:.1g} s: step {step * 1e3:.7g} ms from the first and last "
                      "sample")
        if resample and (jitter or repeats or k[-1] != m - 1):
            tu = tp[0] + step * np.arange(int(k[-1]) + 1)
            ts, idx = np.unique(tp, return_inverse=True)
            if ts.size < tp.size:  # stamps that repeat: their samples' mean
                cnt = np.bincount(idx)
                yp = np.column_stack([np.bincount(idx, weights=yp[:, j]) / cnt for j in range(yp.shape[1])])
            yp = np.column_stack([np.interp(tu, ts, yp[:, j]) for j in range(yp.shape[1])])
            tp = tu
        else:
            tp = grid if k[-1] == m - 1 else tp[0] + step * np.arange(m)
        made.append((tp, yp, pn, step))
    if jitter_all:
        notes.append(f"time stamps jitter by up to {jitter_all * 1e3:.4g} ms ({100 * jitter_all / h:.3g} % of the "
                     f"{h * 1e3:.6g} ms step) around a uniform grid: "
                     + ("resampled from the stamps onto the grid (resample)" if resample else
                        "the samples are taken as uniform (--resample interpolates from the stamps instead)"))
    tb = TimeBase(h, gaps, repeats, int(dup.size), jitter_all, bool(resample and (jitter_all or repeats or gaps)), start,
                  len(made), left_out)
    for j, (tp, yp, pn, step) in enumerate(made):
        parts.append(Part(tp, yp, tuple(notes + pn), tb, j + 1 if len(made) > 1 else 0))
    return parts
