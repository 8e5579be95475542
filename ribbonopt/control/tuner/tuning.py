"""The tuning stage: one :func:`tune`, two strategies (:data:`STRATEGIES`).

The single loop (one channel, this module) and the joint tuner of several target modes
(:mod:`ribbonopt.control.multimode.tuning`) sit behind one :func:`tune`;
:func:`tuning_strategy` picks one from the problem and refuses a ``[tuning] objective``
it does not honour. The single loop's phases, each a function below:

1. the design set (:func:`_initial_design_set`): problem scenarios + corners + seeded
   random, their sampled plants with the actuator's equivalent force loop;
2. starts (:func:`~ribbonopt.control.tuner.starts.scan_starts`): a coarse scan on the corner scenarios (both signs, both
   variants when ``variant = "auto"``);
3. solve (:func:`~ribbonopt.control.tuner.starts.solve_from_starts`): IPOPT from the best starts on the whole set
   (:mod:`ribbonopt.control.tuner.nlp`);
4. adversarial rounds (:mod:`ribbonopt.control.tuner.rounds`, :mod:`ribbonopt.control.tuner.adversary`):
   search the scenario space for the scenario that violates the design most; a grown
   design set (a new :class:`DesignSet`, the old one unchanged) and a re-solve, until none
   is worse than the tolerance;
5. final checks (:func:`_final_checks`, :mod:`ribbonopt.control.checks.certify`): exact closed
   loop with full eigenvalues on design and held-out scenarios, the declared boxes,
   absolute stability under saturation, the closing scan and the margins;
6. the result (:func:`_result`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from ribbonopt import interrupt
from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.plant.bank import at_corners, build_plants
from ribbonopt.control.loop.directions import LoopDirections, loop_directions
from ribbonopt.control.checks.certify import circle_certificate, verify_design
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.checks.classical_margins import loop_margins
from ribbonopt.control.checks.margins import design_margins
from ribbonopt.control.tuner.floors import available_force_along, available_force_N, design_floors, mode_floors
from ribbonopt.control.tuner.stroke import stroke_demand
from ribbonopt.control.checks.final import (evidence_plants, evidence_scan, heldout_scenarios, interior_record,
                                            jitter_record)
from ribbonopt.control.tuner.judgement import check_useful, feasible, infeasible_reason, nominal_score
from ribbonopt.control.tuner.objectives import OBJECTIVES
from ribbonopt.control.tuner.result import TuningResult
from ribbonopt.control.plant.variants import plant_variants, random_variants
from ribbonopt.control.checks.margin_goal import margin_goal_record
from ribbonopt.control.plant.uncertainty import (VariantPool, corner_box_check, margin_corners,
                                                 product_check, random_corners, uncertainty_corners,
                                                 uncertainty_record as _uncertainty_record,
                                                 with_realisable_delay as _with_realisable_delay)
from ribbonopt.control.tuner.goal_messages import goal_rows, goal_text, margins_text, unmet_goal_message
from ribbonopt.control.tuner.nlp import force_amplitude_N
from ribbonopt.control.tuner.progress import stage_plan
from ribbonopt.control.tuner.structures import StructureRank, candidate_structures, search_structures
from ribbonopt.control.tuner.rounds import adversarial_rounds, rounds_pool
from ribbonopt.control.tuner.setting import Solved, TuningSetting
from ribbonopt.control.tuner.starts import scan_scenarios, scan_starts, solve_from_starts
from ribbonopt.control.plant.scenarios import design_scenarios, scenario_space
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.errors import DesignGoalError, ProblemError
from ribbonopt.model.analysis import build_chain
from ribbonopt.problem.schema import PedestrianScenario, Problem, TuningSpec
from ribbonopt.threads import Background, Forked, with_blas_limit

__all__ = ["TuningResult", "TuningStrategy", "STRATEGIES", "tuning_strategy", "tune", "mode_floors", "design_floors",
           "available_force_N"]

log = logging.getLogger(__name__)



def _index(names, name):
    if name is None:
        return 0
    return names.index(name)


def _check_bounds(spec: TuningSpec) -> None:
    for key, (lo, hi) in (("gain_bounds_Ns_per_m", spec.gain_bounds_Ns_per_m), ("delay_bounds_s", spec.delay_bounds_s),
                          ("lowpass_bounds_hz", spec.lowpass_bounds_hz)):
        if lo > hi:
            raise DesignGoalError(f"contradictory bounds: tuning.{key} = [{lo:g}, {hi:g}] has lower > upper")
    if spec.lowpass_bounds_hz[0] <= spec.highpass_hz:
        raise DesignGoalError(f"contradictory bounds: tuning.lowpass_bounds_hz starts at {spec.lowpass_bounds_hz[0]:g} Hz, "
                              f"not above highpass_hz = {spec.highpass_hz:g} Hz")


@dataclass(frozen=True)
class TuningStrategy:
    """One optimiser behind :func:`tune`: which problems it takes, the stages it announces
    and the run itself."""

    name: str
    #: what it maximises and how (for messages and docs)
    optimiser: str
    #: the ``[tuning] objective`` values it honours
    objectives: tuple[str, ...]
    #: ``plan(spec, certify=...)``: the stages it announces through ``progress``, in order
    plan: Callable[..., tuple[str, ...]]
    #: ``run(problem, loop, progress=..., certify=..., **options)``: its result
    run: Callable


# the joint strategy's module imported where it is used: it pulls in cvxpy (its LMIs), which
# cost every single-loop tune command 1.2 s of a loaded start-up (issue 39, -X importtime)
def _plan_joint(spec, *, certify: bool = True) -> tuple[str, ...]:
    from ribbonopt.control.multimode.tuning import stage_plan_multimode

    return stage_plan_multimode(spec, certify=certify)


def _run_joint(problem: Problem, loop: LoopModel, *, progress=None, certify: bool = True, **options):
    from ribbonopt.control.multimode.tuning import tune_multimode

    return tune_multimode(problem, loop, progress=progress, full_check=certify, **options)


#: The strategies by name: the single loop (one channel, IPOPT on the worst case of the
#: objective) and the joint one (a channel per target mode, SLSQP, docs/multimode.md).
STRATEGIES: dict[str, TuningStrategy] = {s.name: s for s in (
    TuningStrategy("single", "IPOPT on the worst case of the objective over the design scenarios",
                   tuple(OBJECTIVES), lambda spec, certify=True: stage_plan(spec, certify=certify),
                   lambda problem, loop, **kw: _tune_structures(problem, loop, **kw)),
    # the joint NLP's epigraph, screening, held-out check and Pareto front are in the
    # target modes' damping ratios (docs/multimode.md): the decay rate is not honoured there
    TuningStrategy("joint", "SLSQP on the worst weighted target-mode damping min_s min_j w_j ζ_j",
                   ("worst_zeta1",), _plan_joint, _run_joint),
)}


def tuning_strategy(problem: Problem) -> TuningStrategy:
    """The strategy that tunes ``problem``: the joint one with several target modes, else
    the single loop; a ``[tuning] objective`` it does not honour is refused here, before
    any work."""
    sp = problem.tuning
    strategy = STRATEGIES["joint" if sp.multimode else "single"]
    if sp.objective not in strategy.objectives:
        raise ProblemError(
            f"value {sp.objective!r}: with target_modes = {list(sp.target_modes)} the {strategy.name} tuner "
            f"runs {strategy.optimiser}; allowed: {', '.join(repr(o) for o in strategy.objectives)} (or leave "
            "objective out); tune mode 1 alone (target_modes = [1]) for another objective",
            file=problem.source_file, key="tuning.objective")
    return strategy


@with_blas_limit  # both strategies: a joint tuning called from Python is a stage too
def tune(problem: Problem, loop: LoopModel, *, progress=None, certify: bool = True, **options):
    """Tune ``problem``'s controller with its strategy (:func:`tuning_strategy`): a
    :class:`TuningResult` for the single loop, a
    :class:`~ribbonopt.control.multimode.tuning.MultiModeResult` for several target modes.

    ``progress(stage: str)`` is called as each stage starts; ``certify`` runs the checks
    after the design; ``options`` are the strategy's own (single: ``compare_nominal``;
    joint: ``pareto``, ``heldout``, ``saturation``)."""
    return tuning_strategy(problem).run(problem, loop, progress=progress, certify=certify, **options)


@dataclass(frozen=True)
class _Checks:
    """The checks after the design (:func:`_final_checks`); empty without certificates."""

    heldout: object = None
    design_check: object = None
    certificate: object = None
    margins: object = None
    box_check: dict | None = None
    plant_check: dict | None = None
    loop_margins: dict = field(default_factory=dict)
    jitter: dict = field(default_factory=dict)
    evidence: dict = field(default_factory=dict)
    ok: bool = True
    margin_goal: dict = field(default_factory=dict)


#: The structure search tunes in full the candidates whose ranking objective (their quick
#: design on the shared initial design set) is within this fraction of the best one's, at
#: most :data:`SEARCH_FINALISTS` of them: the adversarial rounds cost a structure its
#: worst case on the rows they add, and two candidates this close can swap places there.
RANK_TOLERANCE = 0.05
SEARCH_FINALISTS = 2
#: The ranking's start scan re-ranks this many of its best on every design scenario (the
#: full tuning: :data:`~ribbonopt.control.tuner.starts.SCAN_RERANK`).
RANK_RERANK = 8


def _tune_structures(problem: Problem, loop: LoopModel, *, progress=None, compare_nominal: bool = True,
                     certify: bool = True) -> TuningResult:
    """The single loop with its one structure, or the best of several (``[tuning]
    structure``, control/tuner/structures.py): every candidate ranked by its quick design,
    the finalists tuned in full, each as it would be alone."""
    cands = candidate_structures(problem)
    if len(cands) == 1:
        return _tune_single(problem, loop, progress=progress, compare_nominal=compare_nominal, certify=certify)
    say = progress or (lambda s: None)
    first = [True]

    def one(pr, tell):
        # the first finalist drives the stages; the others, tuned aside, are silent
        if tell is None:
            return _tune_single(pr, loop, progress=None, compare_nominal=compare_nominal, certify=certify)
        if first[0]:
            first[0] = False
            return _tune_single(pr, loop, progress=say, compare_nominal=compare_nominal, certify=certify)
        return _tune_single(pr, loop, progress=tell, compare_nominal=compare_nominal, certify=certify)

    say("structure ranking")
    ranks = rank_structures(problem, loop, cands, say)
    best, rows = search_structures(problem, cands, one, say=say, ranks=ranks, tolerance=RANK_TOLERANCE,
                                   finalists=SEARCH_FINALISTS, aside=True)
    return dataclasses.replace(best, structure_search=rows)


@with_blas_limit
def rank_structures(problem: Problem, loop: LoopModel, candidates, say=None) -> dict:
    """Per structure of ``candidates``, its quick design on the initial design set (built
    once, the same plants for all): the start scan (:data:`RANK_RERANK` re-ranked) and one
    IPOPT solve from the better of its best start and the previous candidate's design in
    this structure; ``{text: StructureRank}``, a candidate without a useful design giving
    its reason. No adversarial rounds and no checks: the finalists get those."""
    say = say or (lambda s: None)
    ia, isen, chain, dirs = _the_loop(problem)
    s = _setting(problem, loop, ia, isen, chain, dirs)
    P0 = _initial_design_set(s)
    rows = scan_scenarios(P0.plants, goal_rows(P0))
    sets = [replace(P0, spec=replace(s.spec, structure=(text,)), _evaluations={}) for text in candidates]

    def scan(k):  # a candidate's start scan: its design set's alone, so it may run in a child
        return scan_starts(sets[k], rows, s.variants, n_best=1, rerank=RANK_RERANK)

    out, warm, ahead = {}, None, None
    try:
        for i, text in enumerate(candidates):
            interrupt.check()
            say(f"structure ranking: {i + 1} of {len(candidates)} ({text})")
            t0 = time.perf_counter()
            P = sets[i]
            # a scan start may break a floor on the whole set: IPOPT from it is kept (set-up A's
            # Butterworth with a notch at mode 5 ranks 4.78 % so, and none without it), at the
            # price of a long walk where it finds nothing (8 s for the third-order Butterworth)
            starts = scan(i) if ahead is None else ahead.result()
            # the next candidate's scan beside this one's solve, which waits for the last design
            ahead = Forked(scan, i + 1) if i + 1 < len(candidates) else None
            warm = _rank_one(P, text, starts, warm, s, out, t0)
    finally:
        if ahead is not None:
            ahead.cancel()
    return out


def _rank_one(P: DesignSet, text: str, starts, warm, s: TuningSetting, out: dict, t0: float):
    """The ranking's IPOPT solve of one candidate (:func:`rank_structures`) into ``out``;
    the design the next candidate may start from (``warm`` when this one has none)."""
    if warm is not None:
        w = P.structure.apply(warm)
        if feasible(P, w) and (not starts or P.score(w)[0] > P.score(starts[0])[0]):
            starts = [w]
    best = solve_from_starts(P, starts)[0] if starts else None
    try:
        if best is None:
            raise DesignGoalError(infeasible_reason(P, s.variants))
        check_useful(P, best)
    except DesignGoalError as exc:
        out[text] = StructureRank(text, None, None, None, str(exc), time.perf_counter() - t0)
        return warm
    j, _, _, ev = P.score(best)
    out[text] = StructureRank(text, j, P.worst_zeta1(ev), best, None, time.perf_counter() - t0)
    return best


@with_blas_limit
def _tune_single(problem: Problem, loop: LoopModel, *, progress=None, compare_nominal: bool = True,
                 certify: bool = True) -> TuningResult:
    """The single loop's tuning, phase by phase (the module's docstring)."""
    say = progress or (lambda s: None)
    t0 = time.perf_counter()
    ia, isen, chain, dirs = _the_loop(problem)
    say("scenarios")
    s = _setting(problem, loop, ia, isen, chain, dirs)
    try:
        return _design_and_check(s, problem, loop, chain, ia, isen, t0, say, compare_nominal, certify)
    except DesignGoalError as exc:
        # a design that failed the goal's checks says so itself; a design set with no
        # design at all is where the bisection finds what can be met
        if not s.spec.margin_goal or isinstance(exc, _GoalChecksFailed) or interrupt.stopping():
            raise
        raise DesignGoalError(_margin_goal_failure(s, str(exc))) from None


def _design_and_check(s: TuningSetting, problem: Problem, loop: LoopModel, chain, ia: int, isen: int, t0: float, say,
                      compare_nominal: bool, certify: bool) -> TuningResult:
    P = _initial_design_set(s)
    # the adversary's screening pool, which the first round needs, and the checks' plants
    # that do not depend on the design, each built in a child process while this one scans
    # and optimises (all hold the GIL: a thread would not run beside it)
    screening = Forked(rounds_pool, s, P) if s.spec.adversarial_rounds else None
    prebuilt = Forked(_check_plants, s, P) if certify else None
    try:
        return _design_then_check(s, P, problem, loop, chain, ia, isen, t0, say, compare_nominal, prebuilt,
                                  screening)
    finally:
        for job in (prebuilt, screening):
            if job is not None:
                job.cancel()  # the design failed before it was wanted


def _design_then_check(s: TuningSetting, P: DesignSet, problem: Problem, loop: LoopModel, chain, ia: int, isen: int,
                       t0: float, say, compare_nominal: bool, prebuilt: Forked | None,
                       screening: Forked | None = None) -> TuningResult:
    say("scan")
    t_scan = time.perf_counter()
    starts = scan_starts(P, scan_scenarios(P.plants, goal_rows(P)), s.variants, n_best=2, say=say)
    t_scan = time.perf_counter() - t_scan
    if not starts:
        raise DesignGoalError(infeasible_reason(P, s.variants))
    nominal_design = None
    if compare_nominal:
        say("nominal comparison")
        nominal_design = _nominal_only(P, problem, loop, chain, ia, isen, s.variants)
        if nominal_design is not None:
            starts = starts + [nominal_design]
    say("optimise")
    best, best_z, sols = solve_from_starts(P, starts, say)
    if best is None:
        raise DesignGoalError(infeasible_reason(P, s.variants))
    done = adversarial_rounds(s, P, Solved(best, best_z, tuple(sols)), tuple(starts), say, screening)
    t_opt = time.perf_counter() - t0
    P, best = done.design_set, done.solved.params
    check_useful(P, best)
    nominal = None if nominal_design is None else nominal_score(P, nominal_design)
    checks = _final_checks(s, P, best, say, prebuilt.result()) if prebuilt is not None else _Checks()
    if checks.margin_goal and not checks.margin_goal["met"]:
        raise _GoalChecksFailed(unmet_goal_message(s.spec, checks.margin_goal))
    stats = {"scenarios": len(P.plants.scenarios), "adversarial_added": [x.name for x in done.added],
             "adversarial_rounds": done.rounds, "starts": len(starts),
             "ipopt": [{"status": x.status, "iterations": x.iterations, "evaluations": x.evaluations}
                       for x in done.solved.solutions],
             "time_scan_s": t_scan, "time_optimisation_s": t_opt, "time_total_s": time.perf_counter() - t0}
    return _result(s, P, best, checks, nominal_design, nominal, stats)


def _the_loop(problem: Problem):
    """(actuator index, sensor index, model chain, loop directions), the bounds checked."""
    sp = problem.tuning
    _check_bounds(sp)
    acts, sens = [a.name for a in problem.actuators], [s.name for s in problem.sensors]
    if not acts or not sens:
        raise ProblemError(f"tuning needs at least one actuator and one sensor; the problem has {len(acts)} "
                           f"actuator(s) and {len(sens)} sensor(s)", file=problem.source_file,
                           key="actuators" if not acts else "sensors")
    ia, isen = _index(acts, sp.actuator), _index(sens, sp.sensor)
    chain = build_chain(problem)
    return ia, isen, chain, loop_directions(problem, chain, ia, isen)


def _setting(problem: Problem, loop: LoopModel, ia: int, isen: int, chain, dirs: LoopDirections) -> TuningSetting:
    sp = _with_realisable_delay(problem.tuning, problem)
    plant_box = plant_variants(sp, problem.bridge)
    pool = VariantPool(lambda scs, v: build_plants(problem, scs, loop, sp.sample_time_s, chain=chain,
                                                   directions=dirs, variants=v))
    variants = ("velocity", "acceleration") if sp.variant == "auto" else (sp.variant,)
    return TuningSetting(problem, loop, sp, ia, isen, chain, dirs, scenario_space(problem), uncertainty_corners(sp),
                    plant_box, pool, variants, tuple(margin_corners(sp)))


def _initial_design_set(s: TuningSetting) -> DesignSet:
    """The problem's scenarios, the corners of the space and seeded random ones; with a box
    declared, the empty deck at its every corner and on every vertex of the plants' box."""
    sp = s.spec
    plants = s.plants(design_scenarios(s.space, tuple(s.problem.scenarios), seed=sp.seed, n_random=sp.random_scenarios))
    if s.box:
        plants = plants.join(at_corners(plants, [0] * len(s.box), s.box))
    if s.margin_box:
        plants = plants.join(at_corners(plants, [0] * len(s.margin_box), s.margin_box, floor_only=True))
    if s.plant_box:
        plants = plants.join(s.plant_pool.get([(plants.scenarios[0], v) for v in s.plant_box]))
    stroke = stroke_demand(s.problem, s.loop, s.directions, sp.design_acceleration_m_per_s2)
    return DesignSet(sp, plants, design_floors(sp, plants.open_loop_zeta), 2 * np.pi * plants.open_loop_hz[:, 0],
                     available_force_along(s.problem, s.directions, stroke_constrained=stroke is not None),
                     s.actuator, s.sensor, s.directions, stroke=stroke)


class _GoalChecksFailed(DesignGoalError):
    """The design tuned for the margin goal failed the goal's checks after it."""


#: Bisection steps over the margin goal when it cannot be met: the largest goal met is
#: found to 1/64 of the goal's delay and of its gain factor's logarithm.
MARGIN_BISECTIONS = 6


def _quick_design(s: TuningSetting, frac: float):
    """(design, design set) for ``frac`` of the margin goal (the gain factor's logarithm
    scaled), from the start scan and IPOPT on the initial design set (no adversarial
    rounds); (None, set) when no useful design meets it there."""
    sp = s.spec
    spec = replace(sp, min_delay_margin_s=frac * sp.min_delay_margin_s, min_gain_margin=sp.min_gain_margin ** frac)
    q = replace(s, spec=spec, margin_box=tuple(margin_corners(spec)))
    P = _initial_design_set(q)
    starts = scan_starts(P, scan_scenarios(P.plants, goal_rows(P)), s.variants, n_best=2)
    best = solve_from_starts(P, starts)[0] if starts else None
    if best is not None:
        try:
            check_useful(P, best)
        except DesignGoalError:
            best = None
    return best, P


def _margin_goal_failure(s: TuningSetting, reason: str) -> str:
    """The message of a margin goal no design meets: the largest part of it that one does
    (bisection over the goal on the initial design set) and the margins of that design,
    with the modes that bind."""
    sp = s.spec
    lo, hi, best, P = 0.0, 1.0, None, None
    for _ in range(MARGIN_BISECTIONS):
        interrupt.check()
        mid = 0.5 * (lo + hi)
        d, Pm = _quick_design(s, mid)
        lo, hi, best, P = (mid, hi, d, Pm) if d is not None else (lo, mid, best, P)
    head = f"margin goal not met: no design keeps every mode above its floor with {goal_text(sp)} ({goal_text(sp, keys=True)}; {reason})"
    if best is None:
        best, P = _quick_design(s, 0.0)
        if best is None:
            return head + "; no useful design exists without the goal either"
        return (head + f"; the largest goal met is below {goal_text(sp, hi)} (bisection over the goal); the design "
                "without the goal bears " + margins_text(P, best))
    return (head + f"; the largest goal met is {goal_text(sp, lo)} (bisection over the goal, to 1/"
            f"{2 ** MARGIN_BISECTIONS} of it, on the initial design set); its design bears " + margins_text(P, best))


@dataclass(frozen=True)
class _CheckPlants:
    """The plants of the checks after the design that do not depend on it
    (:func:`_check_plants`)."""

    heldout: object = None  # ScenarioPlants of the held-out scenarios, None without them
    evidence: object = None  # ScenarioPlants of the closing scan, None for the empty deck alone
    #: (pairs, plants) of the initial design set's nominal rows at every vertex of the box
    #: of plants not yet in the pool (VariantPool.build_apart), for the product check
    variants: tuple = (None, None)


def _check_plants(s: TuningSetting, P0: DesignSet) -> _CheckPlants:
    """The held-out scenarios' plants (each on its seeded draw from the box of plants when
    one is declared), the closing scan's, and those of the product check's rows known
    before the design (the initial set's nominal rows at every vertex): the same plants
    the checks would build, built before they run."""
    sp = s.spec
    hp = None
    if sp.heldout_scenarios:
        ho = heldout_scenarios(s.space, sp.heldout_scenarios, sp.seed)
        hp = s.plants(ho, random_variants(sp, s.problem.bridge, len(ho), sp.seed + 13) if s.plant_box else None)
    pl = P0.plants
    variants = s.plant_pool.build_apart([(pl.scenarios[i], w) for i in pl.nominal_rows for w in s.plant_box]) \
        if s.plant_box else (None, None)
    return _CheckPlants(hp, evidence_plants(s.problem, s.space, s.loop, s.chain, s.directions), variants)


def _box_checks(s: TuningSetting, plants, best: ControllerParams, floors: np.ndarray):
    """(the loop box's check, the box of plants' check) of :func:`_final_checks`, None where
    nothing is declared: every design scenario at every corner of the loop box by LAPACK,
    at every vertex of the box of plants and every corner by the continuation, and the
    compass searches inside the box of plants."""
    box_check = plant_check = None
    if s.box:
        box_check = corner_box_check(plants, best, s.box, floors)
    if s.plant_box:
        plant_check = product_check(plants, best, s.plant_box, s.box, floors, s.plant_pool)
        plant_check["interior_search"] = interior_record(plants, best, s.plant_box, s.spec, s.problem.bridge, floors,
                                                         s.plant_pool)
        inside = plant_check["interior_search"]
        if inside and min(x["worst_margin_other_modes"] for x in inside.values()) < -1e-6:
            plant_check["all_floors_hold"] = False
    return box_check, plant_check


def _final_checks(s: TuningSetting, P: DesignSet, best: ControllerParams, say,
                  pre: _CheckPlants | None = None) -> _Checks:
    """The design's certificates: exact eigenvalues on the design and held-out scenarios,
    every corner and vertex of the declared boxes, the saturation, the closing scan, the
    delay and gain margins and the jitter margin; ``pre``: the plants of
    :func:`_check_plants`, already built."""
    pre = pre or _check_plants(s, P)
    sp, problem, plants = s.spec, s.problem, P.plants
    floors = mode_floors(sp, plants.open_loop_zeta)
    z1 = P.worst_zeta1(P.score(best)[3])
    heldout = hp = None
    ok = True
    say("certificates")
    s.plant_pool.adopt(*pre.variants)
    # the declared boxes' checks in a child process beside those below (forked before the
    # certificate's thread starts: a fork copies no thread)
    box_job = Forked(_box_checks, s, plants, best, floors) if s.box or s.plant_box else None
    # the saturation certificate on a thread of its own, beside the checks below: its LAPACK
    # work releases the GIL, and so does Clarabel where the LMI still needs it (control/checks/kyp.py)
    cert_job = Background(circle_certificate, plants.sampled[0], best, sensor=0)
    design_check = verify_design(list(plants.sampled), best, (0,), corners=plants.corners)
    if sp.heldout_scenarios:
        ho = heldout_scenarios(s.space, sp.heldout_scenarios, sp.seed)
        # with a box of plants declared, each held-out scenario on a seeded draw from it (_check_plants)
        hp = pre.heldout
        ho_corners = random_corners(sp, len(ho), sp.seed + 11) if s.box else None
        heldout = verify_design(list(hp.sampled), best, (0,), corners=ho_corners)
        hfloors = np.minimum(floors, hp.open_loop_zeta.min(axis=0))
        ok = bool(np.all(heldout.spectral_radius < 1) and np.all(heldout.zeta[:, 1:] >= hfloors[None, 1:] - 1e-6)
                  and heldout.max_mismatch < 1e-6)
    say("closing scan of the scenario space")
    evidence = evidence_scan(problem, s.space, best, s.loop, s.chain, s.directions, pre.evidence)
    found = [evidence.get("worst_zeta1", np.inf)]
    if heldout is not None:
        found.append(float(heldout.zeta[:, 0].min()))
    evidence["worst_seen_outside_design_set_zeta1"] = float(min(found))
    evidence["shortfall_pp"] = float(max(0.0, 100 * (z1 - min(found))))
    say("delay and gain margins")
    nom = plants.subset(plants.nominal_rows)
    margins = design_margins(nom.bank, best, floors, tuple(x.name for x in nom.scenarios))
    i_nom = int(np.argmin(P.evaluation(best).zeta[plants.nominal_rows, 0]))
    loop_m = {f"{nom.scenarios[0].name}": loop_margins(nom.sampled[0], best)}
    if i_nom != 0:
        loop_m[f"worst: {nom.scenarios[i_nom].name}"] = loop_margins(nom.sampled[i_nom], best)
    jitter = jitter_record(nom, best, sp)
    ok = ok and jitter["declared_jitter_covered"]
    box_check = plant_check = None
    if box_job is not None:
        say("every corner of the declared uncertainty")
        box_check, plant_check = box_job.result()
        ok = ok and all(c["all_floors_hold"] for c in (box_check, plant_check) if c is not None)
    cert = cert_job.result()
    goal = {}
    if sp.margin_goal:
        # the goal is the model's: held-out scenarios on the modelled plant, not a draw from the box
        ho_nom = None if hp is None else (s.plants(heldout_scenarios(s.space, sp.heldout_scenarios, sp.seed))
                                          if s.plant_box else hp)
        goal = margin_goal_record(nom, ho_nom, best, sp, floors, margins, s.margin_box)
    return _Checks(heldout, design_check, cert, margins, box_check, plant_check, loop_m, jitter, evidence, ok, goal)


def _result(s: TuningSetting, P: DesignSet, best: ControllerParams, c: _Checks, nominal_design, nominal_score,
            stats: dict) -> TuningResult:
    sp, plants = s.spec, P.plants
    j_worst, _, _, ev = P.score(best)
    space = s.space
    declared = {"max_count": space.max_count_admissible, "mass_range_kg": list(space.mass_range_kg),
                "min_spacing_m": space.min_spacing_m, "max_crowd_density_per_m2": sp.max_crowd_density_per_m2,
                "deck_width_m": s.problem.bridge.deck_width_m}
    return TuningResult(
        params=best, worst_case_zeta1=P.worst_zeta1(ev), nominal_zeta1=float(ev.zeta[0, 0]),
        open_loop_zeta1=float(plants.open_loop_zeta[0, 0]),
        min_other_zeta=float(np.where(plants.bank.other_modes, ev.zeta, np.inf).min()),
        worst_scenario=plants.scenarios[int(np.argmin(P.zeta1_over_objective_rows(ev)))],
        scenario_names=tuple(x.name for x in plants.scenarios), zeta=ev.zeta, open_loop_zeta=plants.open_loop_zeta,
        mode_types=plants.mode_types, floors=mode_floors(sp, plants.open_loop_zeta),
        force_amplitude_N=float(np.max(force_amplitude_N(best, P.omega1, sp.design_acceleration_m_per_s2))),
        force_available_N=P.f_avail,
        stroke_at_design_response_m=(None if P.stroke is None else float(np.max(P.stroke.strokes_m(best, P.omega1)))),
        stroke_limit_m=None if P.stroke is None else P.stroke.stroke_limit_m,
        stroke_full_m=None if P.stroke is None else P.stroke.full_stroke_m,
        stroke_limit_reason=None if P.stroke is None else P.stroke.limit_reason, heldout=c.heldout, design_check=c.design_check, heldout_ok=c.ok,
        certificate=c.certificate, nominal_design=nominal_design, nominal_score=nominal_score, loop=s.loop,
        stats=stats, plants=plants, directions=s.directions, design_floors=P.floors.copy(),
        objective=P.objective.name, worst_case_objective=j_worst, objective_reference_rad_s=P.objective.w_ref_rad_s,
        scenario_space=declared, evidence=c.evidence, margins=c.margins,
        uncertainty=_uncertainty_record(sp, s.box, c.box_check, s.plant_box, c.plant_check),
        loop_margins=c.loop_margins, jitter=c.jitter, margin_goal=c.margin_goal)


def _nominal_only(P: DesignSet, problem, loop, chain, ia, isen, variants):
    """Tune on the empty bridge alone, then judge that design on all scenarios."""
    nom = build_plants(problem, [PedestrianScenario("empty")], loop, P.spec.sample_time_s, chain=chain,
                       directions=P.directions)
    Q = DesignSet(P.spec, nom, design_floors(P.spec, nom.open_loop_zeta), 2 * np.pi * nom.open_loop_hz[:, 0], P.f_avail,
                 P.actuator, P.sensor, P.directions, stroke=P.stroke)
    st = scan_starts(Q, np.array([0]), variants, n_best=2)
    if not st:
        return None
    best, _, _ = solve_from_starts(Q, st)
    return best
