"""Measured modes paired with the model's, after they were found in the data.

A measured mode pairs with a model mode when their frequencies differ by at most
``tolerance`` (relative, default 5 %), or — where the channels have deck positions, so
the model's shape at the channels is known — by at most ``tolerance_with_shape``
(default 15 %) with a MAC of at least ``min_mac`` (default 0.8) between the measured
and the model shape. Each model mode takes at most one measured mode (Hungarian
assignment on |Δf|/f + (1 − MAC)). A measured mode that pairs with nothing is
*unpaired*: reported with its frequency, damping and shape, never written into the
problem file.

Why two tolerances: an eight-plate chain is 10–15 % stiff on modes 5–7 of the real TU
Berlin bridge (docs/model.md), so frequency alone cannot tell a model mode from a mode
the model does not have (a torsional mode, another bridge). Frequency alone is trusted
only close by; further away the shape has to agree as well.

**A record against the model as a set** (:func:`match_record`). One mode near a model
mode proves nothing: a foreign bridge or a monitoring export has modes everywhere, and
one of them lands within 5 % of some model mode. So a record is first asked which model
modes it *could* show — inside its band, at least :data:`MIN_CYCLES` periods in the
analysed length, :data:`SEPARATION_PER_LENGTH`/T from the next model mode, and, where the
channels' deck positions are known, not at a node of every channel — and only those the
user asked for count. When fewer than half of them are found, or when the whole record
pairs a single mode and by frequency alone, the record does not match the model and
nothing of it is written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ribbonopt.identify.ssi import mac

__all__ = ["Pairing", "pair_modes", "ModelModeCheck", "RecordMatch", "match_record", "MIN_CYCLES",
           "SEPARATION_PER_LENGTH", "MIN_VISIBILITY"]

#: a mode shows in a record of T seconds only with this many periods in it (SSI's block
#: rows and a decay fit both need several periods; ten leave a margin)
MIN_CYCLES = 10
#: two modes closer than this / T (Hz) are one peak in a record of T seconds (the width
#: of a Hann-windowed line is about 2/T)
SEPARATION_PER_LENGTH = 2.0
#: a mode whose largest value at the channels is below this fraction of its largest on the
#: deck sits at a node of every channel: the record cannot be expected to show it
MIN_VISIBILITY = 0.1


@dataclass(frozen=True)
class Pairing:
    measured: int  # index into the measured list
    model_mode: int | None  # 1-based model mode, None when unpaired
    frequency_error: float  # (measured − model) / model, NaN when unpaired
    mac: float  # NaN where no shapes are known
    reason: str  # why it paired or why not


def pair_modes(measured_hz, model_hz, *, measured_shapes=None, model_shapes=None, tolerance: float = 0.05,
               tolerance_with_shape: float = 0.15, min_mac: float = 0.8) -> list[Pairing]:
    """Pair measured modes (frequencies (m,), shapes (channels, m)) with model modes
    (frequencies (M,), shapes at the same channels (channels, M))."""
    fm = np.asarray(measured_hz, float)
    fM = np.asarray(model_hz, float)
    if fm.size == 0:
        return []
    rel = (fm[:, None] - fM[None, :]) / fM[None, :]
    have_shapes = measured_shapes is not None and model_shapes is not None and np.asarray(measured_shapes).shape[0] >= 2
    M = mac(np.asarray(measured_shapes, float), np.asarray(model_shapes, float)) if have_shapes else np.full(rel.shape, np.nan)
    ok_f = np.abs(rel) <= tolerance
    if have_shapes:
        ok = (ok_f & (M >= min_mac)) | ((np.abs(rel) <= tolerance_with_shape) & (M >= min_mac))
        cost = np.abs(rel) + (1 - M)
    else:
        ok = ok_f
        cost = np.abs(rel)
    big = 1e6
    c = np.where(ok, cost, big)
    rows, cols = linear_sum_assignment(c)
    taken = {r: k for r, k in zip(rows, cols) if c[r, k] < big}
    out = []
    for i in range(fm.size):
        if i in taken:
            k = taken[i]
            why = (f"{100 * rel[i, k]:+.1f} % from model mode {k + 1}" +
                   (f", MAC {M[i, k]:.2f}" if have_shapes else " (no channel positions: frequency only)"))
            out.append(Pairing(i, int(k) + 1, float(rel[i, k]), float(M[i, k]), why))
        else:
            k = int(np.argmin(np.abs(rel[i])))
            why = f"nearest model mode {k + 1} at {fM[k]:.4g} Hz is {100 * rel[i, k]:+.1f} % away"
            if have_shapes:
                why += f" (MAC {M[i, k]:.2f}); pairing needs ≤ {100 * tolerance:g} %, or ≤ {100 * tolerance_with_shape:g} % " \
                       f"with MAC ≥ {min_mac:g}"
            else:
                why += f"; pairing needs ≤ {100 * tolerance:g} % (give channel positions to pair further by shape)"
            if ok[i].any():
                why = "another measured mode took the model mode it could pair with"
            out.append(Pairing(i, None, float("nan"), float("nan"), why))
    return out


@dataclass(frozen=True)
class ModelModeCheck:
    """One model mode against one record: could the record show it, was it found."""

    mode: int  # 1-based
    frequency_hz: float
    asked: bool  # among the modes asked for ([identification] modes / --modes; all when not given)
    resolvable: bool
    why_not_resolvable: str  # empty when resolvable
    found_as: int | None  # index of the measured mode paired with it, None when not found

    def to_json(self) -> dict:
        return {"mode": self.mode, "frequency_hz": self.frequency_hz, "asked": self.asked,
                "resolvable": self.resolvable, "why_not_resolvable": self.why_not_resolvable,
                "found": None if self.found_as is None else self.found_as + 1}


@dataclass(frozen=True)
class RecordMatch:
    """The verdict on one record as a whole: does it match the model?"""

    matches: bool
    reason: str
    checks: tuple[ModelModeCheck, ...]

    @property
    def expected(self) -> tuple[int, ...]:
        """Model modes asked for that the record could resolve."""
        return tuple(c.mode for c in self.checks if c.asked and c.resolvable)

    @property
    def found(self) -> tuple[int, ...]:
        return tuple(c.mode for c in self.checks if c.asked and c.resolvable and c.found_as is not None)

    @property
    def missing(self) -> tuple[int, ...]:
        return tuple(c.mode for c in self.checks if c.asked and c.resolvable and c.found_as is None)

    def to_json(self) -> dict:
        return {"matches": self.matches, "reason": self.reason, "expected_modes": list(self.expected),
                "found_modes": list(self.found), "missing_modes": list(self.missing),
                "model_modes": [c.to_json() for c in self.checks]}


def match_record(pairings, model_hz, *, band_hz, length_s: float, asked=None, visibility=None) -> RecordMatch:
    """The verdict on a record from its pairings (:func:`pair_modes`).

    Parameters
    ----------
    pairings : sequence of Pairing
    model_hz : (M,) array
    band_hz : (float, float)
        The band the record was analysed in.
    length_s : float
        The analysed length of the record.
    asked : collection of int, optional
        1-based model modes asked for (default: all).
    visibility : (M,) array, optional
        Per model mode, its largest value at the record's channels over its largest on
        the deck (None where the channels' positions are unknown).
    """
    fM = np.asarray(model_hz, float)
    T = max(float(length_s), 1e-9)
    found = {p.model_mode: p.measured for p in pairings if p.model_mode is not None}
    lo, hi = band_hz
    checks = []
    for k, f in enumerate(fM, start=1):
        why = ""
        others = np.delete(fM, k - 1)
        gap = float(np.min(np.abs(others - f))) if others.size else math.inf
        if not lo <= f <= hi:
            why = f"outside the band {lo:g}–{hi:g} Hz"
        elif f * T < MIN_CYCLES:
            why = f"{f * T:.1f} periods in {T:.3g} s (needs {MIN_CYCLES})"
        elif gap < SEPARATION_PER_LENGTH / T:
            why = f"{gap:.3g} Hz from the next model mode: a {T:.3g} s record cannot separate them"
        elif visibility is not None and visibility[k - 1] < MIN_VISIBILITY:
            why = f"at a node of every channel (largest there {visibility[k - 1]:.2f} of its largest on the deck)"
        # a mode found although it was not expected to show is counted as shown
        resolvable = not why or k in found
        checks.append(ModelModeCheck(k, float(f), asked is None or k in asked, resolvable,
                                     "" if resolvable else why, found.get(k)))
    out = RecordMatch(True, "", tuple(checks))
    expected, got = out.expected, out.found
    paired = [p for p in pairings if p.model_mode is not None]
    names = lambda ms: ", ".join(f"{m} ({fM[m - 1]:.3g} Hz)" for m in ms)  # noqa: E731
    if not expected:
        return RecordMatch(False, "it cannot resolve any of the model modes asked for "
                           + ("(" + "; ".join(f"mode {c.mode}: {c.why_not_resolvable}" for c in checks if c.asked) + ")"
                              if any(c.asked for c in checks) else ""), out.checks)
    if 2 * len(got) < len(expected):
        return RecordMatch(False, f"it shows {len(got)} of the {len(expected)} model modes it could resolve; missing "
                           f"mode(s) {names(out.missing)}", out.checks)
    if len(paired) == 1 and not math.isfinite(paired[0].mac):
        return RecordMatch(False, f"a single mode pairs (with model mode {paired[0].model_mode}), by frequency alone: "
                           "no evidence that this is the structure of the model (give the deck positions of two or "
                           "more channels, [identification] channel_positions_m, so shapes can be compared)", out.checks)
    return RecordMatch(True, f"it shows {len(got)} of the {len(expected)} model modes it could resolve"
                       + (f" (not found: {names(out.missing)})" if out.missing else ""), out.checks)
