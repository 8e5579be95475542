"""60 s of the default problem: full nonlinear chain, two muscles with air and valve, the
1 kHz controller (issue: simulation).

Baseline, same run: scipy.integrate.solve_ivp (RK45, rtol 1e-8) on the same continuous
model with the same sampled controller (the Python twin, zero-order hold: one
solve_ivp call per sample), timed over 1 s and scaled to 60 s.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from benchmarks.common import Row
from ribbonopt.control.tuned_controller import ControllerChoice
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.structure import ControllerParams
from ribbonopt.problem.loader import load_problem
from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.loads import LoadCase

PARAMS = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)


def _solve_ivp_time(sim: Simulator, case: LoadCase, seconds: float) -> float:
    pl = sim.plant
    load = sim.load(case)
    x = sim.initial_state(case, load)
    twin = ControllerTwin(sim.configs["controlled"], sim.problem.muscle)
    sl = pl.y_slices()
    f = pl.xdot
    n = int(seconds / sim.Ts)
    t0 = time.perf_counter()
    for k in range(n):
        fk, mk = load.force[k], load.m_ped_at(k)
        y = np.asarray(pl.outputs(x, 0, fk, mk)[0]).ravel()
        o = twin.step(k, y[sl["acc"]], y[sl["force"]], y[sl["pressure"]], y[sl["kappa"]])
        u = np.array(o.spool)
        sol = solve_ivp(lambda t, z: np.asarray(f(z, u, fk, mk)).ravel(), (0.0, sim.Ts), x, method="RK45",
                        rtol=1e-8, atol=1e-10)
        x = sol.y[:, -1]
    return (time.perf_counter() - t0) * 60.0 / seconds


def run(smoke: bool = False) -> list[Row]:
    problem = load_problem(Path(__file__).parents[1] / "problems" / "tub_setup_a.toml")
    sim = Simulator(problem, ControllerChoice(PARAMS, 0, 0, "benchmark"))
    case = LoadCase("walk", 2.0 if smoke else 60.0, pacing_hz=1.33)
    import tempfile

    from ribbonopt.simulate.engine import CompiledLoop

    with tempfile.TemporaryDirectory() as cache:  # a cold build, not the cached library
        t0 = time.perf_counter()
        CompiledLoop(sim.plant, sim.packages["controlled"], cache_dir=cache)
        compile_s = time.perf_counter() - t0
    load = sim.load(case)
    x0 = sim.initial_state(case, load)
    noise = np.zeros((load.force.shape[0], 1))
    best = min(_timed(lambda: sim.loop("controlled").run(x0, load, noise)) for _ in range(1 if smoke else 3))
    base = _solve_ivp_time(sim, case, 0.02 if smoke else 1.0)
    if smoke:  # 2 s simulated: the figures are per 60 s as in the full run
        best *= 30.0
    return [
        Row("simulate 60 s (nonlinear + muscles + 1 kHz controller)", best, "s", base, "solve_ivp RK45 1e-8, scaled",
            "≤ 0.3 s (≥ 200× real time)", best <= 0.3),
        Row("  real-time factor", 60.0 / best, "×"),
        Row("  one-off build of the compiled loop (cached after)", compile_s, "s"),
    ]


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0
