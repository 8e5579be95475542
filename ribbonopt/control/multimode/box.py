"""The declared loop box for the multivariable tuner: extra loop delay and the actuators' gain.

As for the single loop (:mod:`ribbonopt.control.plant.uncertainty`), a corner (k, γ) is the
same plant with k whole samples more loop delay and its gain times γ, exact on the channel
bank (:meth:`~ribbonopt.control.multimode.bank.ChannelBank.at_corners`). The design set
starts with the empty deck at every corner of the box; each screening round evaluates
every nominal design scenario at every corner and adds the rows that break the design
most (:func:`corner_violators`), so the objective and the floors hold over scenarios ×
box without carrying every product row into the solve. :func:`box_check` checks the
product at the end, by continuation, and by LAPACK on the rows with the least margin.
"""

from __future__ import annotations

import numpy as np

from ribbonopt.control.multimode.bank import channel_bank
from ribbonopt.control.multimode.design import MultiDesignSet
from ribbonopt.control.multimode.evaluate import evaluate_multi
from ribbonopt.control.multimode.full_check import full_check
from ribbonopt.control.multimode.structure import MultiModeController
from ribbonopt.control.plant.bank import corner_label
from ribbonopt.control.plant.uncertainty import MAX_CORNER_ROWS_PER_ROUND

__all__ = ["corner_violators", "box_check", "row_margins", "LAPACK_ROWS"]

#: the rows of a product check with the least margin that LAPACK checks again
LAPACK_ROWS = 12


def row_margins(P: MultiDesignSet, ev, floors: np.ndarray, objective: float, tolerance: float,
                floor_tolerance: float) -> np.ndarray:
    """Per row, the least of (objective margin + ``tolerance``) and (floor margin +
    ``floor_tolerance``); −inf where a pole was lost. Negative: the row breaks the design."""
    obj = (ev.zeta[:, list(P.targets)] * P.weights[None, :]).min(axis=1) - objective
    fl = np.where(np.isfinite(floors)[None, :], ev.zeta - floors[None, :], np.inf).min(axis=1)
    return np.where(ev.converged.all(axis=1), np.minimum(obj + tolerance, fl + floor_tolerance), -np.inf)


def _product(plants, box):
    """(rows, corners) of every nominal row of ``plants`` at every corner of ``box``."""
    nom = np.nonzero((plants.corner_of[:, 0] == 0) & (plants.corner_of[:, 1] == 1))[0]
    rows = np.repeat(nom, len(box))
    return rows, np.tile(np.asarray(box, float), (len(nom), 1))


def corner_violators(P: MultiDesignSet, plants, ctrl: MultiModeController, box, tolerance: float,
                     floor_tolerance: float):
    """(rows, corners): nominal rows of the design set's ``plants`` whose loop at a corner of
    ``box`` breaks ``ctrl``'s objective by more than ``tolerance`` or a floor by more than
    ``floor_tolerance``, the worst first (at most MAX_CORNER_ROWS_PER_ROUND), leaving out
    those already in the set."""
    rows, cs = _product(plants, box)
    # the nominal rows' shift is zero and their gain one: the corner is theirs alone
    bank = P.bank.subset(rows).at_corners(np.arange(len(rows)), cs[:, 0].astype(int), cs[:, 1])
    ev = evaluate_multi(bank, ctrl)
    m = row_margins(P, ev, P.floors, P.score(ctrl).objective, tolerance, floor_tolerance)
    have = {(s.masses_kg, s.positions_m, tuple(c)) for s, c in zip(plants.scenarios, plants.corner_of)}
    out_r, out_c = [], []
    for j in np.argsort(m):
        if m[j] >= 0 or len(out_r) >= MAX_CORNER_ROWS_PER_ROUND:
            break
        sc = plants.scenarios[rows[j]]
        if (sc.masses_kg, sc.positions_m, (cs[j, 0], cs[j, 1])) in have:
            continue
        out_r.append(int(rows[j]))
        out_c.append((int(cs[j, 0]), float(cs[j, 1])))
    return out_r, out_c


def box_check(P: MultiDesignSet, plants, ctrl: MultiModeController, box, floors: np.ndarray, W, B) -> dict:
    """Every nominal design scenario at every corner of ``box`` by continuation; the
    :data:`LAPACK_ROWS` rows with the least margin, and every row breaking a floor, again by
    LAPACK (the nominal plant closed by the shifted controller). ``floors`` the check's
    (not the design set's backed-off ones)."""
    rows, cs = _product(plants, box)
    sampled = [plants.sampled[i] for i in rows]
    bank = channel_bank(sampled, W, B, cs)
    ev = evaluate_multi(bank, ctrl)
    zt = np.where(ev.converged, ev.zeta, -np.inf)
    fl = np.where(np.isfinite(floors)[None, :], zt - floors[None, :], np.inf).min(axis=1)
    obj = (zt[:, list(P.targets)] * P.weights[None, :]).min(axis=1)
    pick = np.unique(np.concatenate([np.argsort(np.minimum(fl, obj))[:LAPACK_ROWS], np.nonzero(fl < 0)[0]]))
    sub = type(ev)(ev.z[pick], ev.zeta[pick], ev.frequency_hz[pick], ev.converged[pick])
    lap = full_check([sampled[i] for i in pick], ctrl, sub, corners=cs[pick])
    i = int(np.argmin(obj))
    return {"checks": int(len(rows)), "corners": [{"extra_delay_samples": int(k), "gain_factor": float(g)}
                                                   for k, g in box],
            "worst_objective": float(obj[i]),
            "worst_row": f"{plants.scenarios[rows[i]].name} @ {corner_label(int(cs[i, 0]), float(cs[i, 1]), P.bank.Ts)}",
            "worst_per_mode": [float(v) for v in zt.min(axis=0)], "least_floor_margin": float(fl.min()),
            "all_converged": bool(ev.converged.all()), "lapack_checks": int(len(pick)),
            "lapack": lap.to_json(),
            "all_floors_hold": bool(fl.min() >= -1e-6 and lap.stable and lap.zeta_difference < 1e-6
                                    and ev.converged.all())}
