"""The declared uncertainty of the loop: extra (or less) loop delay and the actuator's gain.

A corner of the box is (k, γ): k whole samples more loop delay, the plant's gain times γ.
Both are exact on the residue plant (:meth:`~ribbonopt.control.evaluate.PlantBank.at_corners`)
and, for the LAPACK check, the same loop as the nominal plant closed by the controller
with k samples more delay and γ times the gain (:func:`~ribbonopt.control.certify.at_corner`).
The tuner starts with the empty deck at every corner; each adversarial round evaluates
every design scenario at every corner and adds the worst violations, so the floors hold
over scenarios × box without carrying every product row into the optimisation.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from ribbonopt.control.design_set import DesignSet
from ribbonopt.control.evaluate import evaluate
from ribbonopt.control.structure import LAGRANGE_ORDER, ControllerParams
from ribbonopt.errors import ProblemError
from ribbonopt.problem.schema import Problem, TuningSpec

__all__ = ["uncertainty_corners", "with_realisable_delay", "corner_violations", "random_corners", "corner_box_check",
           "uncertainty_record", "MAX_CORNER_ROWS_PER_ROUND"]

#: Each adversarial round adds at most this many (scenario, corner) rows, the worst first.
MAX_CORNER_ROWS_PER_ROUND = 8


def _samples(spec: TuningSpec) -> tuple[int, int]:
    lo, hi = spec.extra_loop_delay_s
    return int(round(lo / spec.sample_time_s)), int(round(hi / spec.sample_time_s))


def uncertainty_corners(spec: TuningSpec) -> list[tuple[int, float]]:
    """The box's structured points other than the nominal loop: every combination of
    {less, none, more} delay and {low, 1, high} gain (up to 8)."""
    if not spec.uncertain:
        return []
    klo, khi = _samples(spec)
    glo, ghi = spec.actuator_gain_range
    pts = itertools.product(sorted({klo, 0, khi}), sorted({glo, 1.0, ghi}))
    return [(int(k), float(g)) for k, g in pts if (k, g) != (0, 1.0)]


def with_realisable_delay(spec: TuningSpec, problem: Problem) -> TuningSpec:
    """Less loop delay than modelled is realised by a shorter controller delay, so the
    controller keeps at least the declared reduction (plus its interpolation stencil):
    the delay bounds' lower end is raised to that, or the request is refused."""
    klo, _ = _samples(spec)
    if klo >= 0:
        return spec
    need = (-klo + (LAGRANGE_ORDER - 1) // 2 + 1) * spec.sample_time_s
    lo, hi = spec.delay_bounds_s
    if need > hi:
        raise ProblemError(f"extra_loop_delay_ms allows {1e3 * -spec.extra_loop_delay_s[0]:g} ms less loop delay, "
                           f"which needs a controller delay of at least {1e3 * need:g} ms; delay_bounds_s ends at "
                           f"{1e3 * hi:g} ms", file=problem.source_file, key="extra_loop_delay_ms")
    return dataclasses.replace(spec, delay_bounds_s=(max(lo, need), hi)) if need > lo else spec


def _margins(P: DesignSet, ev, bank, target: float) -> np.ndarray:
    m1 = P.objective.of(ev) - target
    mo = np.where(bank.other_modes, ev.zeta - P.floors[None, :], np.inf).min(axis=1)
    return np.where(ev.converged.all(axis=1), np.minimum(m1, mo), -np.inf)


def corner_violations(P: DesignSet, params: ControllerParams, target: float, box, tolerance: float):
    """(rows, corners) of the design set's nominal scenarios whose loop at a corner of the
    box breaks a guarantee by more than ``tolerance``, the worst first (at most
    :data:`MAX_CORNER_ROWS_PER_ROUND`), leaving out those already in the set."""
    pl = P.plants
    nom = pl.nominal_rows
    rows = np.repeat(nom, len(box))
    cs = np.tile(np.asarray(box, float), (len(nom), 1))
    bank = pl.bank.at_corners(rows, cs[:, 0].astype(int), cs[:, 1])
    m = _margins(P, evaluate(bank, params), bank, target)
    have = {(pl.scenarios[i].masses_kg, pl.scenarios[i].positions_m, tuple(pl.corner_of[i])) for i in range(len(pl.scenarios))}
    out_r, out_c = [], []
    for j in np.argsort(m):
        if m[j] >= -tolerance or len(out_r) >= MAX_CORNER_ROWS_PER_ROUND:
            break
        sc = pl.scenarios[rows[j]]
        if (sc.masses_kg, sc.positions_m, (cs[j, 0], cs[j, 1])) in have:
            continue
        out_r.append(int(rows[j]))
        out_c.append((int(cs[j, 0]), float(cs[j, 1])))
    return out_r, out_c


def random_corners(spec: TuningSpec, count: int, seed: int) -> np.ndarray:
    """(count, 2): a seeded draw from the box, uniform in whole samples and in gain."""
    rng = np.random.default_rng(seed)
    klo, khi = _samples(spec)
    glo, ghi = spec.actuator_gain_range
    return np.column_stack([rng.integers(klo, khi + 1, count), rng.uniform(glo, ghi, count)])


def corner_box_check(plants, params: ControllerParams, box, floors: np.ndarray) -> dict:
    """Every nominal design scenario at every corner of the box, by LAPACK
    (:func:`~ribbonopt.control.certify.verify_design`): do all floors hold?"""
    from ribbonopt.control.certify import verify_design

    nom = plants.nominal_rows
    rows = np.repeat(nom, len(box))
    cs = np.tile(np.asarray(box, float), (len(nom), 1))
    v = verify_design([plants.sampled[i] for i in rows], params, (0,), corners=cs)
    live = plants.bank.other_modes[rows]
    margin = np.where(live, v.zeta - floors[None, :], np.inf).min()
    return {"checks": int(len(rows)), "corners": [list(c) for c in box], "worst_zeta1": float(v.zeta[:, 0].min()),
            "min_margin_other_modes": float(margin), "max_spectral_radius": float(v.spectral_radius.max()),
            "max_tracking_mismatch": float(v.max_mismatch),
            "all_floors_hold": bool(margin >= -1e-6 and v.spectral_radius.max() < 1 and v.max_mismatch < 1e-6)}


def uncertainty_record(spec: TuningSpec, box, box_check: dict | None) -> dict:
    if not box:
        return {}
    return {"extra_loop_delay_ms": [1e3 * v for v in spec.extra_loop_delay_s],
            "actuator_gain_range": list(spec.actuator_gain_range),
            "corners": [{"extra_delay_samples": k, "gain_factor": g} for k, g in box],
            "box_check": box_check}
