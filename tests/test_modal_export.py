"""The C export of a controller for inertial actuators (issue 40; docs/modal-bridge.md).

The controller's output is each actuator's coil force command (and its current): the C
package and its Python twin carry it bit for bit, the twin's command is the tuner's own
discrete controller (an independent path: the state space the design was evaluated
with) on the same accelerations, the coil's limit clips it, and `ribbonopt export`
re-verifies the tuning file against the design as for the plate chain.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.codegen.config import STATUS_BITS
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.controller import Controller
from ribbonopt.control.loop.structure import ControllerParams, controller_ss
from ribbonopt.problem.loader import load_problem

from tuning_files import tuning_json

ROOT = Path(__file__).resolve().parents[1]
GENERIC = ROOT / "problems" / "generic_steel_footbridge.toml"
PARAMS = ControllerParams((3450.0,), 0.2979, 0.2, 30.0, "velocity", 1.33, (-1.0,), 1e-3)


@pytest.fixture(scope="module")
def package():
    pr = load_problem(GENERIC)
    return pr, export_controller(pr, Controller.single_loop(PARAMS, pr), None)


def _messy(n: int, stuck: int, seed: int = 7) -> np.ndarray:
    """Accelerations of a 2 Hz response with noise and mains hum, a NaN, a stuck stretch
    and one reading beyond the plausible range: every branch of the fault handling."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    a = 0.8 * np.sin(2 * np.pi * 2.0 * t) + 0.02 * np.sin(2 * np.pi * 50 * t) + 0.01 * rng.standard_normal(n)
    a[1500] = np.nan
    a[2500:2500 + stuck + 20] = a[2500]
    a[3200] = 1e3
    return a[:, None]


def test_the_c_package_and_its_twin_give_the_same_commands_bit_for_bit(package):
    from ribbonopt.codegen.build import HostController, compile_shared, find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    pr, exp = package
    cfg = exp.config
    assert cfg.inertial and cfg.coil_force_limit_N == 445.0 and cfg.force_constant_N_per_A == 30.0
    host = HostController(compile_shared(exp.files), cfg.n_sensors, cfg.n_muscles)
    assert host.state_bytes == exp.manifest["state_bytes_double"]  # the manifest's layout is the compiler's
    # docs/codegen.md's figures of the generic footbridge's package
    assert (exp.manifest["state_bytes_double"], exp.manifest["state_bytes_float"], cfg.ring_length) == (3912, 1968, 405)
    n = 6000
    acc = _messy(n, cfg.stuck_samples)
    tick = np.arange(n, dtype=np.uint32)
    tick[4500:] += 1  # a missed step
    cmd, cur, status = host.run_inertial(tick, acc, 1)
    twin = ControllerTwin(cfg)
    for k in range(n):
        o = twin.step(int(tick[k]), acc[k])
        assert o.command_N[0] == cmd[k, 0] and o.current_A[0] == cur[k, 0] and o.status == status[k], k
    seen = int(np.bitwise_or.reduce(status))
    for bit in ("ACC_INVALID", "ACC_STUCK", "MISSED_STEP", "SAFE_STATE", "SETTLING"):
        assert seen & STATUS_BITS[bit], bit
    assert np.all(np.abs(cmd) <= 445.0) and np.allclose(cur, cmd / 30.0, rtol=0, atol=1e-12)


def test_the_twin_s_command_is_the_designed_discrete_controller(package):
    """After settling on a quiet sensor (offset 0) the command is −(the tuner's controller
    state space) applied to the accelerations: the runtime's filter, ring and Lagrange taps
    against the design's matrices. Below the coil's limit the two agree to rounding."""
    pr, exp = package
    twin = ControllerTwin(exp.config)
    settle = exp.config.settle_samples
    n = settle + 4000
    t = np.arange(n) * 1e-3
    acc = np.where(np.arange(n) < settle, 0.0, 0.05 * np.sin(2 * np.pi * 2.0 * t) + 0.02 * np.sin(2 * np.pi * 7.3 * t))
    cmd = np.array([twin.step(k, [a]).command_N[0] for k, a in enumerate(acc)])
    Ac, Bc, Cc, Dc = controller_ss(PARAMS)
    x = np.zeros(Ac.shape[0])
    ref = np.zeros(n)
    for k in range(settle, n):
        ref[k] = (Cc @ x + Dc @ [acc[k]])[0]
        x = Ac @ x + Bc @ [acc[k]]
    assert np.max(np.abs(cmd)) < 445.0  # a linear run: the clip not reached
    assert np.max(np.abs(cmd - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_the_coil_s_limit_clips_the_command_and_says_so(package):
    """Without the stroke limiter (a 20 m/s² deck alone would move the mass 160 mm, so the
    limiter would hold the command at zero, tests/test_stroke_limiter.py)."""
    import dataclasses

    pr, exp = package
    twin = ControllerTwin(dataclasses.replace(exp.config, stroke_limiter=False))
    settle = exp.config.settle_samples
    t = np.arange(settle + 3000) * 1e-3
    acc = np.where(t < settle * 1e-3, 0.0, 20.0 * np.sin(2 * np.pi * 2.0 * t))
    outs = [twin.step(k, [a]) for k, a in enumerate(acc)]
    cmd = np.array([o.command_N[0] for o in outs])
    limited = np.array([bool(o.status & STATUS_BITS["FORCE_LIMITED"]) for o in outs])
    assert np.max(np.abs(cmd)) == 445.0 and limited.any()
    assert np.all(np.abs(cmd[limited]) == 445.0) and np.all(np.abs(cmd[~limited]) < 445.0)


def test_export_cli_re_verifies_the_design_and_writes_the_package(tmp_path, capsys):
    from ribbonopt.cli.main import main

    pr = load_problem(GENERIC)
    t = tmp_path / "tuning.json"
    t.write_text(json.dumps(tuning_json(pr, PARAMS, equivalent_loop(pr).equivalent)))
    out = tmp_path / "pkg"
    rc = main(["export", str(GENERIC), "--tuning", str(t), "--out", str(out), "--json"])
    js = json.loads(capsys.readouterr().out)
    assert rc == 0 and js["compile_check"] in ("passed", "skipped: no C compiler")
    man = json.loads((out / "manifest.json").read_text())
    assert man["runtime"]["actuator_kind"] == "inertial" and "command_N" in (out / "ribbonopt_ctrl.h").read_text()
    assert "spool" not in (out / "README.md").read_text()
    assert main(["export", str(GENERIC), "--tuning", str(t), "--out", str(out), "--check"]) == 0
    capsys.readouterr()
    bad = tmp_path / "bad.json"  # a recorded ζ the design does not have: refused, nothing written
    doc = tuning_json(pr, PARAMS, equivalent_loop(pr).equivalent)
    doc["zeta_per_scenario"][0][0] += 0.01
    bad.write_text(json.dumps(doc))
    rc = main(["export", str(GENERIC), "--tuning", str(bad), "--out", str(tmp_path / "pkg2")])
    assert rc == 2 and not (tmp_path / "pkg2").exists()
    capsys.readouterr()  # the Cortex-M packages: tests/test_modal_firmware.py
