"""The single loop's starts and solves: a coarse batched scan of (variant, sign,
low-pass, delay, gain) on a few scenarios gives distinct start points, re-ranked on the
whole design set; IPOPT (on the binding rows, :mod:`ribbonopt.control.tuner.binding_rows`)
refines each, and the best feasible design it reaches, or its start, is kept."""

from __future__ import annotations

import numpy as np

from ribbonopt import interrupt
from ribbonopt.control.tuner.binding_rows import solve_on_binding_rows
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.loop.evaluate import evaluate, evaluate_batch
from ribbonopt.control.tuner.nlp import NlpSolution, force_amplitude_N
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.plant.bank import ScenarioPlants
from ribbonopt.threads import Forked

__all__ = ["scan_starts", "scan_scenarios", "distinct_starts", "solve_from_starts", "SCAN_RERANK"]

#: The start scan: low-pass corners per variant and sign, delays per corner, gains per
#: delay, and how many of the best candidates are re-ranked on every scenario (IPOPT
#: refines the starts).
SCAN_LOWPASS = 3
SCAN_DELAYS = 9
SCAN_GAINS = 5
SCAN_RERANK = 24


def scan_starts(P: DesignSet, corner_idx: np.ndarray, variants, n_best: int = 3, say=None,
            rerank: int = SCAN_RERANK) -> list[ControllerParams]:
    """Coarse scan of (variant, sign, low-pass, delay, gain) on a few scenarios, batched;
    ``say(text)`` is told how many of the scan's designs are done (a detail of the stage)."""
    sub = P.plants.bank.subset(corner_idx)
    w1 = P.omega1[corner_idx]
    sp = P.spec
    live = sub.floor_modes
    obj = sub.objective_rows
    found = []
    delays = np.linspace(*sp.delay_bounds_s, SCAN_DELAYS)
    # the most the scan can try (a low-pass corner without force to spare is left out)
    planned, done = len(variants) * 2 * SCAN_LOWPASS * SCAN_DELAYS * SCAN_GAINS, 0
    for variant in variants:
        for sign in (-1.0, 1.0):
            base = P.structure.apply(ControllerParams((1.0,), 0.0, sp.highpass_hz, 1.0, variant=variant,
                                                      signs=(sign,), sample_time_s=sp.sample_time_s))
            G, D, L = [], [], []
            for lp in np.geomspace(*sp.lowpass_bounds_hz, SCAN_LOWPASS):
                unit = float(np.max(force_amplitude_N(base.with_(lowpass_hz=float(lp)), w1, sp.design_acceleration_m_per_s2)))
                g_hi = min(sp.gain_bounds_Ns_per_m[1], P.f_avail / unit)
                g_lo = max(sp.gain_bounds_Ns_per_m[0], 0.05 * g_hi)
                if g_hi <= 0:
                    continue
                for tau in delays:
                    interrupt.check()
                    for g in np.geomspace(max(g_lo, 1e-9), g_hi, SCAN_GAINS):
                        G.append(g), D.append(tau), L.append(lp)
            if not G:
                continue
            if say is not None:
                say(f"scan: designs {done + 1}–{done + len(G)} of at most {planned} on {len(corner_idx)} scenarios")
            done += len(G)
            # start points only: IPOPT refines and every result is re-verified
            ev = evaluate_batch(sub, base, G, D, L, steps=4, newton=3, refinements=0)
            marg = np.where(live[None], ev.zeta - P.floors[None, None, :], np.inf).min(axis=(1, 2))
            z1 = np.where(obj[None], P.objective.of(ev), np.inf).min(axis=1)
            good = ev.converged.all(axis=(1, 2)) & (marg >= 0)
            for i in np.nonzero(good)[0]:
                found.append((float(z1[i]), base.with_(gains_Ns_per_m=(float(G[i]),), delay_s=float(D[i]),
                                                       lowpass_hz=float(L[i]))))
    found.sort(key=lambda t: -t[0])
    if say is not None and found:
        say(f"scan: the best {min(len(found), rerank)} of {done} on all {P.plants.bank.poles.shape[0]} design scenarios")
    found = _rerank(P, found[:rerank])
    picks: list[ControllerParams] = []
    for z1, p in found:
        if all(distinct_starts(p, q) for q in picks):
            picks.append(p)
        if len(picks) >= n_best:
            break
    return picks


def distinct_starts(p: ControllerParams, q: ControllerParams) -> bool:
    """Two starts worth solving from both: another variant or sign, or delays 30 ms apart
    (IPOPT from closer ones has ended at the same design)."""
    return abs(p.delay_s - q.delay_s) > 0.03 or p.variant != q.variant or p.signs != q.signs


def _rerank(P: DesignSet, found):
    """Score scan candidates on every design scenario; feasible ones first, best ζ1 first."""
    out = []
    for z1, p in found:
        ev = evaluate(P.plants.bank, p, steps=4, newton=3)
        marg = float(P.floor_margins(ev).min())
        ok = bool(ev.converged.all())
        out.append(((ok and marg >= 0), float(P.objective_values(ev).min()) if ok else -np.inf, p))
    out.sort(key=lambda t: (not t[0], -t[1]))
    return [(z, p) for _, z, p in out]


def _solved_apart(P: DesignSet, start: ControllerParams, bounds: dict):
    """(IPOPT's answer from ``start``, the scores it kept): a solve in a child process."""
    seen = P.evaluations_seen()
    sol = solve_on_binding_rows(P, start, bounds)
    return sol, P.evaluations_since(seen)


def solve_from_starts(P: DesignSet, starts: list[ControllerParams], say=None) -> tuple[ControllerParams, float, list[NlpSolution]]:
    """The best design IPOPT reaches from ``starts``; ``say(text)`` is told which start and
    which IPOPT evaluation runs (a detail of the current stage, not a stage). The starts
    after the first are solved in forked children beside it (:class:`~ribbonopt.threads.Forked`;
    each solve is independent of the others), and the scores they kept join the set's, so
    what follows sees the set one process would have left."""
    bounds = P.bounds()
    best, best_z, sols = None, -np.inf, []
    jobs = [Forked(_solved_apart, P, st, bounds) for st in starts[1:]]
    try:
        for i, st in enumerate(starts):
            if i == 0:
                tell = None if say is None else \
                    (lambda k: say(f"optimise: start 1 of {len(starts)}, IPOPT evaluation {k}"))
                sol = solve_on_binding_rows(P, st, bounds, on_evaluation=tell)
            else:
                sol, kept = jobs[i - 1].result()
                P.adopt_evaluations(kept)
                if say is not None:  # solved aside: its last evaluation, when its answer is in
                    say(f"optimise: start {i + 1} of {len(starts)}, IPOPT evaluation {sol.evaluations}")
            sols.append(sol)
            for cand in (sol.params, st):  # the start is feasible: never return worse than it
                z1, marg, fr, ev = P.score(cand)
                # mode 1 must stay damped in every scenario: a candidate that drives it unstable
                # somewhere is no design, however its other constraints look
                if marg >= -1e-7 and fr <= 1 + 1e-7 and P.worst_zeta1(ev) > 0 and z1 > best_z:
                    best, best_z = cand, z1
    finally:
        for job in jobs:
            job.cancel()  # an error or Ctrl-C: the other solves are not wanted
    return best, best_z, sols


def scan_scenarios(plants: ScenarioPlants, extra=()) -> np.ndarray:
    """The start scan's scenarios: the empty deck, the two lowest mode-1 frequencies (the
    heaviest crowds) and the first corner (one light walker at midspan). The re-ranking
    on every scenario catches what these miss; more of them only slowed the scan."""
    return np.unique(np.r_[0, np.argsort(plants.open_loop_hz[:, 0])[:2], 1 if len(plants.bank) > 1 else 0,
                           np.asarray(extra, int)]).astype(int)
