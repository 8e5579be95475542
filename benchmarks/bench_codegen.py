"""C controller: median step time, state size and code size (issue: C export).

Baseline: the Python twin's step on the same kind of inputs, same run. The C timing
includes building the inputs (three sines per sample), so it is an upper bound of ro_step.
"""

from __future__ import annotations

import math
import subprocess
import tempfile
import time
from pathlib import Path

from benchmarks.common import Row
from ribbonopt.codegen.build import STRICT_FLAGS, compiler
from ribbonopt.control.controller import Controller
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.package import write_package
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.problem.loader import load_problem

PARAMS = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)


def _twin_step_ns(problem, cfg) -> float:
    tw = ControllerTwin(cfg, problem.muscle)
    n = 20000
    t0 = time.perf_counter()
    for k in range(n):
        t = 1e-3 * k
        s = math.sin(8.357 * t)
        tw.step(k, [0.5 * s], [300 + 20 * s] * 2, [2.4e5 + 1e4 * s] * 2, [10 + 0.2 * s] * 2)
    return (time.perf_counter() - t0) / n * 1e9


def run(smoke: bool = False) -> list[Row]:  # already small: smoke runs it whole
    problem = load_problem(Path(__file__).parents[1] / "problems" / "tub_setup_a.toml")
    pkg = export_controller(problem, Controller.single_loop(PARAMS, problem, source="benchmark"), None)
    from ribbonopt.codegen.timing import median_step_ns

    step_ns = median_step_ns(pkg.files)
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_package(pkg.files, d)
        subprocess.run([*compiler(), *STRICT_FLAGS, "-O2", "-c", str(d / "ribbonopt_ctrl.c"), "-o", str(d / "c.o")], check=True)
        size = subprocess.run(["size", str(d / "c.o")], capture_output=True, text=True, check=True).stdout.splitlines()[1].split()
    text_b = int(size[0])
    twin_ns = _twin_step_ns(problem, pkg.config)
    ram = pkg.manifest["state_bytes_double"]
    ram_1s, ram_1s_real = _float_1s(problem, "q15"), _float_1s(problem, "real")
    rows = [
        Row("C ro_step, double, median", step_ns, "ns", twin_ns, "Python twin step", "≤ 200 ns", step_ns <= 200),
        Row("C state struct (0.4 s delay line)", ram, "B", None, "", "≤ 4096 B", ram <= 4096),
        # 1 s at 1 kHz is 1005 ring samples: 4020 B of reals (float), 2010 B in q15; docs/codegen.md
        Row("C state struct, 1 s delay line, float, 16-bit line", ram_1s, "B", ram_1s_real, "line of floats",
            "≤ 4096 B", ram_1s <= 4096),
        Row("C code size (.text of ribbonopt_ctrl.o)", text_b, "B"),
    ]
    return rows + _cortex_m4f(problem)


def _cortex_m4f(problem) -> list:
    """Instructions per step of the M4F build in QEMU, when the toolchain is here."""
    from ribbonopt.codegen.firmware import cross_tools, find_qemu, target_figures
    from ribbonopt.codegen.targets import TARGETS

    t = TARGETS["cortex-m4f"]
    tools, qemu = cross_tools(t), find_qemu()
    if tools is None or qemu is None:
        return []
    pkg = export_controller(problem, Controller.single_loop(PARAMS, problem, source="benchmark"), None, target=t.name)
    fig = target_figures(pkg.files, problem, t, tools, qemu)
    ins = fig["instructions_per_step"]
    return [Row("ro_step on Cortex-M4F (QEMU), instructions, mean", ins["mean"], "instructions"),
            Row("Cortex-M4F controller .text", fig["text_bytes"], "B", None, "", f"≤ {t.text_budget} B",
                fig["text_bytes"] <= t.text_budget),
            Row("Cortex-M4F ro_step stack, measured", fig["measured_stack_bytes"], "B", None, "",
                f"≤ {t.stack_budget} B", fig["measured_stack_bytes"] <= t.stack_budget)]


def _float_1s(problem, ring_format: str) -> int:
    from dataclasses import replace

    from ribbonopt.codegen.config import runtime_config
    from ribbonopt.codegen.export import state_bytes

    p1 = replace(problem, runtime=replace(problem.runtime, max_delay_s=1.0))
    return state_bytes(runtime_config(p1, Controller.single_loop(PARAMS, p1, source="benchmark"), ring_format), 4)
