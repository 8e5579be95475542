"""The Cortex-M packages of inertial actuators (issue 40; docs/codegen.md, "Inertial
actuators"): the generic footbridge's controller cross-compiled with the package's
flags, no double-precision operation in its object, within the budgets of the muscles'
firmware (16 KiB of code, 4 KiB of state), and run in QEMU on messy accelerations: every
coil command, current and status word equal bit for bit to the float twin (the Python
twin rounding every constant and operation to float32, an independent path from the C
source) and to the host's float build of the same package.

Skipped with the reason when the Arm toolchain or QEMU is absent (`.ci/run` installs both).
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ribbonopt.codegen.build import HostController, compile_shared
from ribbonopt.codegen.config import STATUS_BITS
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.firmware import build_firmware, cross_tools, find_qemu, run_replay_inertial
from ribbonopt.codegen.targets import TARGETS
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.controller import Controller
from ribbonopt.problem.loader import load_problem

from test_modal_export import GENERIC, PARAMS, _messy

TOOLS = cross_tools(TARGETS["cortex-m4f"])
STUCK = load_problem(GENERIC).runtime.stuck_samples
QEMU = find_qemu()
needs_qemu = pytest.mark.skipif(TOOLS is None or QEMU is None,
                                reason="no arm-none-eabi-gcc or qemu-system-arm (apt-get install gcc-arm-none-eabi "
                                       "libnewlib-arm-none-eabi qemu-system-arm)")


def _adversarial(n: int, seed: int, stuck: int):
    """Beside the messy 2 Hz response: bursts far beyond the coil's limit, ±Inf and NaN,
    readings at the plausible range's edge, stuck stretches, missed steps and the tick's
    wrap-around."""
    rng = np.random.default_rng(seed)
    acc = _messy(n, stuck, seed)
    t = np.arange(n) * 1e-3
    burst = (np.arange(n) // 2000) % 3 == 1
    acc[burst, 0] += 15.0 * np.sin(2 * np.pi * 2.0 * t[burst])  # commands beyond ±445 N
    for k in rng.choice(n, n // 2000, replace=False):
        acc[k, 0] = rng.choice([np.inf, -np.inf, np.nan, 49.999, -50.001, 1e30])
    for k in rng.choice(n - stuck - 50, n // 20000 + 1, replace=False):
        acc[k:k + stuck + 5, 0] = acc[k, 0]
    tick = (np.cumsum(np.where(rng.random(n) < 5e-4, 3, 1)) + 0xFFFFFFFF - n // 2).astype(np.uint64)
    return (tick & 0xFFFFFFFF).astype(np.uint32), acc


def _twin_run(cfg, tick, acc32, real="float"):
    twin = ControllerTwin(cfg, real=real)
    out = [twin.step(int(tick[k]), acc32[k]) for k in range(len(tick))]
    return (np.array([o.command_N for o in out], np.float32), np.array([o.current_A for o in out], np.float32),
            np.array([o.status for o in out], np.uint32))


def _package(target: str, ring_format: str | None = None):
    pr = load_problem(GENERIC)
    return pr, export_controller(pr, Controller.single_loop(PARAMS, pr), None, target=target, ring_format=ring_format)


def _check_target(target_name: str, ring_format, tick, acc, folder: Path):
    t = TARGETS[target_name]
    pr, res = _package(t.name, ring_format)
    b = build_firmware(res.files, t, TOOLS, folder)
    assert b.double_operations == ()
    assert b.data_bytes == 0 and b.bss_bytes == 0  # no mutable globals
    assert 0 < b.text_bytes <= t.text_budget == 16384
    assert b.ro_step_frame_bytes <= b.ro_step_stack_bytes <= t.stack_budget
    assert set(b.library_callees) <= {"floorf", "memset", "memcpy"}
    acc32 = np.asarray(acc, np.float32)  # what the target reads
    run = run_replay_inertial(b, t, tick, acc32, 1, QEMU)
    assert run.state_bytes == res.manifest["state_bytes_float"] <= t.state_budget == 4096
    assert run.stack_bytes <= t.stack_budget
    cmd, cur, status = _twin_run(res.config, tick, acc32)
    np.testing.assert_array_equal(run.status, status)
    assert np.array_equal(run.command_N, cmd) and np.array_equal(run.current_A, cur)  # bit for bit, float32
    lib = compile_shared(res.files, use_float=True)
    h_cmd, h_cur, h_st = HostController(lib, 1, 2).run_inertial(tick, acc32.astype(np.float64), 1)
    assert np.array_equal(h_cmd, run.command_N.astype(np.float64)) and np.array_equal(h_st, run.status)
    assert np.all(np.abs(run.command_N) <= 445.0)
    return pr, res, b, run


@needs_qemu
def test_the_m4f_package_answers_as_the_float_twin_bit_for_bit(tmp_path):
    """The default run's representative: the shipped target's q15 package, 6000 samples
    with noise, hum, a NaN, a stuck stretch, an implausible reading and a missed step."""
    n = 6000
    acc = _messy(n, STUCK)
    tick = np.arange(n, dtype=np.uint32)
    tick[4500:] += 1
    pr, res, b, run = _check_target("cortex-m4f", None, tick, acc, tmp_path)
    assert res.config.ring_format == "q15"
    seen = int(np.bitwise_or.reduce(run.status))
    for bit in ("ACC_INVALID", "ACC_STUCK", "MISSED_STEP", "SAFE_STATE", "SETTLING"):
        assert seen & STATUS_BITS[bit], bit
    # the comparison can fail: the double twin on the same float32 readings differs in most
    # commands with feedback (the float build's rounding is the float twin's own; how far the
    # two builds are apart is docs/codegen.md's, "Inertial actuators")
    d_cmd, _, d_st = _twin_run(res.config, tick, np.asarray(acc, np.float32).astype(np.float64), real="double")
    linear = ((run.status | d_st) & (STATUS_BITS["SAFE_STATE"] | STATUS_BITS["FORCE_LIMITED"])) == 0
    assert linear.sum() > 1000 and np.mean(d_cmd[linear, 0] != run.command_N[linear, 0]) > 0.5
    active_ins = run.instructions[(run.status & 0x30) == 0]
    print(f"\ncortex-m4f (q15): .text {b.text_bytes} B, state {run.state_bytes} B, stack {run.stack_bytes} B, "
          f"{active_ins.mean():.0f} instructions per step with feedback")
    assert 50 < active_ins.mean() < 20_000


@needs_qemu
@pytest.mark.slow
@pytest.mark.parametrize("target_name", ["cortex-m4f", "cortex-m7"])
@pytest.mark.parametrize("ring_format", ["q15", "real"])
def test_every_target_and_delay_line_over_a_hundred_thousand_adversarial_steps(target_name, ring_format, tmp_path):
    tick, acc = _adversarial(100_000, 31, STUCK)
    pr, res, b, run = _check_target(target_name, ring_format, tick, acc, tmp_path)
    seen = int(np.bitwise_or.reduce(run.status))
    for bit in ("ACC_INVALID", "ACC_STUCK", "MISSED_STEP", "SAFE_STATE", "SETTLING", "FORCE_LIMITED"):
        assert seen & STATUS_BITS[bit], bit
    limited = (run.status & STATUS_BITS["FORCE_LIMITED"]) != 0
    assert np.all(np.abs(run.command_N[limited]) == 445.0)


@needs_qemu
@pytest.mark.slow
def test_export_for_the_m4f_writes_its_figures_and_the_package_replays(tmp_path, capsys):
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.cli.main import main
    from tuning_files import tuning_json

    pr = load_problem(GENERIC)
    tuning = tmp_path / "tuning.json"
    tuning.write_text(json.dumps(tuning_json(pr, PARAMS, equivalent_loop(pr).equivalent)))
    out = tmp_path / "fw"
    args = ["export", str(GENERIC), "--tuning", str(tuning), "--out", str(out)]
    assert main([*args, "--target", "cortex-m4f", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    fig = summary["target"]["figures"]
    assert summary["delay_line"]["format"] == "q15" and fig["double_operations"] == 0
    assert fig["state_bytes"] == summary["state_bytes_float"] <= 4096 and fig["text_bytes"] <= 16384
    assert fig["instructions_per_step"]["mean"] > 0
    readme = (out / "README.md").read_text()
    assert "## Target: cortex-m4f" in readme and "command_N" in readme and "muscle" not in readme
    assert subprocess.run(["make", "-C", str(out), "replay"], capture_output=True).returncode == 0
    assert main([*args, "--check"]) == 0
    capsys.readouterr()


def test_float_coefficients_split_the_filter_head_s_double_pole():
    """docs/codegen.md: why the float build is not the double one (its poles, exactly)."""
    pr, res = _package("cortex-m4f")
    a = np.array(res.config.filter_a)
    z64, z32 = np.sort(np.roots(a).real), np.sort(np.roots(a.astype(np.float32).astype(np.float64)).real)
    np.testing.assert_allclose(z64, [0.828, 0.998744, 0.998744], atol=5e-4)
    np.testing.assert_allclose(z32[1:], [0.998303, 0.999184], atol=1e-6)


@pytest.mark.slow
def test_the_float_build_stays_near_the_double_build_after_the_transient():
    """docs/codegen.md's figures: a 0.5 m/s², 2 Hz sine from rest through the float and
    the double twin; after 10 s the commands differ by less than 3 % of their peak. The
    filter head's round-off is measured without the stroke limiter: this input's settling
    offset leaves a slowly fading coil force that holds the mass some 60 mm off centre in the
    first seconds, where the limiter acts, and there the two builds' limiters part for a
    while (a feedback inside the controller, command to observer to blend); with the
    limiter they meet again after its transient."""
    import dataclasses

    pr, res = _package("cortex-m4f", "real")
    n = 40_000
    acc = (0.5 * np.sin(2 * np.pi * 2.0 * np.arange(n) * 1e-3))[:, None].astype(np.float32)
    tick = np.arange(n, dtype=np.uint32)
    for limiter in (False, True):
        cfg = dataclasses.replace(res.config, stroke_limiter=limiter)
        c32 = _twin_run(cfg, tick, acc)[0][:, 0]
        c64 = _twin_run(cfg, tick, acc.astype(np.float64), real="double")[0][:, 0]
        d = np.abs(c32 - c64.astype(np.float64))
        print(f"\nfloat vs double (limiter {limiter}): {d[:10_000].max():.1f} N in the first 10 s, "
              f"{d[10_000:].max():.2f} N after (peak {np.abs(c64[10_000:]).max():.0f} N)")
        assert d[10_000:].max() < 0.03 * np.abs(c64[10_000:]).max()
        if not limiter:
            assert d[:10_000].max() < 0.1 * 445.0
