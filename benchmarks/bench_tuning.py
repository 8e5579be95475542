"""Robust tuning of the default problem against a 50 × 50 grid over (g, τ) (issue: tuning).

Both use the same scenario set, the same evaluator (root continuation) and the same
constraints (the design floors): the grid with the filter fixed at the optimiser's
corner, one design at a time, as a designer scanning by hand would. The tuning is
timed three times and the median kept, since single runs on this machine vary by ±20 %.
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks.common import Row
from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.control.evaluate import evaluate
from ribbonopt.control.nlp import force_amplitude_N
from ribbonopt.control.tuning import tune
from ribbonopt.problem.loader import load_problem


def run() -> list[Row]:
    problem = load_problem("problems/tub_setup_a.toml")
    loop = equivalent_loop(problem).equivalent
    times = []
    for _ in range(3):  # the first in a fresh process, then two more: this machine varies by ±20 %
        t0 = time.perf_counter()
        res = tune(problem, loop, compare_nominal=False, certify=False)
        times.append(time.perf_counter() - t0)
    t_first, t_opt = times[0], float(np.median(times))
    p, pl = res.params, res.plants
    live = pl.bank.other_modes
    w1 = 2 * np.pi * pl.open_loop_hz[:, 0]
    t0 = time.perf_counter()
    best = -np.inf
    for tau in np.linspace(*problem.tuning.delay_bounds_s, 50):
        for g in np.linspace(problem.tuning.gain_bounds_Ns_per_m[0] + 1.0, problem.tuning.gain_bounds_Ns_per_m[1], 50):
            q = p.with_(gains_Ns_per_m=(float(g),), delay_s=float(tau))
            ev = evaluate(pl.bank, q)
            if not ev.converged.all():
                continue
            if np.where(live, ev.zeta - res.design_floors[None, :], np.inf).min() < 0:
                continue
            if np.max(force_amplitude_N(q, w1, 1.0)) > res.force_available_N:
                continue
            best = max(best, float(ev.zeta[:, 0].min()))
    t_grid = time.perf_counter() - t0
    return [
        Row("robust tuning, default problem (scan+IPOPT+adversarial), median of 3", t_opt, "s", baseline=t_grid,
            baseline_what="50×50 (g, τ) grid, same scenarios, evaluator and constraints", target="< 5 s and ≥ 20× faster",
            met=t_opt < 5 and t_grid / t_opt >= 20),
        Row("  the first of the 3, in a fresh process", t_first, "s", target="< 5 s", met=t_first < 5),
        Row(f"worst-case ζ1 over {len(res.scenario_names)} scenarios", 100 * res.worst_case_zeta1, "%",
            baseline=100 * best, baseline_what="best on the 50×50 grid", target="≥ grid − 0.05 pp",
            met=res.worst_case_zeta1 >= best - 0.0005),
    ]
