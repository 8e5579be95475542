"""IPOPT on the design set's rows that can bind; every other row checked after.

A design set holds up to a few hundred scenario rows (pedestrian scenarios, corners of the
loop box, vertices of the box of plants), but a handful decide the design: the lowest ζ₁,
the other modes nearest their floors, the largest force demand. IPOPT's cost per
iteration grows with its constraint count (about 3 ms at 100 rows of constraints, 18 ms
at 600, in a toy NLP of four variables), and every row's poles are tracked at every
evaluation. So the NLP is posed on the rows that are near binding at its start; its answer
is scored on every row, the rows it violates are added, and IPOPT goes on from it. This
is the adversarial rounds' principle (a set that grows by what breaks the design), one
level down: the answer meets every row of the set, as the NLP over all of them would.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.loop.evaluate import Evaluation
from ribbonopt.control.tuner.nlp import NlpSolution, solve_tuning_nlp
from ribbonopt.control.loop.structure import ControllerParams

__all__ = ["binding_rows", "solve_on_binding_rows", "OBJECTIVE_BAND", "OBJECTIVE_BAND_MIN", "FLOOR_BAND", "MAX_PASSES"]

#: A row is posed when its objective is within this fraction of the worst row's (or within
#: OBJECTIVE_BAND_MIN of it, whichever is more): IPOPT moves the design, and a row a little
#: above the worst at the start can be the worst at the end.
OBJECTIVE_BAND = 0.5
OBJECTIVE_BAND_MIN = 0.005
#: … or when one of its other modes is within this much damping of its floor.
FLOOR_BAND = 0.01
#: Passes with rows added before the NLP is posed on every row (never reached in the
#: tunings measured: docs/control.md).
MAX_PASSES = 4
#: A violation smaller than this is the solver's tolerance, not a violation (as in the
#: tuner's acceptance test).
SLACK = 1e-7


def binding_rows(P: DesignSet, ev: Evaluation, params: ControllerParams) -> np.ndarray:
    """The rows near binding at ``params`` (``ev`` its evaluation on the whole set):
    objective within the band of the worst, another mode within the floor band, or the
    largest force demand (and stroke); every row when a pole of ``ev`` was lost."""
    n = len(P.plants.bank)
    if not ev.converged.all():
        return np.arange(n)
    J = P.objective_values(ev)
    near = J <= J.min() + max(OBJECTIVE_BAND * abs(J.min()), OBJECTIVE_BAND_MIN)
    near |= P.floor_margins(ev) <= FLOOR_BAND
    near[int(np.argmax(P.force_ratios(params)))] = True
    if P.stroke is not None:
        near[int(np.argmax(P.stroke_ratios(params)))] = True
    return np.nonzero(near)[0]


def _violated_rows(P: DesignSet, params: ControllerParams, t: float, posed: np.ndarray) -> np.ndarray:
    """Rows not posed whose constraints ``params`` breaks, or whose objective is below the
    bound ``t`` IPOPT reached on the posed rows."""
    ev = P.evaluation(params)
    out = np.zeros(len(P.plants.bank), bool)
    if not ev.converged.all():
        out |= ~ev.converged.all(axis=1)
    else:
        out |= P.objective_values(ev) < t - SLACK
        out |= P.floor_margins(ev) < -SLACK
    out |= P.actuator_ratios(params) > 1 + SLACK
    out[posed] = False
    return np.nonzero(out)[0]


def solve_on_binding_rows(P: DesignSet, start: ControllerParams, bounds: dict, on_evaluation=None) -> NlpSolution:
    """IPOPT from ``start`` on the rows near binding, then on the rows its answer breaks,
    until it breaks none (after :data:`MAX_PASSES` passes, on every row). The iterations
    and evaluations reported are those of all passes."""
    sp = P.spec
    ev = P.evaluation(start)
    rows = binding_rows(P, ev, start)
    n = len(P.plants.bank)
    iterations = evaluations = 0
    here, poles = start, (ev.z if ev.converged.all() else None)
    for k in range(MAX_PASSES + 1):
        if k == MAX_PASSES:
            rows = np.arange(n)
        sol = solve_tuning_nlp(P.plants.bank.subset(rows), here, bounds=bounds, mode_bounds=P.floors,
                               omega1=P.omega1[rows], force_available_N=P.f_avail,
                               design_acc=sp.design_acceleration_m_per_s2,
                               start_poles=None if poles is None else poles[rows], objective=P.objective,
                               on_evaluation=on_evaluation, stroke=P.stroke)
        iterations, evaluations = iterations + sol.iterations, evaluations + sol.evaluations
        if len(rows) == n:
            break
        more = _violated_rows(P, sol.params, sol.t, rows)
        if more.size == 0:
            break
        rows = np.union1d(rows, more)
        # go on from the answer when its poles are all there, else from the start again
        ev_sol = P.evaluation(sol.params)
        if ev_sol.converged.all():
            here, poles = sol.params, ev_sol.z
    return replace(sol, iterations=iterations, evaluations=evaluations)
