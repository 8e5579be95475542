"""What the tuning checks after its design, beyond the design set: the held-out
scenarios, the closing scan of the scenario space, the searches inside the box of
plants, and the jitter margin (each a record in ``tuning.json``)."""

from __future__ import annotations

import numpy as np

from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.checks.certify import verify_design
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.checks.jitter import jitter_margin
from ribbonopt.control.checks.plant_box import interior_search
from ribbonopt.control.plant.scenarios import ScenarioSpace, densest_groups, random_groups, random_scenarios
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.problem.schema import PedestrianScenario, Problem, TuningSpec
from ribbonopt.threads import thread_map

__all__ = ["heldout_scenarios", "evidence_scenarios", "evidence_plants", "evidence_scan", "interior_record", "jitter_record", "EVIDENCE_STEP_M"]


def interior_record(plants, params: ControllerParams, vertices, spec: TuningSpec, bridge, floors, pool) -> dict:
    """The compass searches into the box of plants from the worst vertices, for ζ₁ and
    for the other modes' floors (:func:`~ribbonopt.control.checks.plant_box.interior_search`)."""
    out = {}
    for what in ("zeta1", "margin"):
        found = interior_search(plants, params, vertices, spec, bridge, floors, pool, objective=what)
        if found is not None:
            out[what] = found.to_json()
    return out


def jitter_record(nom, params: ControllerParams, spec: TuningSpec) -> dict:
    """The jitter margin of every nominal design scenario; ``tuning.json``'s ``jitter_margin``."""
    # one scenario per core: the grid's complex powers (numpy, GIL released) are most of it
    ms = thread_map(lambda sp: jitter_margin(sp, params, n=6000), nom.sampled)
    i = int(np.argmin([m.samples for m in ms]))
    out = ms[i].to_json()
    out.update({"scenario": nom.scenarios[i].name, "scenarios": len(ms),
                "declared_jitter_ms": 1e3 * spec.sample_jitter_s,
                # sub-sample jitter varying in time scales the one-sample perturbation (control/checks/jitter.py)
                "declared_jitter_covered": bool(spec.sample_jitter_s == 0 or ms[i].samples >= 1)})
    return out


def heldout_scenarios(space: ScenarioSpace, count: int, seed: int) -> list[PedestrianScenario]:
    """Half individuals at random places, half clustered groups, from the declared space."""
    return random_scenarios(space, count - count // 2, seed=seed + 1000) + random_groups(space, count // 2, seed + 2000)


#: The closing scan: the densest group of every admissible head-count slid along the
#: deck in steps of this length (m); its worst case bounds what the search missed.
EVIDENCE_STEP_M = 0.5


def evidence_scenarios(space: ScenarioSpace) -> list[PedestrianScenario]:
    """The closing scan's scenarios (:func:`evidence_scan`): every admissible head-count,
    packed as densely as declared, at the heaviest mass, every EVIDENCE_STEP_M."""
    n = space.max_count_admissible
    if n == 0:
        return []
    L = space.deck_length_m
    centres = np.linspace(0, L, int(np.ceil(L / EVIDENCE_STEP_M)) + 1)
    return densest_groups(space, range(1, n + 1), centres, space.mass_range_kg[1])


def evidence_plants(problem: Problem, space: ScenarioSpace, loop, chain, dirs):
    """The plants of :func:`evidence_scenarios` (None for the empty deck alone): they do
    not depend on the design, so the tuner builds them beside its optimisation."""
    scs = evidence_scenarios(space)
    if not scs:
        return None
    return build_plants(problem, scs, loop, problem.tuning.sample_time_s, chain=chain, directions=dirs)


def evidence_scan(problem: Problem, space: ScenarioSpace, params: ControllerParams, loop, chain, dirs,
                  plants=None) -> dict:
    """ζ₁ of the design over a structured scan of the declared space (every head-count,
    packed as densely as declared, at the heaviest mass, every EVIDENCE_STEP_M);
    ``plants``: those of :func:`evidence_plants`, when already built."""
    n = space.max_count_admissible
    if n == 0:
        return {"method": "none: the scenario space holds the empty deck only", "count": 0}
    pl = plants if plants is not None else evidence_plants(problem, space, loop, chain, dirs)
    scs = pl.scenarios
    ev = evaluate(pl.bank, params)
    z1 = np.array(ev.zeta[:, 0], float)
    lost = np.nonzero(~ev.converged[:, 0])[0]
    if lost.size:
        z1[lost] = lapack_mode1_zeta([pl.sampled[k] for k in lost], params)
    i = int(np.argmin(z1))
    return {"method": f"densest group of every head-count 1..{n} at {space.mass_range_kg[1]:g} kg, "
                      f"centres every {EVIDENCE_STEP_M:g} m", "count": len(scs),
            "worst_zeta1": float(z1[i]), "worst_scenario": {"name": scs[i].name, "masses_kg": list(scs[i].masses_kg),
                                                              "positions_m": list(scs[i].positions_m)}}


def lapack_mode1_zeta(plants, params: ControllerParams) -> np.ndarray:
    """ζ₁ of each plant's loop from its eigenvalues (LAPACK, :func:`verify_design`: the
    eigenvalue nearest the tracked mode-1 pole), for scenarios whose mode-1 continuation
    gave up (it stops rather than risk a jump to another root); −inf where the loop is
    unstable, so that the scan's worst case is then a violation, never a number."""
    chk = verify_design(list(plants), params, (0,))
    return np.where(chk.spectral_radius < 1, chk.zeta[:, 0], -np.inf)
