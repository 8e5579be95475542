"""Set-up B tuned for target modes 1, 2 and 3 against a grid over the same structure
(issue 19).

The tuning is the optimisation ``ribbonopt tune`` runs for several modes (each channel
scanned alone, the joint SLSQP solve, the screening rounds), without the held-out and
full-eigenvalue checks and the Pareto front. The grid takes each channel's variant,
sign and low-pass corner from the tuner and scans every channel's gain and delay over
6 values each (6⁶ = 46656 designs), on the tuner's final design
set with the same evaluator (the continuation from zero gain, full accuracy) and the
same constraints (the design floors and every pair's force range), one design at a
time. The two sides alternate: tuning, grid, tuning. Per channel the grid's gains run
up to the most that channel alone may have within the force ranges, its delays over one
period of its mode.
"""

from __future__ import annotations

import itertools
import tomllib
from pathlib import Path

import numpy as np

from benchmarks.common import Row, alternate, spread
from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.control.multimode.evaluate import evaluate_multi
from ribbonopt.control.multimode.tuning import tune_multimode
from ribbonopt.problem.loader import parse_problem

ROOT = Path(__file__).resolve().parents[1]


def setup_b_three_modes():
    raw = tomllib.loads((ROOT / "problems" / "tub_setup_b.toml").read_text())
    raw["tuning"] = {"target_modes": [1, 2, 3]}
    return parse_problem(raw, file="problems/tub_setup_b.toml (target_modes = [1, 2, 3])", default_name="tub_setup_b")


def _grid(problem, res, n: int) -> tuple[float, int]:
    """(best worst-case objective on the grid, designs evaluated). Per channel, n gains
    up to the most that channel alone may have within every pair's force range, and n
    delays over one period of its mode (beyond, the phase repeats); a designer scanning
    by hand would not waste points outside those."""
    P, base = res.design, res.controller
    sp = problem.tuning
    c = len(base.channels)
    F_unit, _ = P.channel_forces(base.with_vector(np.tile([1.0, 0.0, 0.0], c) + base.vector() * np.tile([0, 1, 1], c)))
    ratio = (F_unit[:, None, :] * np.abs(P.B)[None] / P.f_avail_N[None, :, None]).max(axis=(0, 1))  # per channel
    g_max = np.minimum(sp.gain_bounds_Ns_per_m[1], 1.0 / ratio)
    periods = 2 * np.pi / P.omega[0, list(P.targets)]
    axes = [list(itertools.product(g_max[j] * np.arange(1, n + 1) / n,
                                   np.minimum(sp.delay_bounds_s[0] + periods[j] * np.arange(n) / n,
                                              sp.delay_bounds_s[1]))) for j in range(c)]
    x0 = base.vector().reshape(c, 3)
    best, count = -np.inf, 0
    for combo in itertools.product(*axes):
        x = x0.copy()
        x[:, 0] = [g for g, _ in combo]
        x[:, 1] = [d for _, d in combo]
        ctrl = base.with_vector(x.ravel())
        count += 1
        if P.force_ratios(ctrl).max() > 1:  # the cheap constraint first, as anyone would
            continue
        ev = evaluate_multi(P.bank, ctrl)
        if not ev.converged.all() or P.floor_rows(ev).min() < 0:
            continue
        best = max(best, float(P.objective_rows(ev).min()))
    return best, count


def run(smoke: bool = False) -> list[Row]:
    problem = setup_b_three_modes()
    loop = equivalent_loop(problem).equivalent
    n = 2 if smoke else 6
    out: dict = {}

    def tuning():
        out["res"] = tune_multimode(problem, loop, pareto=False, heldout=False, full_check=False)

    def grid():
        out["grid"] = _grid(problem, out["res"], n)

    t_tune, t_grid = alternate(tuning, grid, repeat=1)
    t_tune += alternate(tuning, lambda: None, repeat=1)[0]
    res = out["res"]
    best, count = out["grid"]
    t_opt, t_base = float(np.median(t_tune)), t_grid[0]
    modes = ", ".join(f"ζ{m} {100 * res.worst_per_mode[m - 1]:.2f} %" for m in res.controller.modes)
    return [
        Row(f"set-up B, target modes 1, 2, 3 (scan + SLSQP + screening rounds), {spread(t_tune)}", t_opt, "s",
            baseline=t_base, baseline_what=f"{n}^6 grid of (g, τ) per channel, {count} designs, same design set, "
                                           "evaluator and constraints", target="< 30 s and ≥ 20× faster",
            met=t_opt < 30 and t_base / t_opt >= 20),
        Row(f"  its worst case over {len(res.design.scenario_names)} scenarios ({modes})", 100 * res.score.objective,
            "%", baseline=100 * best, baseline_what=f"best on the {n}^6 grid", target="≥ grid − 0.05 pp",
            met=res.score.objective >= best - 0.0005),
    ]
