"""Inside the declared box of plants: does any plant between the vertices do worse than
the worst vertex? A compass search from the worst vertices into the box answers it for
the final design (issue 21 point 2).

Each point of the box is a rebuilt plant: the model at its prestress, bearing stiffness
and mass, the force loop at its speed, the timing at its offset. A derivative of a
closed-loop pole with respect to those would run through the sag's Newton iteration and
the modal decomposition; the search needs only the poles, which the continuation gives
exactly on each rebuilt plant, so it is derivative-free: it polls ± a step along each
declared dimension, moves to the best poll that is worse for the design, and halves the
step when none is. Every plant it builds is kept in the pool the tuner shares.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.plant.variants import PlantVariant, declared_ranges
from ribbonopt.control.loop.structure import ControllerParams

__all__ = ["InteriorSearch", "interior_search", "interior_violations", "REFINE_STEP", "REFINE_MIN_STEP"]

#: first step, and the step below which the search stops, as fractions of each range
REFINE_STEP = 0.25
REFINE_MIN_STEP = 1 / 16
ROUND_MIN_STEP = 1 / 8


@dataclass(frozen=True)
class InteriorSearch:
    """What the compass search inside the box of plants found (:func:`interior_search`): where it
    started and ended, ζ₁ and the least floor margin there, and what it cost."""

    start: str  # the worst vertex row the search began from
    found: str  # the worst plant it reached
    worst_zeta1: float  # ζ₁ there
    worst_margin: float  # least margin of the other modes to their floors there
    evaluations: int  # plants evaluated (each a rebuilt plant)
    polls: int
    starts: int  # searches, each from one of the worst vertex rows (distinct scenarios)
    row: tuple = field(default=(), repr=False, compare=False)  # (scenario, variant) of the plant found

    def to_json(self) -> dict:
        """The search as one entry (``zeta1`` or ``margin``) of ``tuning.json``'s ``interior_search``."""
        return {"start": self.start, "found": self.found, "worst_zeta1": self.worst_zeta1,
                "worst_margin_other_modes": self.worst_margin, "evaluations": self.evaluations, "polls": self.polls,
                "starts": self.starts}


def _variant(ranges: dict, u: np.ndarray) -> PlantVariant:
    return PlantVariant(**{k: float(lo + ui * (hi - lo)) for (k, (lo, hi)), ui in zip(ranges.items(), u)})


def _coords(ranges: dict, v: PlantVariant) -> np.ndarray:
    out = []
    for k, (lo, hi) in ranges.items():
        x = getattr(v, k)
        out.append(0.5 if x is None or hi == lo else (x - lo) / (hi - lo))
    return np.clip(np.array(out, float), 0.0, 1.0)


def interior_search(plants, params: ControllerParams, vertices, spec, bridge, floors: np.ndarray, pool,
                    objective: str = "zeta1", max_polls: int = 8) -> InteriorSearch | None:
    """From the three nominal design scenarios at a vertex of the box (``vertices``, as
    the product check built them: the pool has them) where ``objective`` ("zeta1": the
    design's ζ₁; "margin": the other modes' margin to their floors) is least, compass
    searches over the declared box for a plant that makes it smaller; the worst plant
    reached. None when no plant uncertainty is declared."""
    return _search(plants, params, vertices, spec, bridge, floors, pool, objective, max_polls)


def _search(plants, params, vertices, spec, bridge, floors, pool, objective, max_polls: int = 8,
            starts: int = 3, in_set: bool = False, min_step: float = REFINE_MIN_STEP) -> InteriorSearch | None:
    """Compass searches from the ``starts`` worst rows (distinct scenarios) among the
    nominal design scenarios at the vertices (``in_set``: among the vertex rows the
    design set already holds, which costs no new plant); the worst plant reached."""
    ranges = declared_ranges(spec, bridge)
    if not ranges or not vertices:
        return None
    if in_set:
        vset = set(vertices)
        pairs = [(sc, v) for sc, v in zip(plants.scenarios, plants.variant_of) if v in vset]
    else:
        pairs = [(plants.scenarios[i], w) for i in plants.nominal_rows for w in vertices]
    if not pairs:
        return None

    def score(pl):
        ev = evaluate(pl.bank, params)
        m = np.where(pl.bank.other_modes, ev.zeta - floors[None, :], np.inf).min(axis=1)
        ok = ev.converged.all(axis=1)
        z1 = np.where(ok, ev.zeta[:, 0], -np.inf)
        return z1, np.where(ok, m, -np.inf)

    z1, m = score(pool.get(pairs))
    f = z1 if objective == "zeta1" else m
    picks, seen = [], set()
    for k in np.argsort(f):
        if pairs[k][0].name not in seen:
            seen.add(pairs[k][0].name)
            picks.append(int(k))
        if len(picks) == starts:
            break
    best_run, evals, polls = None, 0, 0
    for k in picks:
        sc, v0 = pairs[k]
        u, best = _coords(ranges, v0), float(f[k])
        best_z1, best_m, step, here = float(z1[k]), float(m[k]), REFINE_STEP, v0
        n_polls = 0
        while step >= min_step and n_polls < max_polls:
            cand = []
            for d in range(len(u)):
                for sgn in (-1.0, 1.0):
                    w = u.copy()
                    w[d] = np.clip(w[d] + sgn * step, 0.0, 1.0)
                    if not np.allclose(w, u):
                        cand.append(w)
            if not cand:
                break
            vs = [_variant(ranges, w) for w in cand]
            cz, cm = score(pool.get([(sc, v) for v in vs]))
            cf = cz if objective == "zeta1" else cm
            evals += len(vs)
            n_polls += 1
            j = int(np.argmin(cf))
            if cf[j] < best - 1e-12:
                u, best, best_z1, best_m, here = cand[j], float(cf[j]), float(cz[j]), float(cm[j]), vs[j]
            else:
                step /= 2
        polls += n_polls
        if best_run is None or best < best_run[0]:
            best_run = (best, sc, v0, here, best_z1, best_m)
    _, sc, v0, here, best_z1, best_m = best_run
    return InteriorSearch(f"{sc.name} @ {v0.label() or 'model'}", f"{sc.name} @ {here.label() or 'model'}",
                          best_z1, best_m, evals, polls, len(picks), (sc, here))


def interior_violations(plants, params: ControllerParams, vertices, spec, bridge, floors: np.ndarray, pool):
    """For an adversarial round: the plant inside the box the floors' search reaches
    where the design breaks a floor (by more than 1e-6, as the final check counts it);
    None when it reaches none. The ζ₁ search runs at the end only: on every box tried it
    never left its vertex, and a round's search costs a plant per poll candidate. The
    round's search stops at a step of 1/8 of each range (the final one at 1/16)."""
    s = _search(plants, params, vertices, spec, bridge, floors, pool, "margin", in_set=True,
                min_step=ROUND_MIN_STEP)
    if s is None or s.worst_margin >= -1e-6 or s.row[1] in vertices:  # a vertex is the product check's
        return None
    return pool.get([s.row])
