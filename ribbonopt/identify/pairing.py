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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ribbonopt.identify.ssi import mac

__all__ = ["Pairing", "pair_modes"]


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
