"""60 s of the default problem: full nonlinear chain, two muscles with air and valve, the
1 kHz controller (issue: simulation).

Baseline, same run, the same 60 s and the same accuracy: scipy.integrate.solve_ivp
(RK45) on the same continuous model with the same sampled controller (the Python twin,
zero-order hold: one solve_ivp call per sample), at the loosest tolerance (rtol 10⁻³ …
10⁻⁸) that is at least as accurate as ours. Accuracy against a reference (DOP853, rtol
1e-11, per sample, the same twin) over the first seconds: the largest error of the
midspan acceleration, relative to its peak. Ours runs before and after the baseline
(which is minutes long, so it runs once).

Second baseline (issue 39), alternating with ours: the engine before it, every
Runge–Kutta stage forming and solving its own M(q) (``refine_mass=False``), the same
controller and flags; the two runs' midspan peaks compared, and the real-time factor
against the issue's ≥ 1000×.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import os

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


def _load() -> str:
    return "load {:.1f}/{:.1f}/{:.1f}".format(*os.getloadavg())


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


def previous_engine(sim: Simulator, name: str = "controlled"):
    """The compiled loop as before issue 39: every Runge–Kutta stage forms and solves its
    own M(q) (``refine_mass=False``); the same controller package, the same flags."""
    from ribbonopt.simulate.engine import CompiledLoop
    from ribbonopt.simulate.plant import bridge_plant

    md = sim.model
    plant = bridge_plant(sim.problem, md.chain, md.C, md.p, md.op.q, refine_mass=False)
    return CompiledLoop(plant, sim.packages[name])


def _ops(plant) -> float:
    return float(plant.outputs.n_instructions() + plant.step_given_qdd.n_instructions())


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
    loop, before = sim.loop("controlled"), previous_engine(sim)
    ours_s, before_s, out = [], [], None
    ours_cpu_s, before_cpu_s = [], []  # under load the wall time counts the other jobs' turns too

    def ours():
        nonlocal out
        t0, c0 = time.perf_counter(), time.process_time()
        out = loop.run(x0, load, noise)
        ours_s.append(time.perf_counter() - t0)
        ours_cpu_s.append(time.process_time() - c0)

    def previous():
        t0, c0 = time.perf_counter(), time.process_time()
        ref_out = before.run(x0, load, noise)
        before_s.append(time.perf_counter() - t0)
        before_cpu_s.append(time.process_time() - c0)
        return ref_out

    ours()
    peak_change = abs(float(np.max(np.abs(out.y[:, -1]))) / float(np.max(np.abs(previous().y[:, -1]))) - 1)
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
    for _ in range(1 if smoke else 3):  # ours and the previous engine, alternating
        ours()
        previous()
    best, prev_s = float(np.median(ours_s)), float(np.median(before_s))
    cpu_s, prev_cpu_s = float(np.median(ours_cpu_s)), float(np.median(before_cpu_s))
    if smoke:  # 2 s simulated: the figures are per 60 s as in the full run
        best *= 30.0
        prev_s *= 30.0
        cpu_s *= 30.0
        prev_cpu_s *= 30.0
    what = f"solve_ivp RK45 rtol {rtol:g}, " + ("scaled from 0.05 s" if smoke else "the same 60 s, run between ours")
    return [
        Row(f"simulate 60 s (nonlinear + muscles + 1 kHz controller), {spread(ours_s)}; {_load()}", best, "s",
            base_s, what),
        Row(f"  against the previous engine (each stage's own M solved), alternating, {spread(before_s)}", best, "s",
            prev_s, "every stage forms and solves M(q)"),
        Row("  real-time factor", 60.0 / best, "×", target="≥ 1000× (issue 39)", met=60.0 / best >= 1000),
        Row(f"  CPU seconds of the same runs, {spread(ours_cpu_s)}", cpu_s, "s", prev_cpu_s,
            "the previous engine's"),
        Row("  real-time factor in CPU seconds", 60.0 / cpu_s, "×"),
        Row("  operations per sample (CasADi instructions of the outputs and the step)", _ops(loop.plant), "",
            _ops(before.plant), "the previous engine's"),
        Row("  midspan peak, relative change against the previous engine", peak_change, "",
            target="< 1e-8 (the refinement's bound)", met=peak_change < 1e-8),
        Row(f"  midspan acceleration error against DOP853 1e-11, first {n_acc * sim.Ts:g} s (of its peak)",
            err_ours, "", err_base, f"solve_ivp RK45 rtol {rtol:g}"),
        Row("  one-off build of the compiled loop (cached after)", compile_s, "s"),
    ]
