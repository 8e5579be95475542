"""The trade-off between mode 1 and mode 2: a front of worst-case ζ₁ against
worst-case ζ₂ by ε-constraints.

Every other target mode keeps the worst-case damping the tuned design gives it, and
every other mode its floor, so the tuned design lies on or under the front. The ends:
the design that maximises ζ₁ (ζ₂ only kept stable) and the one that maximises ζ₂ (ζ₁
only kept stable). Between them, for each ε on an even grid of ζ₂, the design that
maximises ζ₁ with ζ₂ ≥ ε in every scenario, solved from its neighbour on either side
(the better kept). So each point is a solved design, not an interpolation, and what mode 2's
damping costs mode 1 can be read off the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.control.multimode.design import MultiDesignSet
from ribbonopt.control.multimode.nlp import solve_joint
from ribbonopt.control.multimode.structure import MultiModeController

__all__ = ["ParetoFront", "ParetoPoint", "pareto_front", "EPSILON_TOLERANCE"]

#: how far below its ε a point's ζ₂ may end and still count (SLSQP stops within its
#: tolerance of a constraint, not on it): 0.005 pp; the table prints the ζ₂ reached
EPSILON_TOLERANCE = 5e-5


@dataclass(frozen=True)
class ParetoPoint:
    """One solved design of the front: its ε on worst ζ₂ (None at an end), the worst ζ₁ and ζ₂ it
    reaches, whether it keeps its constraints and its ε (to EPSILON_TOLERANCE), and its controller."""

    epsilon_zeta2: float | None  # the ε-constraint on worst ζ₂ (None: an end)
    zeta1: float  # worst-case ζ₁ of the design
    zeta2: float
    feasible: bool
    controller: MultiModeController

    def to_json(self) -> dict:
        """The point as an entry of the multimode tuning file's ``pareto.points``."""
        return {"epsilon_zeta2": self.epsilon_zeta2, "worst_zeta1": self.zeta1, "worst_zeta2": self.zeta2,
                "feasible": self.feasible, "controller": self.controller.to_json()}


@dataclass(frozen=True)
class ParetoFront:
    """The ζ₁–ζ₂ front by increasing ζ₂, with the tuned design's (ζ₁, ζ₂) to compare."""

    points: tuple[ParetoPoint, ...]  # by increasing ζ₂
    design: tuple[float, float]  # (ζ₁, ζ₂) of the tuned design

    def to_json(self) -> dict:
        """The front as the multimode tuning file's ``pareto`` table."""
        return {"points": [p.to_json() for p in self.points], "design": {"worst_zeta1": self.design[0],
                                                                          "worst_zeta2": self.design[1]}}


def _worst(P: MultiDesignSet, ctrl) -> tuple[float, float, bool]:
    sc = P.score(ctrl)
    z = sc.evaluation.zeta
    return float(z[:, 0].min()), float(z[:, 1].min()), sc.feasible


def pareto_front(P: MultiDesignSet, design: MultiModeController, bounds, n: int, *,
                 shared_delay: bool = False, target_floor: float = 0.0) -> ParetoFront:
    """``n`` points (ends included) between modes 1 and 2, which must be target modes, and
    one more at the tuned design's ζ₂ when it lies between the ends and off the grid;
    ``target_floor`` is what the mode that is not maximised keeps at the ends."""
    t = list(P.targets)
    i1, i2 = t.index(0), t.index(1)
    held = P.score(design).evaluation.zeta.min(axis=0)
    others = {m: float(held[m]) for m in t if m not in (0, 1)}

    def solve(start, w, floor1, floor2):
        extra = dict(others)
        extra[0], extra[1] = floor1, floor2
        return solve_joint(P, start, bounds, shared_delay=shared_delay, extra_floors=extra,
                           objective_weights=w).controller

    w1 = np.zeros(len(t))
    w1[i1] = 1.0
    w2 = np.zeros(len(t))
    w2[i2] = 1.0
    tf = target_floor
    a = solve(design, w1, tf, tf)
    b = solve(design, w2, tf, tf)
    za, zb = _worst(P, a), _worst(P, b)

    def point(start, eps):
        c = solve(start, w1, tf, float(eps))
        zc = _worst(P, c)
        # admissible: the design's own constraints, and the ε-constraint to what a table shows
        return ParetoPoint(float(eps), zc[0], zc[1], bool(zc[2] and zc[1] >= eps - EPSILON_TOLERANCE), c)

    def better(p, q):
        return q if (q.feasible, q.zeta1) > (p.feasible, p.zeta1) else p

    # the tuned design's own ζ₂ among the ε, solved from the design too: the front then
    # passes on or above it (between grid points the drawn line is only a chord)
    d = _worst(P, design)
    grid = np.linspace(za[1], zb[1], n)[1:-1]
    if za[1] < d[1] < zb[1] and (grid.size == 0 or np.abs(grid - d[1]).min() > EPSILON_TOLERANCE):
        grid = np.sort(np.r_[grid, d[1]])
    # from the ζ₂ end down, each admissible point keeps the next, smaller ε, so every
    # solve starts feasible (only upwards from the ζ₁ end, each start broke its new ε and
    # SLSQP left two of set-up B's five inner points inadmissible); then upwards from the
    # ζ₁ end, keeping per ε the better of the two (SLSQP's optima are local)
    down, prev = [], b
    for eps in grid[::-1]:
        down.append(point(prev, eps))
        prev = down[-1].controller if down[-1].feasible else prev
    inner, prev = [], a
    for eps, dn in zip(grid, down[::-1]):
        best = better(dn, point(prev, eps))
        if eps == d[1]:
            best = better(best, point(design, eps))
        inner.append(best)
        prev = inner[-1].controller if inner[-1].feasible else prev
    points = [ParetoPoint(None, *za, a), *inner, ParetoPoint(None, *zb, b)]
    return ParetoFront(tuple(points), (d[0], d[1]))
