"""Whether a design meets the problem's margin goal (``[tuning] min_delay_margin_ms``,
``min_gain_margin``), judged by paths other than the tuner's own rows.

The tuner holds every mode above its design floor at the margin corners of its design
set (:func:`~ribbonopt.control.plant.uncertainty.margin_corners`). Here the goal is
checked three ways: the reported margins (:mod:`ribbonopt.control.checks.margins`, a
continuation scan every sample and 3 % of gain, crossings interpolated) must reach it;
every nominal design scenario closed with the goal's extra delay and with its gain
factor must keep every mode above its floor by LAPACK (all eigenvalues of the exact
loop, :func:`~ribbonopt.control.checks.certify.verify_design`); and the held-out
scenarios at every margin corner, by the continuation, with the least-margin dozen and
any that break a floor again by LAPACK.
"""

from __future__ import annotations

import math

import numpy as np

from ribbonopt.control.checks.certify import verify_design
from ribbonopt.control.checks.margins import Margins
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.problem.schema import TuningSpec

__all__ = ["goal_corners", "margin_goal_record", "describe_margin_goal", "LAPACK_ROWS"]

#: Held-out rows at margin corners closed again by LAPACK: the least margin first.
LAPACK_ROWS = 12
#: A floor is held when the damping is no more than this below it (the certificates' slack).
SLACK = 1e-6


def goal_corners(spec: TuningSpec) -> list[tuple[int, float]]:
    """The goal itself as loop shifts: (the goal's delay in whole samples, rounded up, 1)
    and (0, the gain factor)."""
    out = []
    if spec.min_delay_margin_s > 0:
        out.append((math.ceil(spec.min_delay_margin_s / spec.sample_time_s - 1e-9), 1.0))
    if spec.min_gain_margin > 1:
        out.append((0, float(spec.min_gain_margin)))
    return out


def _least(zeta: np.ndarray, floors: np.ndarray, live: np.ndarray) -> np.ndarray:
    """Per row, the least damping above its floor over the coupled modes (mode 1 included)."""
    return np.where(live, zeta - floors[None, :], np.inf).min(axis=1)


def margin_goal_record(nom, heldout, params: ControllerParams, spec: TuningSpec, floors: np.ndarray,
                       margins: Margins, corners) -> dict:
    """``tuning.json``'s ``margin_goal``: the goal, the margins reported, the LAPACK check of
    every nominal design scenario (``nom``, ScenarioPlants) at the goal and the held-out
    check (``heldout``, ScenarioPlants of the model, or None) at every margin ``corners``;
    ``met`` when all three hold."""
    tol = margins.tolerated()
    d = tol["extra_delay_s"]["value"]
    g = tol["gain_up"]["value"]
    d_ok = spec.min_delay_margin_s <= 0 or d is None or d >= spec.min_delay_margin_s - 1e-12
    g_ok = spec.min_gain_margin <= 1 or g is None or g >= spec.min_gain_margin * (1 - 1e-12)
    goal = goal_corners(spec)
    rows = np.repeat(np.arange(len(nom.scenarios)), len(goal))
    cs = np.tile(np.asarray(goal, float), (len(nom.scenarios), 1))
    v = verify_design([nom.sampled[i] for i in rows], params, (0,), corners=cs)
    lap = _least(v.zeta, floors, nom.bank.coupled[rows])
    i_lap = int(np.argmin(lap))
    lapack = {"checks": int(len(rows)), "least_margin_pp": 100 * float(lap[i_lap]),
              "least_row": f"{nom.scenarios[rows[i_lap]].name} at {_corner_text(cs[i_lap], spec.sample_time_s)}",
              "max_spectral_radius": float(v.spectral_radius.max()), "max_tracking_mismatch": float(v.max_mismatch),
              "holds": bool(lap.min() >= -SLACK and v.spectral_radius.max() < 1 and v.max_mismatch < 1e-6)}
    out = {"min_delay_margin_ms": 1e3 * spec.min_delay_margin_s, "min_gain_margin": spec.min_gain_margin,
           "design_corners": [{"extra_delay_samples": int(k), "gain_factor": float(gf)} for k, gf in corners],
           "reported": {"extra_delay_ms": None if d is None else 1e3 * d, "gain_up_factor": g,
                        "extra_delay_binding": {k: tol["extra_delay_s"][k] for k in ("mode", "scenario")},
                        "gain_up_binding": {k: tol["gain_up"][k] for k in ("mode", "scenario")},
                        "meets_goal": bool(d_ok and g_ok)},
           "lapack_check": lapack}
    ok = d_ok and g_ok and lapack["holds"]
    if heldout is not None and len(heldout.scenarios):
        out["heldout_check"] = _heldout(heldout, params, floors, list(goal) + [c for c in corners if c not in goal],
                                        spec.sample_time_s)
        ok = ok and out["heldout_check"]["holds"]
    out["met"] = bool(ok)
    return out


def _heldout(ho, params: ControllerParams, floors: np.ndarray, corners, Ts: float) -> dict:
    rows = np.repeat(np.arange(len(ho.scenarios)), len(corners))
    cs = np.tile(np.asarray(corners, float), (len(ho.scenarios), 1))
    bank = ho.bank.at_corners(rows, cs[:, 0].astype(int), cs[:, 1])
    ev = evaluate(bank, params)
    hfloors = np.minimum(floors, ho.open_loop_zeta.min(axis=0))
    m = np.where(ev.converged.all(axis=1), _least(ev.zeta, hfloors, bank.coupled), -np.inf)
    pick = np.unique(np.concatenate([np.argsort(m)[:LAPACK_ROWS], np.nonzero(m < -SLACK)[0]]))
    v = verify_design([ho.sampled[i] for i in rows[pick]], params, (0,), corners=cs[pick])
    lap = _least(v.zeta, hfloors, bank.coupled[pick])
    least = float(min(m.min(), lap.min()))
    i = int(np.argmin(m))
    return {"scenarios": len(ho.scenarios), "checks": int(len(rows)), "lapack_checks": int(len(pick)),
            "least_margin_pp": 100 * least,
            "least_row": f"{ho.scenarios[rows[i]].name} at {_corner_text(cs[i], Ts)}",
            "holds": bool(least >= -SLACK and v.spectral_radius.max() < 1 and v.max_mismatch < 1e-6)}


def _corner_text(c, Ts: float) -> str:
    k, g = int(c[0]), float(c[1])
    return f"+{1e3 * k * Ts:g} ms" if k else f"gain ×{g:.3g}"


def describe_margin_goal(doc: dict | None) -> str:
    """One line from ``tuning.json``'s ``margin_goal``."""
    if not doc:
        return "none set"
    goal = []
    if doc["min_delay_margin_ms"] > 0:
        goal.append(f"+{doc['min_delay_margin_ms']:g} ms")
    if doc["min_gain_margin"] > 1:
        goal.append(f"gain × {doc['min_gain_margin']:g}")
    lap = doc["lapack_check"]
    text = (f"{' and '.join(goal)} with every mode above its floor: "
            f"{'met' if doc['met'] else 'NOT met'}; LAPACK at the goal on {lap['checks']} rows, least "
            f"{lap['least_margin_pp']:+.4f} pp ({lap['least_row']})")
    ho = doc.get("heldout_check")
    if ho:
        text += (f"; held-out: {ho['checks']} checks at every margin corner, least {ho['least_margin_pp']:+.4f} pp "
                 f"({ho['least_row']})")
    return text
