"""The single loop's adversarial rounds (phase 4 of control/tuner/tuning.py): search the
scenario space and the declared boxes for what breaks the design most, grow the design
set by it (a new :class:`DesignSet`, the old one unchanged) and solve again, until
nothing breaks it by more than the tolerance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt import interrupt
from ribbonopt.control.checks.plant_box import interior_violations
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.plant.bank import at_corners, extend_plants
from ribbonopt.control.plant.uncertainty import corner_violations, variant_violations
from ribbonopt.control.tuner.adversary import adversary, screening_pool
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.tuner.floors import design_floors
from ribbonopt.control.tuner.setting import Solved, TuningSetting
from ribbonopt.control.tuner.starts import distinct_starts, scan_scenarios, scan_starts, solve_from_starts
from ribbonopt.problem.schema import PedestrianScenario
from ribbonopt.threads import Forked

__all__ = ["rounds_pool", "Rounds", "adversarial_rounds"]

#: A repair that keeps less than this fraction of the previous round's worst case is
#: checked against fresh starts: a new scenario rarely costs more than a tenth of it.
REPAIR_KEEPS = 0.9

#: The fresh scan after a round adds the round's rows that break the design most, this many.
FRESH_SCAN_NEW_ROWS = 2
#: … and re-ranks this many of its best on every scenario.
FRESH_SCAN_RERANK = 12


@dataclass(frozen=True)
class Rounds:
    """The adversarial rounds' outcome: the grown design set, its design, how many rounds
    changed the set and the scenarios they added."""

    design_set: DesignSet
    solved: Solved
    rounds: int
    added: tuple[PedestrianScenario, ...]


def rounds_pool(s: TuningSetting, P: DesignSet):
    """The adversary's screening pool of the rounds on ``P`` (seeded; it does not depend on
    the design, so the tuner builds it beside its first solves)."""
    return screening_pool(P, s.problem, s.chain, np.random.default_rng(s.spec.seed + 7), s.loop)


def adversarial_rounds(s: TuningSetting, P: DesignSet, solved: Solved, first_starts: tuple, say,
                       screening=None) -> Rounds:
    """Each round searches the scenario space (and the declared boxes) for what breaks the
    design most, adds it to the design set and solves again, until nothing does;
    ``screening``: a job whose ``result()`` is :func:`rounds_pool` of ``P``, when started."""
    sp = s.spec
    rounds, added, pool = 0, (), None
    for rounds in range(1, sp.adversarial_rounds + 1):
        interrupt.check()
        say(f"adversarial search (round {rounds})")
        pool = pool or (screening.result() if screening is not None else rounds_pool(s, P))
        found = _violations(s, P, solved, pool)
        if found is None:
            rounds -= 1
            break
        P, more, new_rows = _grown(s, P, *found)
        added += more
        solved = _resolve(s, P, solved, first_starts, new_rows, say)
    return Rounds(P, solved, rounds, added)


def _violations(s: TuningSetting, P: DesignSet, solved: Solved, pool):
    """(scenarios, loop-box rows and their corners, plant rows) that break ``solved`` by more
    than the tolerance; None when nothing does."""
    sp, best, best_z = s.spec, solved.params, solved.objective
    # the adversary's search (it reads the set, it writes nothing) in a child beside the
    # boxes' searches below
    job = Forked(adversary, P, s.problem, s.chain, best, best_z, pool, s.loop)
    try:
        found = _box_violations(s, P, best, best_z)
        worst = job.result()
    finally:
        job.cancel()
    bad = [x for m, x in worst if m < -sp.adversarial_tolerance]
    bad_rows, bad_corners, m_rows, m_corners, bad_plants = found
    if not bad and not bad_rows and bad_plants is None and not m_rows:
        return None
    return bad, bad_rows, bad_corners, bad_plants, m_rows, m_corners


def _box_violations(s: TuningSetting, P: DesignSet, best, best_z: float):
    """(loop-box rows and their corners, the margin goal's rows and shifts, plant rows) that
    break the design by more than the tolerance (:func:`_violations`)."""
    sp = s.spec
    bad_rows, bad_corners = corner_violations(P, best, best_z, s.box, sp.adversarial_tolerance) if s.box else ([], [])
    # the margin goal's shifts: floors only, on the model's own design scenarios
    m_rows, m_corners = corner_violations(P, best, best_z, s.margin_box, sp.adversarial_tolerance,
                                          rows=P.plants.nominal_rows, floor_only=True) if s.margin_box else ([], [])
    bad_plants = variant_violations(P, best, best_z, s.plant_box, sp.adversarial_tolerance,
                                    s.plant_pool, s.box) if s.plant_box else None
    # and between the vertices: the plants the compass searches reach (plant_refine.py),
    # once the vertices hold (a round that adds vertices re-solves anyway, and the
    # search from their least-margin rows is only meaningful for a design they accept)
    inside = interior_violations(P.plants, best, s.plant_box, sp, s.problem.bridge, P.floors,
                                 s.plant_pool) if s.plant_box and bad_plants is None else None
    if inside is not None:
        bad_plants = inside if bad_plants is None else bad_plants.join(inside)
    return bad_rows, bad_corners, m_rows, m_corners, bad_plants


def _grown(s: TuningSetting, P: DesignSet, bad, bad_rows, bad_corners, bad_plants, m_rows=(), m_corners=()):
    """(the design set with a round's violations appended, the scenarios added, the count
    of new rows)."""
    plants, added = P.plants, ()
    if bad_rows or m_rows:
        more = at_corners(plants, list(bad_rows) + list(m_rows), list(bad_corners) + list(m_corners),
                          floor_only=[False] * len(bad_rows) + [True] * len(m_rows))
        added += tuple(more.scenarios)
        plants = plants.join(more)
        bad_rows = list(bad_rows) + list(m_rows)
    if bad_plants is not None:
        added += tuple(bad_plants.scenarios)
        plants = plants.join(bad_plants)
        bad_rows = bad_rows + list(bad_plants.scenarios)  # counted among the new rows
    added += tuple(bad)
    if bad:
        plants = extend_plants(plants, s.problem, bad, s.loop, s.spec.sample_time_s, chain=s.chain,
                               directions=s.directions)
    return P.grown(plants, design_floors(s.spec, plants.open_loop_zeta)), added, len(bad) + len(bad_rows)


def _resolve(s: TuningSetting, P: DesignSet, solved: Solved, first_starts: tuple, new_rows: int, say) -> Solved:
    """The design re-solved on the grown set from the last one; from fresh starts as well
    when that repair fails or loses too much."""
    say("optimise")
    best, best_z = solved.params, solved.objective
    best2, z2, more = solve_from_starts(P, [best], say)
    sols = solved.solutions + tuple(more)
    repaired = best2 is not None and more[0].success
    if not repaired or z2 < REPAIR_KEEPS * best_z:
        # the old design was not repaired on the larger set (IPOPT from an infeasible
        # start can wander to a poor corner of the plane: set-up B once went from
        # 7.07 % to 2.76 % so): start afresh on it, and from the first round's starts
        n = len(P.plants.scenarios)
        fresh = scan_starts(P, scan_scenarios(P.plants, _worst_new_rows(P, best, best_z, n - new_rows)),
                        s.variants, n_best=2, rerank=FRESH_SCAN_RERANK)
        again = fresh + [q for q in first_starts if all(distinct_starts(q, f) for f in fresh)]
        if repaired:
            # repaired, but the worst case fell by more than a tenth (a box's corners do
            # that by right): a second opinion from the start that scores best on the
            # larger set, which is where the best fresh solve began on every box and
            # set-up tried (docs/control.md)
            again = [max(again, key=lambda q: P.score(q)[0])]
        b3, z3, more = solve_from_starts(P, again, say)
        sols += tuple(more)
        if b3 is not None and (best2 is None or z3 > z2):
            best2, z2 = b3, z3
    if best2 is not None:
        return Solved(best2, z2, sols)
    return Solved(best, best_z, sols)


def _worst_new_rows(P: DesignSet, design: ControllerParams, target: float, first_new: int) -> np.ndarray:
    """Of the rows from ``first_new`` on (a round's additions), the :data:`FRESH_SCAN_NEW_ROWS`
    that ``design`` breaks most (objective below ``target`` or another mode below its floor):
    the fresh scan's extra scenarios. The scan's cost grows faster than its row count, and
    the re-ranking on every scenario judges what the scan found."""
    ev = P.evaluation(design)
    new = np.arange(first_new, len(P.plants.bank))
    margin = np.minimum(P.objective_values(ev)[new] - target, P.floor_margins(ev)[new])
    margin = np.where(ev.converged[new].all(axis=1), margin, -np.inf)
    return new[np.argsort(margin, kind="stable")[:FRESH_SCAN_NEW_ROWS]]
