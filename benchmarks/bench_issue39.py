"""Fast where the user waits (issue 39): each figure of the issue's Benchmark list beside
its baseline, measured in the same run.

The commands (``ribbonopt --help``, ``identify`` on the 12 s × 3 ch × 7.3 kHz hammer
record, ``tune`` of set-up A with everything on but the figures, a ``study`` with an
empty build cache) run as subprocesses, alternating with the previous code: the tree of
:data:`BASELINE_COMMIT` unpacked by ``git archive`` (``RIBBONOPT_BENCH_BASELINE=DIR``
names another checkout, e.g. a ``git worktree`` of that commit). ``RIBBONOPT_BENCH39_CASES``
(comma-separated, of help, identify, tune, study, simulate, model) runs those cases only. Beside the tune command, the 50 × 50 grid over the same
evaluator (benchmarks/bench_tuning.py), once. The simulation and the model have the
issue's stated baselines (217× real time; the textbook route, run alternately here as
bench_model does). Every subprocess gets one BLAS thread (ribbonopt/threads.py), as the
command line sets for itself. The machine's load (``os.getloadavg``) is printed with the
figures: on a shared machine the ratio is the figure to read.
"""

from __future__ import annotations

import os
import resource
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

from benchmarks.common import Row, alternate, spread

ROOT = Path(__file__).parents[1]
#: main before this session's work on issue 39 (3171ec8 before the issue itself)
BASELINE_COMMIT = "b6861e5"
PROBLEM = "problems/tub_setup_a.toml"


def _wanted(case: str) -> bool:
    """Is ``case`` among RIBBONOPT_BENCH39_CASES (every case when it is unset)?"""
    cases = os.environ.get("RIBBONOPT_BENCH39_CASES", "").strip()
    return not cases or case in {c.strip() for c in cases.split(",")}


def _load() -> str:
    return "load {:.1f}/{:.1f}/{:.1f}".format(*os.getloadavg())


def baseline_name() -> str:
    """What the previous code is: RIBBONOPT_BENCH_BASELINE's folder, else the commit."""
    return os.environ.get("RIBBONOPT_BENCH_BASELINE") or BASELINE_COMMIT


def _baseline_tree(tmp: Path) -> Path | None:
    """The previous code: RIBBONOPT_BENCH_BASELINE, else ``git archive`` of the commit."""
    given = os.environ.get("RIBBONOPT_BENCH_BASELINE")
    if given:
        return Path(given)
    if shutil.which("git") is None:
        return None
    tar = tmp / "baseline.tar"
    with open(tar, "wb") as fh:
        r = subprocess.run(["git", "-C", str(ROOT), "archive", BASELINE_COMMIT], stdout=fh, stderr=subprocess.DEVNULL)
    if r.returncode != 0:
        return None
    out = tmp / "baseline"
    with tarfile.open(tar) as t:
        t.extractall(out, filter="data")
    return out


#: CPU seconds (user + system) of each command, by tree: on a loaded machine the wall time
#: mostly measures the others, the CPU time less so (threads add theirs to it)
CPU_S: dict[str, list[float]] = {}


def _children_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _command(tree: Path, argv: list[str], cache: Path | None = None, check: bool = False) -> float:
    """Wall time of ``ribbonopt ARGV`` run from ``tree`` (its code, its problem files);
    its CPU time goes to :data:`CPU_S`; ``check``: a command that fails is an error, not a
    time."""
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg", "RIBBONOPT_BLAS_THREADS": "1"}
    if cache is not None:
        env["RIBBONOPT_CACHE_DIR"] = str(cache)
    c0, t0 = _children_cpu_s(), time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "ribbonopt.cli.main", *argv], cwd=tree, env=env, capture_output=True,
                       check=False)
    wall = time.perf_counter() - t0
    if check and r.returncode != 0:
        raise RuntimeError(f"ribbonopt {' '.join(argv)} in {tree}: exit {r.returncode}: {r.stderr.decode()[-800:]}")
    CPU_S.setdefault(str(tree), []).append(_children_cpu_s() - c0)
    return wall


def _hammer(path: Path) -> Path:
    from ribbonopt.labdata.accuracy import hammer_case, small_system
    from ribbonopt.labdata.files import write_record

    h = hammer_case(small_system(), 20, 0)
    return write_record(path, h.t_s, h.data, h.channels, "lvm-comma-one")


def _pair(name: str, now: list[float], before: list[float] | None, target_s: float, stated_s: float,
          stated: str) -> Row:
    """The figure against the previous code run alternately, else against the stated figure."""
    v = statistics.median(now)
    base = statistics.median(before) if before else stated_s
    cpu = {tree: statistics.median(ts[-len(now):]) for tree, ts in CPU_S.items()}
    now_cpu, base_cpu = cpu.get(str(ROOT)), [c for t, c in cpu.items() if t != str(ROOT)]
    cpu_text = "" if now_cpu is None else f"; CPU {now_cpu:.3g} s" + (f" against {base_cpu[0]:.3g} s" if base_cpu and before
                                                                       else "")
    what = f"the previous code ({baseline_name()}), {spread(before)} s" if before else stated
    return Row(f"{name} ({spread(now)} s{cpu_text}; {_load()})", v, "s", base, what, f"≤ {target_s:g} s",
               v <= target_s)


def run(smoke: bool = False) -> list[Row]:
    """``smoke``: --help and identify once each, no baseline tree, no tune, no study."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="ribbonopt-bench-39-") as tmp:
        tmp = Path(tmp)
        base = None if smoke else _baseline_tree(tmp)
        sides = [ROOT] + ([base] if base else [])
        reps = 1 if smoke else 5

        def both(argv_of, repeat):
            if len(sides) == 1:
                return [_command(ROOT, argv_of(ROOT, "now")) for _ in range(repeat)], None
            return alternate(lambda: _command(ROOT, argv_of(ROOT, "now")), lambda: _command(base, argv_of(base, "base")),
                             repeat=repeat)

        if _wanted("help"):
            now, before = both(lambda tree, side: ["--help"], reps)
            rows.append(_pair("`ribbonopt --help`", now, before, 1.0, 3.5, "stated: 3.5 s (the brief)"))

        if _wanted("identify"):
            record = _hammer(tmp / "hammer.lvm")
            now, before = both(lambda tree, side: ["identify", PROBLEM, "--record", str(record), "--no-figures",
                                                   "--results", str(tmp / f"identify-{side}")], 1 if smoke else 3)
            rows.append(_pair("`ribbonopt identify`, 12 s × 3 ch × 7.3 kHz hammer record, as a command", now, before,
                              2.0, 2.28, "stated: 2.28 s on an idle machine (the issue)"))
        if smoke:
            return rows

        if _wanted("tune"):
            now, before = both(lambda tree, side: ["-q", "tune", PROBLEM, "--no-figures", "--results",
                                                   str(tmp / f"tune-{side}")], 3)
            row = _pair("`ribbonopt tune` set-up A as a command, everything on (--no-figures)", now, before, 4.0,
                        24.1, "stated: 24.1 s on an idle machine (the issue)")
            rows.append(row)
            rows.append(_grid_row(row.value))

        for_study = [] if _wanted("study") else None
        study_parts = {}
        for tree, side in (((ROOT, "now"), (base, "base")) if base else ((ROOT, "now"),)) if _wanted("study") else ():
            cache = tmp / f"cache-{side}"  # empty: every simulator and the C controller compiled
            for_study.append(_command(tree, ["-q", "study", PROBLEM, "--results", str(tmp / f"study-{side}")], cache))
            study_parts[side] = _study_parts(tmp / f"study-{side}", cache)
        from ribbonopt.codegen.build import find_compiler

        compiler = "compiler present" if find_compiler() else "NO compiler: nothing compiled"
        if for_study:
            rows.append(_pair(f"`ribbonopt study` set-up A, empty build cache, {compiler}", for_study[:1],
                              for_study[1:] or None, 30.0, 63.7, "stated: 63.7 s on an idle machine (the issue)"))
            rows += _study_part_rows(study_parts)
    rows += (_simulation_rows() if _wanted("simulate") else []) + (_model_rows() if _wanted("model") else [])
    return rows


def _study_parts(results: Path, cache: Path) -> dict:
    """The simulate stage's seconds (the study's own summary) and the simulator's libraries
    the run compiled into its empty build cache."""
    import json

    try:
        stages = json.loads((results / "tub_setup_a" / "study" / "summary.json").read_text())["stages"]
        simulate_s = float(stages["simulate"]["seconds"])
    except (OSError, KeyError, ValueError):
        simulate_s = float("nan")
    sims = [p for p in cache.rglob("*.so") if p.name.startswith(("libsim", "libplant"))]  # not the export's libro
    return {"simulate_s": simulate_s, "libraries": len(sims)}


def _study_part_rows(parts: dict) -> list[Row]:
    now, base = parts.get("now"), parts.get("base")
    if now is None:
        return []
    what = f"the previous code ({BASELINE_COMMIT})" if base else "no baseline run"
    b = base or {"simulate_s": float("nan"), "libraries": float("nan")}
    return [Row("  its simulate stage (every case at the model and every vertex)", now["simulate_s"], "s",
                b["simulate_s"], what),
            Row("  simulator libraries compiled (the plant once, a loop per controller)", now["libraries"], "",
                b["libraries"], what, "≤ 3 (one plant, two loops)", now["libraries"] <= 3)]


def _grid_row(tune_s: float) -> Row:
    """The 50 × 50 grid of bench_tuning over the same evaluator, once, against the command."""
    from benchmarks.bench_tuning import _grid
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.tuner.tuning import tune
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.threads import limit_blas_threads

    problem = load_problem(ROOT / PROBLEM)
    with limit_blas_threads():
        res = tune(problem, equivalent_loop(problem).equivalent, compare_nominal=False, certify=False)
        t0 = time.perf_counter()
        _grid(problem, res, 50)
        grid_s = time.perf_counter() - t0
    return Row(f"  the same command against the 50 × 50 grid over the same evaluator ({_load()})", tune_s, "s", grid_s,
               "the grid, once, in this run", "≥ 10× faster", grid_s / tune_s >= 10)


def _simulation_rows() -> list[Row]:
    """60 s of the default problem (bench_simulate's case): real-time factor, ≥ 1000×."""
    import numpy as np

    from benchmarks.bench_simulate import PARAMS, previous_engine
    from ribbonopt.control.controller import Controller
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.simulate.case import Simulator
    from ribbonopt.simulate.loads import LoadCase
    from ribbonopt.threads import limit_blas_threads

    problem = load_problem(ROOT / PROBLEM)
    with limit_blas_threads():
        sim = Simulator(problem, Controller.single_loop(PARAMS, problem, source="benchmark"))
        case = LoadCase("walk", 60.0, pacing_hz=1.33)
        load = sim.load(case)
        x0 = sim.initial_state(case, load)
        noise = np.zeros((load.force.shape[0], 1))
        loop, before = sim.loop("controlled"), previous_engine(sim)
        loop.run(x0, load, noise)  # built and warm
        before.run(x0, load, noise)
        cpu = {"now": [], "before": []}

        def timed(side, lp):
            def run():
                c0 = time.thread_time()
                lp.run(x0, load, noise)
                cpu[side].append(time.thread_time() - c0)
            return run

        ts, tb = alternate(timed("now", loop), timed("before", before), repeat=5)
    t, b = statistics.median(ts), statistics.median(tb)
    c, cb = statistics.median(cpu["now"]), statistics.median(cpu["before"])
    # the CPU time is the figure a loaded machine leaves least disturbed (the loop is one thread)
    return [Row(f"simulate 60 s, nonlinear, muscles, 1 kHz C controller ({spread(ts)} s: {60.0 / t:.0f}× real time; "
                f"{_load()})", t, "s", b, f"the previous engine, alternating ({60.0 / b:.0f}×; the issue: 217×, loaded)",
                "≤ 0.06 s (≥ 1000×)", 60.0 / t >= 1000),
            Row(f"  its CPU time ({60.0 / c:.0f}× real time)", c, "s", cb,
                f"the previous engine's ({60.0 / cb:.0f}×)", "≤ 0.06 s (≥ 1000×)", 60.0 / c >= 1000)]


def _model_rows() -> list[Row]:
    """Model build + sag + modes against the textbook route, alternating (bench_model)."""
    from benchmarks.bench_model import _pipeline, _textbook
    from ribbonopt.threads import limit_blas_threads

    rows = []
    for n, need in ((8, 2.0), (64, 5.0)):
        with limit_blas_threads():
            _pipeline(n)
            ours, theirs = alternate(lambda: _pipeline(n), lambda: _textbook(n), repeat=5 if n == 8 else 3)
        o, b = statistics.median(ours), statistics.median(theirs)
        rows.append(Row(f"model build + sag + modes, N = {n} ({spread([1e3 * x for x in ours])} ms; {_load()})",
                        1e3 * o, "ms", 1e3 * b, "the textbook route, alternating", f"≥ {need:g}× faster",
                        b / o >= need))
    return rows
