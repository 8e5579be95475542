"""The declared uncertainty of the loop: extra (or less) loop delay and the actuator's gain.

A corner of the box is (k, γ): k whole samples more loop delay, the plant's gain times γ.
Both are exact on the residue plant (:meth:`~ribbonopt.control.loop.evaluate.PlantBank.at_corners`)
and, for the LAPACK check, the same loop as the nominal plant closed by the controller
with k samples more delay and γ times the gain (:func:`~ribbonopt.control.checks.certify.at_corner`).
The tuner starts with the empty deck at every corner; each adversarial round evaluates
every design scenario at every corner and adds the worst violations, so the floors hold
over scenarios × box without carrying every product row into the optimisation.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from ribbonopt.control.checks.certify import verify_design
from ribbonopt.control.plant.bank import ScenarioPlants, corner_label
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.loop.evaluate import evaluate, evaluate_near
from ribbonopt.control.loop.structure import LAGRANGE_ORDER, ControllerParams
from ribbonopt.errors import ProblemError
from ribbonopt.problem.schema import Problem, TuningSpec

__all__ = ["uncertainty_corners", "with_realisable_delay", "corner_violations", "random_corners", "corner_box_check",
           "uncertainty_record", "MAX_CORNER_ROWS_PER_ROUND", "VariantPool", "variant_violations", "product_check",
           "VARIANT_SCENARIOS_PER_ROUND", "margin_corners", "MARGIN_DELAY_STEP_S", "MARGIN_GAIN_STEP"]

#: Each adversarial round adds at most this many (scenario, corner) rows, the worst first.
MAX_CORNER_ROWS_PER_ROUND = 8
#: A floor breached by less than this is the solver's tolerance (the final checks' 1e-6).
FLOOR_SLACK = 1e-6
#: Each round builds the empty deck and this many of the design scenarios with the least
#: margin at every variant of the plant (control/plant/variants.py) not yet in the set.
VARIANT_SCENARIOS_PER_ROUND = 3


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


#: A margin goal (``min_delay_margin_ms``, ``min_gain_margin``) is held at whole-sample
#: delay shifts at most this far apart, from the design's up to the goal, and at gain
#: factors at most this ratio apart: a spillover mode's damping turns with the loop's
#: phase (72° per 20 ms at 10 Hz), so its least value may lie between the design and the goal.
MARGIN_DELAY_STEP_S = 0.004
MARGIN_GAIN_STEP = 1.15


def margin_corners(spec: TuningSpec) -> list[tuple[int, float]]:
    """The loop shifts (k samples more delay, gain × γ) at which a margin goal holds every
    mode above its floor: up to the goal's delay (rounded up to whole samples) and gain,
    in steps of :data:`MARGIN_DELAY_STEP_S` and :data:`MARGIN_GAIN_STEP`; a corner of the
    declared box is left out (the box holds its floors there, and the objective too)."""
    out = []
    if spec.min_delay_margin_s > 0:
        k = math.ceil(spec.min_delay_margin_s / spec.sample_time_s - 1e-9)
        n = max(1, math.ceil(k * spec.sample_time_s / MARGIN_DELAY_STEP_S - 1e-9))
        out += [(kk, 1.0) for kk in sorted({int(round(k * (i + 1) / n)) for i in range(n)}) if kk > 0]
    if spec.min_gain_margin > 1:
        n = max(1, math.ceil(math.log(spec.min_gain_margin) / math.log(MARGIN_GAIN_STEP) - 1e-9))
        out += [(0, float(spec.min_gain_margin ** ((i + 1) / n))) for i in range(n)]
    box = set(uncertainty_corners(spec))
    return [c for c in out if c not in box]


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


def _margins(P: DesignSet, ev, bank, target: float, tolerance: float, floor_slack: float = FLOOR_SLACK) -> np.ndarray:
    """Per row, what is left of the guarantees beyond what is tolerated (negative: add the
    row): ζ₁ may fall ``tolerance`` below the design's worst case, a floor only by
    :data:`FLOOR_SLACK`. The final checks test every corner of every design row and every
    vertex against the floors to that slack: a floor breached within the adversarial
    tolerance left set-up A's design VIOLATED there by 0.016 and 0.031 pp. ``floor_slack``
    = ``tolerance`` is the old rule (:func:`variant_violations` at the nominal loop)."""
    m1 = P.objective_values(ev, bank) - target + tolerance
    mo = P.floor_margins(ev, bank) + floor_slack
    return np.where(ev.converged.all(axis=1), np.minimum(m1, mo), -np.inf)


def corner_violations(P: DesignSet, params: ControllerParams, target: float, box, tolerance: float,
                      rows=None, floor_only: bool = False):
    """(rows, corners) of the design set's base rows (or ``rows``) whose loop at a corner of
    the box breaks a guarantee by more than ``tolerance``, the worst first (at most
    :data:`MAX_CORNER_ROWS_PER_ROUND`), leaving out those already in the set. With
    ``floor_only`` (a margin goal's corners) the floors alone are guarantees there."""
    pl = P.plants
    nom = pl.base_rows if rows is None else np.asarray(rows, int)
    rows = np.repeat(nom, len(box))
    cs = np.tile(np.asarray(box, float), (len(nom), 1))
    bank = pl.bank.at_corners(rows, cs[:, 0].astype(int), cs[:, 1], np.full(len(rows), floor_only))
    # from the design's poles on the nominal rows: a corner moves them little, and a row
    # whose jump is refused is continued from g = 0 (evaluate_near)
    nominal = P.evaluation(params)
    z_near = np.where(nominal.converged[rows], nominal.z[rows], np.nan)
    m = _margins(P, evaluate_near(bank, params, z_near), bank, target, tolerance)
    v = pl.variant_of
    have = {(pl.scenarios[i].masses_kg, pl.scenarios[i].positions_m, tuple(pl.corner_of[i]), v[i])
            for i in range(len(pl.scenarios))}
    out_r, out_c = [], []
    for j in np.argsort(m):
        if m[j] >= 0 or len(out_r) >= MAX_CORNER_ROWS_PER_ROUND:
            break
        sc = pl.scenarios[rows[j]]
        if (sc.masses_kg, sc.positions_m, (cs[j, 0], cs[j, 1]), v[rows[j]]) in have:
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


class VariantPool:
    """Plants of scenarios at plant variants, each built once and kept across rounds:
    ``build(scenarios, variants)`` gives a :class:`~ribbonopt.control.plant.bank.ScenarioPlants`."""

    def __init__(self, build):
        self._build, self._rows = build, {}

    def get(self, pairs):
        """The plants of (scenario, variant) ``pairs``, in order (the new ones built at once)."""
        new = [(sc, v) for sc, v in dict.fromkeys((sc, v) for sc, v in pairs) if _key(sc, v) not in self._rows]
        if new:
            built = self._build([sc for sc, _ in new], [v for _, v in new])
            for j, (sc, v) in enumerate(new):
                self._rows[_key(sc, v)] = built.subset([j])
        return ScenarioPlants.join_all([self._rows[_key(sc, v)] for sc, v in pairs])

    def build_apart(self, pairs):
        """(the pairs of ``pairs`` not built yet, their plants), built but not kept: for a
        child process (:class:`~ribbonopt.threads.Forked`), whose pool is a copy; the
        parent keeps them with :meth:`adopt`. (None, None) when every pair is built."""
        new = [(sc, v) for sc, v in dict.fromkeys((sc, v) for sc, v in pairs) if _key(sc, v) not in self._rows]
        if not new:
            return None, None
        return new, self._build([sc for sc, _ in new], [v for _, v in new])

    def adopt(self, pairs, built) -> None:
        """Keep ``built`` (:meth:`build_apart`'s plants of ``pairs``, row j of pair j); a
        pair built meanwhile here keeps its own (the same plant)."""
        if pairs is None:
            return
        for j, (sc, v) in enumerate(pairs):
            self._rows.setdefault(_key(sc, v), built.subset([j]))

    @property
    def built(self) -> int:
        """How many (scenario, variant) plants the pool has built so far."""
        return len(self._rows)


def _key(sc, v):
    return sc.masses_kg, sc.positions_m, v


def variant_violations(P: DesignSet, params: ControllerParams, target: float, variants, tolerance: float,
                       pool: VariantPool, box=()):
    """Plants (base rows, at variants of the plant) that break a guarantee by more than
    ``tolerance`` at the nominal loop or at a corner of the loop ``box``, the worst first
    (at most :data:`MAX_CORNER_ROWS_PER_ROUND`), or None.

    Tried: the empty deck and the :data:`VARIANT_SCENARIOS_PER_ROUND` nominal design
    scenarios with the least margin at ``params``, each at every variant not yet in the
    set, and each of those at every corner of ``box`` (there the floors to
    :data:`FLOOR_SLACK`): the product check after the design
    tests that product, and a plant fine at the nominal loop but not at a corner was left
    for it to find (set-up A's Butterworth with a notch failed it by 0.014 pp so; it still does, the
    scenarios tried being too few). The
    corners of a plant added follow in later rounds (:func:`corner_violations` looks at
    every base row)."""
    pl = P.plants
    nom = pl.nominal_rows
    m = _margins(P, P.evaluation(params), pl.bank, target, tolerance, floor_slack=tolerance)
    picks = list(dict.fromkeys([int(nom[0])] + [int(i) for i in nom[np.argsort(m[nom])][:VARIANT_SCENARIOS_PER_ROUND]]))
    v = pl.variant_of
    have = {(pl.scenarios[i].masses_kg, pl.scenarios[i].positions_m, v[i]) for i in pl.base_rows}
    pairs = [(pl.scenarios[i], w) for i in picks for w in variants if _key(pl.scenarios[i], w) not in have]
    if not pairs:
        return None
    built = pool.get(pairs)
    ev = evaluate(built.bank, params)
    # at the nominal loop the old rule: held to the slack there, docs/control.md's box of
    # plants (set-up A as fitted) was steered to a design that broke the product check by
    # 0.9 pp (a 4.61 % worst case instead of 2.98 %); why is not yet understood
    mm = _margins(P, ev, built.bank, target, tolerance, floor_slack=tolerance)
    if len(box):
        n, k = len(built.scenarios), len(box)
        rows = np.repeat(np.arange(n), k)
        cs = np.tile(np.asarray(box, float), (n, 1))
        bank = built.bank.at_corners(rows, cs[:, 0].astype(int), cs[:, 1], np.zeros(len(rows), bool))
        z_near = np.where(ev.converged[rows], ev.z[rows], np.nan)
        mc = _margins(P, evaluate_near(bank, params, z_near), bank, target, tolerance)
        mm = np.minimum(mm, mc.reshape(n, k).min(axis=1))
    order = [int(j) for j in np.argsort(mm) if mm[j] < 0][:MAX_CORNER_ROWS_PER_ROUND]
    return built.subset(order) if order else None


def product_check(plants, params: ControllerParams, variants, box, floors: np.ndarray, pool: VariantPool,
                  lapack_rows: int = 12) -> dict:
    """Every nominal design scenario at every plant variant and every corner of the loop
    box, by the continuation (exact on each rebuilt plant); the ``lapack_rows`` rows with
    the least margin, and every row that breaks a floor, again by LAPACK."""
    nom = plants.nominal_rows
    built = pool.get([(plants.scenarios[i], w) for i in nom for w in variants])
    corners = [(0, 1.0)] + list(box)
    rows = np.repeat(np.arange(len(built.scenarios)), len(corners))
    cs = np.tile(np.asarray(corners, float), (len(built.scenarios), 1))
    bank = built.bank.at_corners(rows, cs[:, 0].astype(int), cs[:, 1])
    ev = evaluate(bank, params)
    live = bank.other_modes
    margin = np.where(ev.converged.all(axis=1), np.where(live, ev.zeta - floors[None, :], np.inf).min(axis=1), -np.inf)
    pick = np.unique(np.concatenate([np.argsort(margin)[:lapack_rows], np.nonzero(margin < -1e-6)[0]]))
    v = verify_design([built.sampled[i] for i in rows[pick]], params, (0,), corners=cs[pick])
    lap = np.where(bank.other_modes[pick], v.zeta - floors[None, :], np.inf).min()
    worst = int(np.argmin(ev.zeta[:, 0]))
    return {"variants": [w.to_json() for w in variants], "checks": int(len(rows)), "lapack_checks": int(len(pick)),
            "worst_zeta1": float(ev.zeta[:, 0].min()),
            "worst_row": f"{built.scenarios[rows[worst]].name}" + (
                f" @ {corner_label(int(cs[worst, 0]), float(cs[worst, 1]), plants.bank.Ts)}"
                if (cs[worst, 0], cs[worst, 1]) != (0, 1) else ""),
            "min_margin_other_modes": float(min(margin.min(), lap)), "max_spectral_radius": float(v.spectral_radius.max()),
            "max_tracking_mismatch": float(v.max_mismatch), "all_converged": bool(ev.converged.all()),
            "all_floors_hold": bool(margin.min() >= -1e-6 and lap >= -1e-6 and v.spectral_radius.max() < 1
                                    and v.max_mismatch < 1e-6 and ev.converged.all())}


def corner_box_check(plants, params: ControllerParams, box, floors: np.ndarray) -> dict:
    """Every nominal design scenario at every corner of the box, by LAPACK
    (:func:`~ribbonopt.control.checks.certify.verify_design`): do all floors hold?"""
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


def uncertainty_record(spec: TuningSpec, box, box_check: dict | None, plant_box=(), plant_check: dict | None = None) -> dict:
    """``tuning.json``'s ``uncertainty``: what was declared, the corners and the checks."""
    if not box and not plant_box:
        return {}
    out = {"extra_loop_delay_ms": [1e3 * v for v in spec.extra_loop_delay_s],
           "actuator_gain_range": list(spec.actuator_gain_range),
           "corners": [{"extra_delay_samples": k, "gain_factor": g} for k, g in box],
           "box_check": box_check}
    if plant_box:
        out.update({"prestress_range_N": None if spec.prestress_range_N is None else list(spec.prestress_range_N),
                    "bearing_stiffness_range_N_per_m": None if spec.bearing_stiffness_range_N_per_m is None
                    else list(spec.bearing_stiffness_range_N_per_m),
                    "mass_scale_range": list(spec.mass_scale_range),
                    "force_loop_time_scale": list(spec.force_loop_time_scale),
                    "sample_jitter_ms": 1e3 * spec.sample_jitter_s,
                    "plant_variants": [v.to_json() for v in plant_box], "plant_check": plant_check})
    return out
