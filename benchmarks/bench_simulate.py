"""60 s of the default problem: full nonlinear chain, two muscles with air and valve, the
1 kHz controller (issue: simulation).

Baseline, same run, the same 60 s and the same accuracy: scipy.integrate.solve_ivp
(RK45) on the same continuous model with the same sampled controller (the Python twin,
zero-order hold: one solve_ivp call per sample), at the loosest tolerance (rtol 10⁻³ …
10⁻⁸) that is at least as accurate as ours. Accuracy against a reference (DOP853, rtol
1e-11, per sample, the same twin) over the first seconds: the largest error of the
midspan acceleration, relative to its peak. Ours runs before and after the baseline
(which is minutes long, so it runs once).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from benchmarks.common import Row, spread
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.controller import Controller
from ribbonopt.problem.loader import load_problem
from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.loads import LoadCase

PARAMS = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
#: seconds of the accuracy comparison (the reference costs about as much per second as
#: the baseline does)
ACCURACY_WINDOW_S = 3.0


def _per_sample_ivp(sim: Simulator, load, x0, n: int, method: str, rtol: float, atol: float) -> np.ndarray:
    """The midspan acceleration at each of the first ``n`` samples, the plant integrated
    by solve_ivp from sample to sample with the twin's output held."""
    pl = sim.plant
    twin = ControllerTwin(sim.configs["controlled"], sim.problem.muscle)
    sl = pl.y_slices()
    f = pl.xdot
    x = np.asarray(x0, float).copy()
    acc = np.empty(n)
    for k in range(n):
        fk, mk = load.force[k], load.m_ped_at(k)
        y = np.asarray(pl.outputs(x, 0, fk, mk)[0]).ravel()
        acc[k] = y[sl["acc"]][0]
        o = twin.step(k, y[sl["acc"]], y[sl["force"]], y[sl["pressure"]], y[sl["kappa"]])
        u = np.array(o.spool)
        sol = solve_ivp(lambda t, z: np.asarray(f(z, u, fk, mk)).ravel(), (0.0, sim.Ts), x, method=method,
                        rtol=rtol, atol=atol)
        x = sol.y[:, -1]
    return acc


def run(smoke: bool = False) -> list[Row]:
    problem = load_problem(Path(__file__).parents[1] / "problems" / "tub_setup_a.toml")
    sim = Simulator(problem, Controller.single_loop(PARAMS, problem, source="benchmark"))
    seconds = 2.0 if smoke else 60.0
    case = LoadCase("walk", seconds, pacing_hz=1.33)
    import tempfile

    from ribbonopt.simulate.engine import CompiledLoop

    with tempfile.TemporaryDirectory() as cache:  # a cold build, not the cached library
        t0 = time.perf_counter()
        CompiledLoop(sim.plant, sim.packages["controlled"], cache_dir=cache)
        compile_s = time.perf_counter() - t0
    load = sim.load(case)
    x0 = sim.initial_state(case, load)
    noise = np.zeros((load.force.shape[0], 1))
    loop = sim.loop("controlled")
    ours_s, out = [], None

    def ours():
        nonlocal out
        t0 = time.perf_counter()
        out = loop.run(x0, load, noise)
        ours_s.append(time.perf_counter() - t0)

    ours()
    n_acc = int(round((0.05 if smoke else ACCURACY_WINDOW_S) / sim.Ts))
    ref = _per_sample_ivp(sim, load, x0, n_acc, "DOP853", 1e-11, 1e-13)
    scale = float(np.max(np.abs(ref))) or 1.0
    err_ours = float(np.max(np.abs(out.y[:n_acc, 0] - ref))) / scale
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):  # the baseline as accurate as ours, no more
        err_base = float(np.max(np.abs(_per_sample_ivp(sim, load, x0, n_acc, "RK45", rtol, 1e-2 * rtol) - ref))) / scale
        if err_base <= err_ours:
            break
    n_base = int(round((0.05 if smoke else seconds) / sim.Ts))  # smoke: the harness, not the figure
    t0 = time.perf_counter()
    _per_sample_ivp(sim, load, x0, n_base, "RK45", rtol, 1e-2 * rtol)
    base_s = (time.perf_counter() - t0) * seconds / (n_base * sim.Ts)
    ours()
    if not smoke:
        ours()
    best = float(np.median(ours_s))
    if smoke:  # 2 s simulated: the figures are per 60 s as in the full run
        best *= 30.0
    what = f"solve_ivp RK45 rtol {rtol:g}, " + ("scaled from 0.05 s" if smoke else "the same 60 s, run between ours")
    return [
        Row(f"simulate 60 s (nonlinear + muscles + 1 kHz controller), {spread(ours_s)}", best, "s", base_s, what,
            "≤ 0.3 s (≥ 200× real time)", best <= 0.3),
        Row("  real-time factor", 60.0 / best, "×"),
        Row(f"  midspan acceleration error against DOP853 1e-11, first {n_acc * sim.Ts:g} s (of its peak)",
            err_ours, "", err_base, f"solve_ivp RK45 rtol {rtol:g}"),
        Row("  one-off build of the compiled loop (cached after)", compile_s, "s"),
    ]
