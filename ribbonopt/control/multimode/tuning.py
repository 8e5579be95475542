"""Tune the multivariable controller: several target modes, one channel each.

1. channels from the empty bridge (modal-filter rows, force distributions);
2. the design scenarios of the declared space (as the single loop's tuner), their
   plants with every pair and sensor, and the empty deck at every corner of the declared
   loop box (extra loop delay, actuator gain; :mod:`.box`);
3. each channel scanned alone on its own loop (:mod:`.starts`), then every channel
   solved jointly (:mod:`.nlp`) with exact delays, spillover floors and every pair's
   force range;
4. screening rounds: a pool drawn from the space once (individuals, clustered groups,
   the densest group of every head-count slid along the deck), screened against each
   round's design, and every nominal design scenario at every corner of the box; the
   rows that break it most join the design set and the design is solved again;
5. held-out verification on a separate draw, the full-eigenvalue check (the exact
   closed loop with the Lagrange delay lines, every pole of it), the box's product
   (every nominal design scenario at every corner, LAPACK on the closest), the multivariable
   circle criterion for the pairs' saturations (:mod:`.certify`), and the Pareto front
   between mode 1's and mode 2's worst-case damping (:mod:`.pareto`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ribbonopt import interrupt
from ribbonopt.control.plant.bank import at_corners, build_plants
from ribbonopt.control.plant.uncertainty import random_corners, uncertainty_corners, with_realisable_delay
from ribbonopt.control.loop.directions import LoopDirections
from ribbonopt.control.checks.final import heldout_scenarios
from ribbonopt.control.multimode.bank import channel_bank
from ribbonopt.control.multimode.box import box_check, corner_violators, row_margins
from ribbonopt.control.multimode.channel_structures import channel_structures
from ribbonopt.control.multimode.channels import modal_channels
from ribbonopt.control.multimode.design import MultiDesignSet, Score
from ribbonopt.control.multimode.evaluate import evaluate_multi, evaluate_multi_from
from ribbonopt.control.multimode.certify import MultiSectorCertificate, multi_circle_certificate
from ribbonopt.control.multimode.continuous import continuous_check_multi
from ribbonopt.control.multimode.full_check import FullCheck, full_check as check_all_poles
from ribbonopt.control.multimode.nlp import restore_floors, solve_joint
from ribbonopt.control.multimode.pareto import ParetoFront, pareto_front
from ribbonopt.control.multimode.starts import scan_channel
from ribbonopt.control.multimode.structure import MultiModeController
from ribbonopt.control.plant.scenarios import (densest_groups, design_scenarios, random_groups, random_scenarios,
                                               scenario_space)
from ribbonopt.control.tuner.floors import available_force_N, design_floors, mode_floors
from ribbonopt.errors import DesignGoalError
from ribbonopt.model.analysis import analyse_model, build_chain
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["MultiModeResult", "tune_multimode", "stage_plan_multimode"]

#: scenarios of the screening rounds that break the design most, added per round
ADD_PER_ROUND = 8


@dataclass(frozen=True)
class MultiModeResult:
    """What the multimode tuner returns: the controller, its design set and score, each mode's
    worst case, the checks (held-out, full eigenvalues, circle criterion, continuous time,
    Pareto front) and the solve's record, written by
    :func:`~ribbonopt.control.multimode.document.multimode_document`."""

    controller: MultiModeController
    design: MultiDesignSet
    score: Score
    worst_per_mode: np.ndarray  # every mode's worst ζ over the design set
    worst_scenario_per_mode: tuple[str, ...]
    open_loop_worst: np.ndarray
    binding: tuple[str, ...]
    heldout: dict
    full: FullCheck | None
    certificate: MultiSectorCertificate | None  # the pairs' saturations, on the empty deck
    continuous: dict | None  # the target modes on the empty deck, continuous with exact delays
    pareto: ParetoFront | None
    rounds: int
    added: tuple[str, ...]
    starts: tuple[dict, ...]
    solver: dict
    seconds: float
    scenarios: tuple[PedestrianScenario, ...] = ()  # the design set's, as built
    corners: np.ndarray | None = None  # the design set's rows' (extra delay samples, gain factor)
    uncertainty: dict | None = None  # the declared loop box, its corners and the box check


def stage_plan_multimode(spec, *, certify: bool = True) -> tuple[str, ...]:
    """The stages :func:`tune_multimode` announces, in order (rounds at their maximum)."""
    plan = ["scenarios", "scan", "optimise"]
    for r in range(1, spec.adversarial_rounds + 1):
        plan += [f"adversarial search (round {r})", "optimise"]
    if certify and spec.heldout_scenarios:
        plan.append("held-out scenarios")
    if certify and spec.loop_uncertain:
        plan.append("every corner of the declared uncertainty")
    if certify:
        plan += ["full-eigenvalue check", "continuous-time check", "saturation certificate"]
    if spec.pareto_points:
        plan.append("pareto front")
    return tuple(plan)


def tune_multimode(problem: Problem, loop, *, progress=None, pareto: bool = True, heldout: bool = True,
                   full_check: bool = True, saturation: bool = True) -> MultiModeResult:
    """``full_check``, ``heldout`` and ``saturation`` (the certificate, with the full check) off
    leave those records empty (a quick run)."""
    say = progress or (lambda s: None)
    t0 = time.perf_counter()
    sp = with_realisable_delay(problem.tuning, problem)
    box = uncertainty_corners(sp)
    targets = tuple(m - 1 for m in sp.target_modes)
    c = len(targets)
    chain = build_chain(problem)
    try:
        ch = modal_channels(analyse_model(problem, PedestrianScenario("empty"), chain=chain), sp.target_modes)
    except ValueError as exc:
        raise DesignGoalError(f"tuning.target_modes = {list(sp.target_modes)}: {exc}") from None
    W, B = np.array(ch.modal_filter), np.array(ch.force_distribution).T
    say("scenarios")
    space = scenario_space(problem)
    scs = design_scenarios(space, tuple(problem.scenarios), seed=sp.seed, n_random=sp.random_scenarios)
    Ts = sp.sample_time_s
    plants = build_plants(problem, scs, loop, Ts, chain=chain)
    if box:
        plants = plants.join(at_corners(plants, [0] * len(box), box))
    n_modes = plants.open_loop_zeta.shape[1]
    if max(targets) >= n_modes:
        raise DesignGoalError(f"tuning.target_modes = {list(sp.target_modes)}: the model has {n_modes} modes")
    floors = _floors(sp, plants.open_loop_zeta, targets, design=True)
    f_avail = np.array([available_force_N(problem, a) for a in range(len(problem.actuators))])
    weights = np.ones(c) if sp.target_mode_weights is None else np.asarray(sp.target_mode_weights, float)
    structs = channel_structures(problem, plants.open_loop_hz[0])
    P = MultiDesignSet(channel_bank(plants.sampled, W, B, plants.corner_of), targets, weights, floors,
                       2 * np.pi * plants.open_loop_hz, f_avail, B, sp.design_acceleration_m_per_s2,
                       [s.name for s in plants.scenarios])
    say("scan")
    starts = _channel_starts(problem, sp, P, plants, ch, loop, chain, structs, box)
    start = MultiModeController(tuple(s.channel for s in starts), ch.modal_filter, ch.force_distribution,
                                sp.highpass_hz, Ts)
    start = _within_range(P, start)
    bounds = (sp.gain_bounds_Ns_per_m, sp.delay_bounds_s, sp.lowpass_bounds_hz, tuple(b.filter_bounds for b in structs))
    say("optimise")
    sols = _solve(P, start, bounds, sp.shared_delay)
    best = _best(P, sols, lambda: _within_force(P, start))
    rng_seed = sp.seed + 7
    rounds, added = 0, []
    screen = None
    for rounds in range(1, sp.adversarial_rounds + 1):
        interrupt.check()
        say(f"adversarial search (round {rounds})")
        if screen is None:  # built once: each round screens the whole pool against its design
            screen = _Screen(build_plants(problem, _screening_pool(space, sp.adversarial_samples, rng_seed), loop, Ts,
                                          chain=chain), W, B)
        rows = screen.violators(P, best, sp.adversarial_tolerance)
        c_rows, c_corners = corner_violators(P, plants, best, box, sp.adversarial_tolerance, FLOOR_TOLERANCE) \
            if box else ([], [])
        if rows.size == 0 and not c_rows:
            rounds -= 1
            break
        more = screen.plants.subset(rows)
        screen.drop(rows)
        if c_rows:
            more = more.join(at_corners(plants, c_rows, c_corners)) if len(rows) else at_corners(plants, c_rows,
                                                                                                  c_corners)
        plants = plants.join(more)
        added += [s.name for s in more.scenarios]
        P = MultiDesignSet(P.bank.concat(channel_bank(more.sampled, W, B, more.corner_of)), targets, weights,
                           _floors(sp, plants.open_loop_zeta, targets, design=True), 2 * np.pi * plants.open_loop_hz,
                           f_avail, B, P.design_acc, [s.name for s in plants.scenarios])
        say("optimise")
        more = _solve(P, best, bounds, sp.shared_delay)
        sols += more
        best = _best(P, more, lambda: _within_force(P, best))
    sc = P.score(best)
    if not sc.feasible:
        raise DesignGoalError(f"no admissible multivariable design for target modes {list(sp.target_modes)}: "
                              f"{_binding_text(P, best, sc)}")
    ev = sc.evaluation
    z_ol = plants.open_loop_zeta
    ol_objective = float((z_ol[:, list(targets)] * P.weights[None, :]).min())
    if sc.objective < NEGLIGIBLE_RATIO * ol_objective:
        raise DesignGoalError(
            f"no design damps target modes {list(sp.target_modes)} beyond their open loop (worst weighted ζ "
            f"{100 * sc.objective:.3f} % against {100 * ol_objective:.3f} % open loop): {_binding_text(P, best, sc)}; "
            "the floors of tuning.min_other_damping_percent or tuning.other_mode_margin_percent, or the bounds, "
            "leave no room")
    out = {}
    if heldout and full_check and sp.heldout_scenarios:
        say("held-out scenarios")
        out = _heldout(problem, sp, P, best, space, loop, chain, W, B,
                       floors=_floors(sp, z_ol, targets, design=False), box=bool(box))
    full = cert = boxed = None
    if full_check and box:
        say("every corner of the declared uncertainty")
        boxed = box_check(P, plants, best, box, _floors(sp, z_ol, targets, design=False), W, B)
    if full_check:
        say("full-eigenvalue check")
        full = check_all_poles(plants.sampled, best, ev, corners=plants.corner_of)
        if not full.stable:  # a root that is no structural mode, which the continuation does not follow
            raise DesignGoalError(f"the exact closed loop of the design has a pole outside the unit circle "
                                  f"(spectral radius {full.spectral_radius:.6f}) that is no structural mode: "
                                  "narrow tuning.lowpass_bounds_hz or tuning.delay_bounds_s")
    cont = None
    if full_check:
        say("continuous-time check")
        s_disc = np.log(ev.z[0, list(targets)]) / Ts
        cont = continuous_check_multi(plants.sampled[0].cont, best, s_disc)
    if full_check and saturation:
        say("saturation certificate")
        cert = multi_circle_certificate(plants.sampled[0], best, scenario=plants.scenarios[0].name)
    front = None
    if pareto and sp.pareto_points and 0 in targets and 1 in targets:
        say("pareto front")
        front = pareto_front(P, best, bounds, sp.pareto_points, shared_delay=sp.shared_delay,
                             target_floor=float(min(design_floors(sp, z_ol)[list(targets)])))
    worst_idx = ev.zeta.argmin(axis=0)
    return MultiModeResult(
        best, P, sc, ev.zeta.min(axis=0), tuple(P.scenario_names[i] for i in worst_idx), z_ol.min(axis=0),
        _binding(P, best, sc), out, full, cert, cont, front, rounds, tuple(added),
        tuple({"mode": s.channel.mode, "zeta_alone": s.zeta, "designs": s.designs} for s in starts),
        {"solves": len(sols), "iterations": sum(s.iterations for s in sols),
         "evaluations": sum(s.evaluations for s in sols), "messages": [s.message for s in sols]},
        time.perf_counter() - t0, tuple(plants.scenarios), plants.corner_of.copy(),
        _uncertainty_record(sp, box, boxed))


def _uncertainty_record(sp, box, boxed) -> dict | None:
    """The multimode tuning file's ``uncertainty``: what was declared, its corners, the box check."""
    if not box:
        return None
    return {"extra_loop_delay_ms": [1e3 * v for v in sp.extra_loop_delay_s],
            "actuator_gain_range": list(sp.actuator_gain_range),
            "corners": [{"extra_delay_samples": k, "gain_factor": g} for k, g in box], "box_check": boxed}


def _floors(sp, open_loop_zeta: np.ndarray, targets, design: bool) -> np.ndarray:
    """Per mode: the non-target modes' floors (the single loop's rule, backed off in the
    design set), a target mode's declared floor, −inf where a mode is free."""
    f = (design_floors if design else mode_floors)(sp, open_loop_zeta).astype(float)
    for k, t in enumerate(targets):
        f[t] = -np.inf if sp.target_mode_floors is None or sp.target_mode_floors[k] <= 0 else sp.target_mode_floors[k]
    return f


def _channel_starts(problem, sp, P: MultiDesignSet, plants, ch, loop, chain, structs, box):
    """Each channel scanned alone on a few nominal scenarios (the empty deck, the two
    lowest mode-1 frequencies, the second scenario) and the empty deck at every corner of
    the box, its structure's stages at their starting values."""
    nominal = np.nonzero((plants.corner_of[:, 0] == 0) & (plants.corner_of[:, 1] == 1))[0]
    lowest = nominal[np.argsort(plants.open_loop_hz[nominal, 0])[:2]]
    rows = np.unique(np.r_[0, lowest, 1 if len(nominal) > 1 else 0])
    variants = ("velocity", "acceleration") if sp.variant == "auto" else (sp.variant,)
    free = P.floors.copy()
    free[list(P.targets)] = -np.inf
    out = []
    for j, t in enumerate(P.targets):
        d = LoopDirections("modal", ch.force_distribution[j], ch.modal_filter[j])
        sub = build_plants(problem, [plants.scenarios[i] for i in rows], loop, sp.sample_time_s, chain=chain,
                           directions=d)
        omega = P.omega[rows, t]
        if box:
            sub = sub.join(at_corners(sub, [0] * len(box), box))
            omega = np.r_[omega, np.full(len(box), omega[0])]
        b = np.abs(np.asarray(ch.force_distribution[j]))
        share = float(min(P.f_avail_N[a] / b[a] for a in range(len(b)) if b[a] > 0)) / len(P.targets)
        st = scan_channel(sub.bank, t, free, share, omega, variants, sp.highpass_hz, sp.sample_time_s,
                          sp.gain_bounds_Ns_per_m, sp.delay_bounds_s, sp.lowpass_bounds_hz,
                          float(round(plants.open_loop_hz[0, t], 2)), sp.design_acceleration_m_per_s2, structs[j])
        if st is None:
            raise DesignGoalError(f"no design of channel {t + 1} alone keeps every other mode above its floor "
                                  f"({100 * sp.min_other_damping:g} %): the binding constraint is spillover")
        out.append(st)
    return out


def _solve(P: MultiDesignSet, start: MultiModeController, bounds, shared_delay: bool) -> list:
    """The joint solve from ``start``. With a shared delay, from each of the channels'
    own delays and from their mean as the one delay (on set-up B the mean and two of the
    three ended at zero gain; the third gave 4.1 %), every answer kept."""
    if not shared_delay:
        return _solve_from(P, start, bounds, False)
    taus = dict.fromkeys(round(t, 12) for t in [c.delay_s for c in start.channels] +
                         [float(np.mean([c.delay_s for c in start.channels]))])
    sols = []
    for tau in taus:
        sols += _solve_from(P, replace(start, channels=tuple(replace(c, delay_s=tau) for c in start.channels)),
                            bounds, True)
    return sols


def _solve_from(P: MultiDesignSet, start: MultiModeController, bounds, shared_delay: bool) -> list:
    """SLSQP from ``start``, first moved where every floor and force range holds if it
    does not (:func:`.nlp.restore_floors`: its delays and low-passes, at its gains); if
    that falls short, from the start as it is and from the largest fraction of the moved
    start's gains that holds them. SLSQP from a start that broke a floor with no slack
    went to zero gain and stayed there, reporting success (set-up B three modes,
    lowpass_bounds_hz [1, 4.5]). An answer that stopped at the iteration
    limit short of feasibility goes on from where it stopped, once; one that found the
    constraints incompatible starts again from the feasible fraction of the start's gains."""
    sols = []
    if not P.score(start).feasible:
        sols.append(restore_floors(P, _within_range(P, start), bounds, shared_delay=shared_delay))
        if P.score(sols[-1].controller).feasible:
            start = sols[-1].controller
        else:  # each of these two has ended at zero gain where the other did not
            sols.append(solve_joint(P, _within_force(P, sols[-1].controller), bounds, shared_delay=shared_delay))
    sols.append(solve_joint(P, start, bounds, shared_delay=shared_delay))
    if P.score(sols[-1].controller).feasible:
        return sols
    if sols[-1].iterations >= ITERATION_LIMIT:
        sols.append(solve_joint(P, sols[-1].controller, bounds, shared_delay=shared_delay))
    else:
        sols.append(solve_joint(P, _within_force(P, start), bounds, shared_delay=shared_delay))
    return sols


#: a design whose worst weighted target damping is below this multiple of the open loop's
#: is refused, not written: 10 % more damping is within what one free-decay record resolves
NEGLIGIBLE_RATIO = 1.1

#: SLSQP's iterations per solve (nlp.solve_joint's default)
ITERATION_LIMIT = 80


def _within_range(P: MultiDesignSet, ctrl: MultiModeController) -> MultiModeController:
    """Every gain scaled down, if need be, until each pair's demand is inside its range."""
    fr = float(P.force_ratios(ctrl).max())
    return ctrl if fr <= 1 else ctrl.scaled(0.999 / fr)


def _within_force(P: MultiDesignSet, ctrl: MultiModeController) -> MultiModeController:
    """The start within the force range, then at the largest fraction of its gains that
    keeps every floor (bisection; at zero gain the loop is open and the design floors,
    capped at the open-loop damping, hold): SLSQP started from an infeasible point
    reported 'inequality constraints incompatible' when every floor sat at its open loop."""
    ctrl = _within_range(P, ctrl)
    if P.score(ctrl).feasible:
        return ctrl
    lo, hi = 0.0, 1.0
    for _ in range(FEASIBLE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if P.score(ctrl.scaled(mid)).feasible else (lo, mid)
    return ctrl.scaled(lo)


#: bisections of the start's gain fraction (2^-10 of the gains)
FEASIBLE_BISECTIONS = 10


def _best(P: MultiDesignSet, sols, fallback) -> MultiModeController:
    """The best feasible answer of the solves, else ``fallback()`` (a design) if it is
    feasible, else the answer that breaks its constraints least."""
    cand = [(P.score(s.controller), s.controller) for s in sols]
    feas = [(sc.objective, c) for sc, c in cand if sc.feasible]
    if not feas:
        f = fallback()
        cand.append((P.score(f), f))
        feas = [(sc.objective, c) for sc, c in cand[-1:] if sc.feasible]
    if feas:
        return max(feas, key=lambda t: t[0])[1]
    return max(cand, key=lambda t: min(t[0].floor_margin, 1 - t[0].force_ratio))[1]


#: how far below its floor a screened scenario may put a mode (the held-out check's 1e-6)
FLOOR_TOLERANCE = 1e-6
#: the screening pool holds this many times ``adversarial_samples`` drawn scenarios (half
#: individuals, half clustered groups), plus the densest group of every head-count slid
#: along the deck; it is built once (about 4 ms a scenario) and screened every round
SCREEN_FACTOR = 40
#: … the densest groups' centres, this far apart (m)
SCREEN_STEP_M = 1.0


def _screening_pool(space, samples: int, seed: int) -> list[PedestrianScenario]:
    n = SCREEN_FACTOR * samples
    pool = random_scenarios(space, n - n // 2, seed=seed) + random_groups(space, n // 2, seed + 100)
    if space.max_count_admissible:
        L = space.deck_length_m
        centres = np.linspace(0, L, int(np.ceil(L / SCREEN_STEP_M)) + 1)
        pool += densest_groups(space, range(1, space.max_count_admissible + 1), centres, space.mass_range_kg[1])
    return pool


class _Screen:
    """The screening pool's plants and, from one round to the next, its poles (the next
    round's design is near the last, so Newton from them is a warm start)."""

    def __init__(self, plants, W, B):
        self.plants, self.bank = plants, channel_bank(plants.sampled, W, B)
        self.z, self.ctrl = None, None

    def violators(self, P: MultiDesignSet, ctrl, tol: float) -> np.ndarray:
        """Rows whose objective falls more than ``tol`` below the design set's worst case
        or whose constrained modes break their floors (the worst ADD_PER_ROUND of them)."""
        ev = evaluate_multi(self.bank, ctrl) if self.z is None else \
            evaluate_multi_from(self.bank, ctrl, self.z, ctrl_prev=self.ctrl)
        self.z, self.ctrl = ev.z, ctrl
        j_set = P.score(ctrl).objective
        obj = (ev.zeta[:, list(P.targets)] * P.weights[None, :]).min(axis=1) - j_set
        fl = np.where(np.isfinite(P.floors)[None, :], ev.zeta - P.floors[None, :], np.inf).min(axis=1)
        # the objective may fall short by the tolerance; a floor is a hard constraint
        m = np.where(ev.converged.all(axis=1), np.minimum(obj + tol, fl + FLOOR_TOLERANCE), -np.inf)
        order = np.argsort(m)[:ADD_PER_ROUND]
        return order[m[order] < 0]

    def drop(self, rows) -> None:
        """The rows moved into the design set leave the pool."""
        keep = np.setdiff1d(np.arange(len(self.bank)), rows)
        self.plants, self.bank = self.plants.subset(keep), self.bank.subset(keep)
        self.z = None if self.z is None else self.z[keep]


def _heldout(problem, sp, P: MultiDesignSet, ctrl, space, loop, chain, W, B, floors, box: bool = False) -> dict:
    """A separate draw of the space (with a declared box, each at a seeded random point of
    it, as the single loop's held-out check) by continuation; the :data:`.box.LAPACK_ROWS`
    rows with the least margin again by LAPACK (:func:`.full_check.full_check`)."""
    scs = heldout_scenarios(space, sp.heldout_scenarios, sp.seed)
    pl = build_plants(problem, scs, loop, P.bank.Ts, chain=chain)
    corners = random_corners(sp, len(scs), sp.seed + 11) if box else None
    ev = evaluate_multi(channel_bank(pl.sampled, W, B, corners), ctrl)
    zt = np.where(ev.converged, ev.zeta, -np.inf)
    obj = (zt[:, list(P.targets)] * P.weights[None, :]).min(axis=1)
    fl = np.where(np.isfinite(floors)[None, :], zt - floors[None, :], np.inf).min(axis=1)
    i = int(np.argmin(obj))
    pick = np.argsort(row_margins(P, ev, floors, float(obj[i]), 0.0, 0.0))[:LAPACK_HELDOUT]
    sub = type(ev)(ev.z[pick], ev.zeta[pick], ev.frequency_hz[pick], ev.converged[pick])
    lap = check_all_poles([pl.sampled[k] for k in pick], ctrl, sub, corners=None if corners is None else corners[pick])
    # the force demand at the held-out scenarios' own frequencies (no loop evaluation: no cache)
    fr = replace(P, omega=2 * np.pi * pl.open_loop_hz, _cache={}).force_ratios(ctrl).max()
    return {"count": len(scs), "worst_objective": float(obj[i]), "worst_scenario": scs[i].name,
            "worst_per_mode": [float(v) for v in zt.min(axis=0)], "least_floor_margin": float(fl.min()),
            "floors_hold": bool(fl.min() >= 0), "all_converged": bool(ev.converged.all()),
            "largest_force_ratio": float(fr), "at_random_corners": corners is not None, "lapack": lap.to_json()}


#: the held-out rows with the least margin that LAPACK checks again
LAPACK_HELDOUT = 12


def _binding(P: MultiDesignSet, ctrl: MultiModeController, sc: Score) -> tuple[str, ...]:
    """What holds the design where it is: floors within 0.01 pp, forces within 0.1 %,
    the parameter bounds, and the target mode(s) that set the objective."""
    out = []
    ev = sc.evaluation
    fr = P.force_ratios(ctrl).max(axis=0)
    for a, r in enumerate(fr):
        if r > 0.999:
            out.append(f"force range of pair {a + 1} ({100 * r:.1f} %)")
    fl = P.floor_rows(ev).min(axis=0)
    for k, m in enumerate(fl):
        if np.isfinite(m) and m < 1e-4:
            out.append(f"mode {k + 1} at its floor ({100 * P.floors[k]:.3f} %)")
    rows = P.objective_rows(ev).min(axis=0)
    for j, t in enumerate(P.targets):
        if rows[j] <= sc.objective + 1e-5:
            out.append(f"target mode {t + 1} sets the objective (weighted ζ {100 * rows[j]:.3f} %)")
    return tuple(out)


def _binding_text(P, ctrl, sc) -> str:
    b = _binding(P, ctrl, sc)
    if sc.floor_margin < -1e-7:
        return f"spillover: a mode {100 * -sc.floor_margin:.3f} pp below its floor"
    if sc.force_ratio > 1 + 1e-7:
        return f"the force demand ({100 * sc.force_ratio:.1f} % of a pair's range)"
    return "; ".join(b) or "a pole lost in the continuation"
