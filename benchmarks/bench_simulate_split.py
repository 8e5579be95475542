"""Where the compiled simulation's time goes (issue 39: ≥ 1000× real time for the 60 s case).

The same plant C and loop (driver and controller) the simulator compiles, linked into one
program (benchmarks/simulate_split.c) that times, in CPU seconds, the whole 60 s loop,
then over the same 60 000 samples the plant's outputs alone, its step alone, the step's
air part alone (its own function) and the controller alone. Built twice, the
simulator's flags (-O3) and the same with -O2, run alternating; each program's outputs
are checked bit for bit against the simulator's own run. The step's CasADi operations
are split into the air's (the muscles' pressure and spool, four RK4 substeps) and the
rest (the structure's stages).

The step's critical path (:func:`critical_path_cycles`: its longest chain of dependent
operations, in modelled latencies) bounds it from below however the code is ordered or
compiled: what it costs at the CPU's clock is the floor for any change that keeps the
arithmetic, and so the figures, bit for bit.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from benchmarks.bench_simulate import PARAMS
from benchmarks.common import Row
from ribbonopt.codegen.build import compiler
from ribbonopt.control.controller import Controller
from ribbonopt.problem.loader import load_problem
from ribbonopt.simulate import engine
from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.loads import LoadCase

_HERE = Path(__file__).parent


def _load() -> str:
    return "load {:.1f}/{:.1f}/{:.1f}".format(*os.getloadavg())


def _program(work: Path, flags: tuple[str, ...], name: str) -> Path:
    out = work / name
    srcs = [_HERE / "simulate_split.c", work / "plant.c", work / "split_air.c", work / "sim_driver.c",
            work / "ribbonopt_ctrl.c"]
    cmd = [*compiler(), *flags, "-D_POSIX_C_SOURCE=200809L", f"-I{work}", *map(str, srcs), "-o", str(out), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def _air_part(step: ca.Function, n_dof: int, name: str) -> ca.Function:
    """``step``'s air part alone (the pressures and spools of x_next), on its inputs."""
    ins = [ca.SX.sym(step.name_in(i), step.sparsity_in(i)) for i in range(step.n_in())]
    return ca.Function(name, ins, [ca.cse(step.call(ins)[0][2 * n_dof:])])


def _step_operations(plant) -> tuple[int, int]:
    """(the air's, the whole step's) CasADi operations of the step, constants folded."""
    return _air_part(plant.step_given_qdd, plant.n_dof, "air").n_instructions(), plant.step_given_qdd.n_instructions()


#: cycles from an operand to the result, about a current x86 core's (divsd, sqrtsd, mulsd,
#: addsd; an input is a load from L1; fmin/fmax the compare-and-select the plant inlines)
_LATENCY_CYCLES = {ca.OP_DIV: 13, ca.OP_INV: 13, ca.OP_SQRT: 20, ca.OP_EXP: 40, ca.OP_INPUT: 4, ca.OP_CONST: 0,
                   ca.OP_FMIN: 2, ca.OP_FMAX: 2, ca.OP_LE: 2, ca.OP_LT: 2, ca.OP_NOT: 1, ca.OP_IF_ELSE_ZERO: 1,
                   ca.OP_NEG: 1, ca.OP_OUTPUT: 0}


def critical_path_cycles(f: ca.Function) -> float:
    """The longest chain of dependent operations through ``f``, in cycles of
    :data:`_LATENCY_CYCLES` (3 for the rest: add, sub, mul, sq, twice): however many
    units a core has, one call takes at least this long, whatever the order of the code."""
    ready = [0.0] * f.sz_w()
    longest = 0.0
    for i in range(f.n_instructions()):
        op, a, o = f.instruction_id(i), f.instruction_input(i), f.instruction_output(i)
        start = 0.0 if op in (ca.OP_INPUT, ca.OP_CONST) else max((ready[j] for j in a), default=0.0)
        done = start + _LATENCY_CYCLES.get(op, 3)
        if op == ca.OP_OUTPUT:
            longest = max(longest, done)
        else:
            ready[o[0]] = done
    return longest


def _clock_hz() -> float | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("cpu MHz"):
                return float(line.split(":")[1]) * 1e6
    except OSError:
        pass
    return None


def run(smoke: bool = False) -> list[Row]:
    problem = load_problem(_HERE.parent / "problems" / "tub_setup_a.toml")
    sim = Simulator(problem, Controller.single_loop(PARAMS, problem, source="benchmark"))
    pl = sim.plant
    case = LoadCase("walk", 2.0 if smoke else 60.0, pacing_hz=1.33)
    load = sim.load(case)
    x0 = np.asarray(sim.initial_state(case, load), float)
    n = load.force.shape[0]
    ts = sim.loop("controlled").run(x0, load, np.zeros((n, pl.n_sensors)))
    ny = ts.y.shape[1]
    scale = 60.0 / (n * pl.sample_time_s)
    link = tuple(f for f in engine._FLAGS if f not in ("-shared", "-fPIC"))
    o2 = tuple("-O2" if f == "-O3" else f for f in link)
    times: dict[str, list[np.ndarray]] = {"-O3": [], "-O2": []}
    same = True
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for sources in (engine._plant_recipe(pl)[1], engine._loop_recipe(sim.packages["controlled"])[1]):
            for name, text in sources.items():
                (work / name).write_text(text)
        cg = ca.CodeGenerator("split_air.c", {"with_header": False})
        cg.add(_air_part(pl.lifted.functions[0], pl.n_dof, "split_air"))  # the lifted step's: its constants read alike
        (work / "split_air.c").write_text(engine._INLINE_MINMAX + cg.dump())
        np.ascontiguousarray(pl.lifted.constants, float).tofile(work / "par.bin")
        np.ascontiguousarray(load.force, float).tofile(work / "f.bin")
        np.ascontiguousarray(load.m_ped, float).tofile(work / "mped.bin")
        x0.tofile(work / "x0.bin")
        progs = {"-O3": _program(work, link, "split_o3"), "-O2": _program(work, o2, "split_o2")}
        argv = [str(work), str(x0.size), str(load.force.shape[1]), str(load.m_ped.shape[1]), str(ny),
                "1" if smoke else "3"]
        for _ in range(1 if smoke else 3):  # the two builds alternating
            for key, prog in progs.items():
                r = subprocess.run([str(prog), *argv], check=True, capture_output=True, text=True)
                times[key].append(np.array([float(v) for v in r.stdout.split()[:5]]) * scale)
                got = np.fromfile(work / "y.bin")
                same &= bool(np.array_equal(got[:n * ny].reshape(n, ny), ts.y) and
                             np.array_equal(got[n * ny:], ts.x_final))
    # the least of each: under load a run's CPU seconds grow with the other jobs' cache
    # and core sharing, never shrink (the program takes each part's best of its repeats too)
    o3, o2m = np.min(times["-O3"], axis=0), np.min(times["-O2"], axis=0)
    loop_s, outputs_s, step_s, ctrl_s, air_s = o3
    air_ops, step_ops = _step_operations(pl)
    step_fn, outputs_fn = pl.lifted.functions
    cp_step = critical_path_cycles(step_fn)
    cp_air = critical_path_cycles(_air_part(step_fn, pl.n_dof, "air"))
    cp_outputs = critical_path_cycles(outputs_fn)
    hz = _clock_hz()
    floor_s = (cp_step + cp_outputs) * 60.0 / pl.sample_time_s / hz if hz else float("nan")
    loops = [t[0] for t in times["-O3"]]
    return [
        Row(f"compiled loop, 60 s, CPU s (least of {len(loops)}, {min(loops):.3g}–{max(loops):.3g}; {_load()})",
            loop_s, "s", o2m[0], "the same built with -O2, alternating"),
        Row("  real-time factor (CPU)", 60.0 / loop_s, "×", target="≥ 1000× (issue 39)", met=60.0 / loop_s >= 1000),
        Row("  the plant's outputs alone (sensors, M's factor)", outputs_s, "s", o2m[1], "-O2"),
        Row("  the plant's step alone (air substeps + structure's stages)", step_s, "s", o2m[2], "-O2"),
        Row(f"    of it, the air part alone ({pl.n_muscles} muscles' pressure and spool, {pl.substeps} RK4 substeps)",
            air_s, "s", o2m[4], "-O2"),
        Row("  the controller alone (on the inputs the loop fed it)", ctrl_s, "s", o2m[3], "-O2"),
        Row("  the three apart, of the loop (over 1: the loop overlaps them)", (outputs_s + step_s + ctrl_s) / loop_s,
            "", (o2m[1] + o2m[2] + o2m[3]) / o2m[0], "-O2"),
        Row("  the step's operations in the air (both valve branches evaluated)", air_ops, "", step_ops,
            "the whole step's (constants folded)"),
        Row("  the step's critical path, cycles a sample (modelled latencies; div 13, sqrt 20)", cp_step, "",
            step_s * pl.sample_time_s / 60.0 * hz if hz else None, "the step's measured cycles a sample"),
        Row("    of it, the air's substeps (the structure's stages wait for its end pressure)", cp_air, ""),
        Row("  the plant's floor for 60 s (both critical paths at /proc/cpuinfo's clock; 1000× needs the loop in "
            "0.06 s)", floor_s, "s"),
        Row("  both builds' outputs bit for bit the simulator's (1 = yes)", float(same), "", target="1",
            met=same),
    ]
