"""The controller on Cortex-M (issue 20): cross-compiled with the package's flags, no
double-precision operation in its object, within its budgets, and run in QEMU on 10⁵
realistic and adversarial steps against the host's float build of the same package.

Skipped with the reason when the Arm toolchain or QEMU is absent; `.ci/run` installs
both (gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm).
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import replace

import numpy as np
import pytest

from test_codegen import PARAMS, random_inputs, realistic_inputs

from ribbonopt.codegen.build import HostController, compile_shared
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.firmware import (ICOUNT_SHIFT, build_firmware, cross_tools, double_operations, find_qemu,
                                        run_replay, stack_from_callgraph)
from ribbonopt.codegen.targets import TARGETS
from ribbonopt.control.controller import Controller

EMBEDDED = [t for t in TARGETS.values() if t.embedded]
TOOLS = cross_tools(EMBEDDED[0])
QEMU = find_qemu()
needs_tools = pytest.mark.skipif(TOOLS is None, reason="no arm-none-eabi-gcc (apt-get install gcc-arm-none-eabi "
                                                       "libnewlib-arm-none-eabi)")
needs_qemu = pytest.mark.skipif(TOOLS is None or QEMU is None,
                                reason="no arm-none-eabi-gcc or qemu-system-arm (apt-get install qemu-system-arm)")
#: the most the target's spool may differ from the host float build's: the two C
#: libraries' expf may round their last bit differently (16 float ulps at 1)
SPOOL_ULPS = 16 * np.finfo(np.float32).eps


def _tuning_file(problem, folder):
    from tuning_files import tuning_json

    f = folder / "tuning.json"
    f.write_text(json.dumps(tuning_json(problem, PARAMS)))
    return f


@pytest.fixture(scope="module")
def one_second(default_problem):
    """The 1 s delay line the issue asks to fit in 4 KiB of float state."""
    return replace(default_problem, runtime=replace(default_problem.runtime, max_delay_s=1.0))


@pytest.fixture(scope="module", params=[t.name for t in EMBEDDED])
def built(request, one_second, tmp_path_factory):
    if TOOLS is None:
        pytest.skip("no arm-none-eabi-gcc (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)")
    t = TARGETS[request.param]
    res = export_controller(one_second, Controller.single_loop(PARAMS, one_second, source="test"), None, target=t.name)
    return t, res, build_firmware(res.files, t, TOOLS, tmp_path_factory.mktemp(t.name))


@needs_tools
def test_the_float_object_has_no_double_operation_and_fits_its_budgets(built):
    t, res, b = built
    print(f"\n{t.name}: .text {b.text_bytes} B, .data {b.data_bytes} B, .bss {b.bss_bytes} B, ro_step stack "
          f"{b.ro_step_stack_bytes} B static ({b.ro_step_frame_bytes} B own frame), state "
          f"{res.manifest['state_bytes_float']} B, image .text {b.image_text_bytes} B")
    assert b.double_operations == ()
    # no mutable globals: nothing in .data or .bss; code and stack within the target's budgets
    assert b.data_bytes == 0 and b.bss_bytes == 0
    assert 0 < b.text_bytes <= t.text_budget
    assert b.ro_step_frame_bytes <= b.ro_step_stack_bytes <= t.stack_budget
    assert res.manifest["state_bytes_float"] <= t.state_budget
    assert set(b.library_callees) <= {"expf", "floorf", "fmaxf", "fminf", "memset", "memcpy", "sqrtf", "powf", "logf"}


@needs_tools
def test_a_double_operation_is_found_in_the_disassembly(tmp_path):
    """The check can fail: one literal without its f suffix makes the product double."""
    t = EMBEDDED[0]
    src = tmp_path / "d.c"
    src.write_text("float scale(float x) { return x * 0.1; }\nfloat scalef(float x) { return x * 0.1f; }\n")
    obj = tmp_path / "d.o"
    subprocess.run([TOOLS.gcc, *t.arch_flags, "-Os", "-c", str(src), "-o", str(obj)], check=True)
    dis = subprocess.run([TOOLS.objdump, "-dr", str(obj)], capture_output=True, text=True, check=True).stdout
    found = double_operations(dis)
    assert found and all("scalef" not in line for line in found)
    # and -Wdouble-promotion, in the package's flags, refuses to compile it at all
    run = subprocess.run([TOOLS.gcc, *t.cflags, "-c", str(src), "-o", str(obj)], capture_output=True, text=True)
    assert run.returncode != 0 and "double-promotion" in run.stderr


def test_the_static_stack_is_the_deepest_chain_of_frames():
    ci = '''node: { title: "ro_step" label: "ro_step\\na.c:1:1\\n100 bytes (static)" }
node: { title: "a.c:f" label: "f\\na.c:2:1\\n20 bytes (static)" }
node: { title: "a.c:g" label: "g\\na.c:3:1\\n8 bytes (static)" }
node: { title: "expf" label: "expf\\nmath.h:1:1" shape : ellipse }
edge: { sourcename: "ro_step" targetname: "a.c:f" }
edge: { sourcename: "a.c:f" targetname: "a.c:g" }
edge: { sourcename: "ro_step" targetname: "a.c:g" }
edge: { sourcename: "a.c:g" targetname: "expf" }
'''
    assert stack_from_callgraph(ci) == (100, 128, ("expf",))


@needs_qemu
def test_the_target_answers_as_the_host_float_build_over_a_hundred_thousand_steps(built):
    t, res, b = built
    lib = compile_shared(res.files, use_float=True)
    seen = []
    for inputs in (realistic_inputs(50_000, 21), random_inputs(50_000, 22)):
        # the target reads float32; give the host the same numbers
        tick, *rest = inputs
        f32 = [np.asarray(x, np.float32).astype(np.float64) for x in rest]
        run = run_replay(b, t, tick, *f32, qemu=QEMU)
        s_h, r_h, st_h = HostController(lib, 1, 2).run(tick, *f32)  # both from ro_init
        np.testing.assert_array_equal(run.status, st_h)
        np.testing.assert_array_equal(run.force_ref_N, r_h)
        assert np.mean(run.spool == s_h) > 0.999 and np.max(np.abs(run.spool - s_h)) <= SPOOL_ULPS
        seen.append(run)
    st = np.concatenate([r.status for r in seen])
    # the adversarial half reached every fault and limit; the realistic half fed back
    for bit in (1, 4, 8, 16, 64, 256):
        assert (st & bit).any(), bit
    run = seen[0]
    assert run.state_bytes == res.manifest["state_bytes_float"] <= 4096
    assert run.stack_bytes <= t.stack_budget
    # SysTick counts the board's 25 MHz against 2**ICOUNT_SHIFT ns per instruction
    assert run.ticks_per_instruction == pytest.approx(25e6 * 2 ** ICOUNT_SHIFT * 1e-9, rel=1e-3)
    active = run.instructions[(run.status & 0x30) == 0]
    print(f"\n{t.name} in QEMU {t.qemu_machine}: {active.mean():.0f} instructions per step with feedback "
          f"({run.instructions.max():.0f} at most), stack {max(r.stack_bytes for r in seen)} B")
    assert 100 < active.mean() < 20_000


@needs_qemu
def test_export_for_a_target_writes_its_figures_and_the_package_builds_and_runs(default_problem, tmp_path, capsys):
    from ribbonopt.cli.main import main

    tuning = _tuning_file(default_problem, tmp_path)
    out = tmp_path / "fw"
    args = ["export", default_problem.source_file, "--tuning", str(tuning), "--out", str(out)]
    assert main([*args, "--target", "cortex-m4f", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    fig = summary["target"]["figures"]
    assert summary["delay_line"]["format"] == "q15" and fig["double_operations"] == 0
    assert fig["instructions_per_step"]["mean"] > 0 and fig["state_bytes"] == summary["state_bytes_float"]
    readme = (out / "README.md").read_text()
    assert "## Target: cortex-m4f" in readme and f"{fig['text_bytes']} / 0 / 0 B" in readme
    # the Makefile builds with the flags the figures were measured with, and its replay runs
    make = (out / "Makefile").read_text()
    assert f"CFLAGS = {' '.join(TARGETS['cortex-m4f'].cflags)}\n" in make
    assert subprocess.run(["make", "-C", str(out), "replay"], capture_output=True).returncode == 0
    assert main([*args, "--check"]) == 0  # build products are not package files
    capsys.readouterr()


@needs_tools
def test_export_without_the_cross_toolchain_warns_or_refuses(default_problem, tmp_path, capsys, monkeypatch, caplog):
    from ribbonopt.cli.main import main

    tuning = _tuning_file(default_problem, tmp_path)
    monkeypatch.setattr("ribbonopt.codegen.firmware.cross_tools", lambda target: None)
    args = ["export", default_problem.source_file, "--tuning", str(tuning), "--target", "cortex-m7"]
    assert main([*args, "--out", str(tmp_path / "a"), "--require-compile"]) == 2
    assert "no arm-none-eabi-gcc for the cortex-m7 build" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
    assert main([*args, "--out", str(tmp_path / "b"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["target"]["figures"] is None
    assert "without its compile check" in caplog.text
    assert "exported without the cross toolchain" in (tmp_path / "b" / "README.md").read_text()


def _docs_table() -> dict[str, list[str]]:
    from conftest import ROOT

    text = (ROOT / "docs" / "codegen.md").read_text()
    table = text[text.index("| figure | cortex-m4f (-Os) | cortex-m7 (-O2) | budget |"):]
    rows = {}
    for line in table.splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0]] = cells[1:3]
    return rows


@needs_qemu
def test_the_documented_target_figures_are_the_measured_ones(built):
    """docs/codegen.md's table, for the toolchain it names (other versions compile to
    other sizes: then the figures are only printed)."""
    import re

    t, res, b = built
    if "12.2.1" not in TOOLS.version or "7.2" not in subprocess.run([QEMU, "--version"], capture_output=True,
                                                                   text=True).stdout:
        pytest.skip(f"the table is for arm-none-eabi-gcc 12.2.1 and QEMU 7.2, not {TOOLS.version}")
    col = [x.name for x in EMBEDDED].index(t.name)
    rows = _docs_table()
    runs = [run_replay(b, t, inp[0], *[np.asarray(x, np.float32) for x in inp[1:]], qemu=QEMU)
            for inp in (realistic_inputs(50_000, 21), random_inputs(50_000, 22))]
    active = runs[0].instructions[(runs[0].status & 0x30) == 0]
    nums = lambda key: [int(v) for v in re.findall(r"\d+", rows[key][col])]
    assert nums("controller `.text` / `.data` / `.bss`") == [b.text_bytes, b.data_bytes, b.bss_bytes]
    assert nums("state, float, 1 s delay line (q15)") == [res.manifest["state_bytes_float"]] == [runs[0].state_bytes]
    assert nums("`ro_step` stack, static (own frame)") == [b.ro_step_stack_bytes, b.ro_step_frame_bytes]
    assert nums("`ro_step` stack, measured") == [max(r.stack_bytes for r in runs)]
    assert nums("instructions per step, feedback on (most)") == [round(active.mean()), round(runs[0].instructions.max())]
    assert nums("replay image `.text` (with harness and libm)") == [b.image_text_bytes]
    if t.name == "cortex-m4f":  # the README quotes this column ("about" the mean to 10 instructions)
        from conftest import ROOT

        readme = " ".join((ROOT / "README.md").read_text().split())
        assert (f"{b.text_bytes} B of code, no `.data` or `.bss`, a {runs[0].state_bytes} B state with a 1 s delay "
                f"line, {max(r.stack_bytes for r in runs)} B of stack and about {round(active.mean(), -1):.0f} "
                "instructions per step on the M4F") in readme
