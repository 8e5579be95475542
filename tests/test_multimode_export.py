"""The multivariable controller exported: the runtime numbers against the design, the
generated C against its Python twin (bit for bit), under sanitizers, and re-verified."""

from __future__ import annotations

import re
import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.codegen.build import STRICT_FLAGS, HostController, compile_shared, compiler
from ribbonopt.codegen.config import STATUS_BITS, runtime_config
from ribbonopt.codegen.export import export_controller, state_bytes
from ribbonopt.codegen.package import write_package
from ribbonopt.codegen.runtime_loop import runtime_controller_ss
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.loop.closed_loop import close_loop
from ribbonopt.control.multimode.bank import channel_bank
from ribbonopt.control.multimode.channels import modal_channels
from ribbonopt.control.multimode.evaluate import evaluate_multi
from ribbonopt.control.multimode.structure import Channel, MultiModeController
from ribbonopt.control.controller import Controller
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.loader import parse_problem
from ribbonopt.problem.schema import PedestrianScenario

ROOT = Path(__file__).resolve().parents[1]
B = STATUS_BITS
LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.002)


def setup_b_three_modes(**tuning):
    raw = tomllib.loads((ROOT / "problems" / "tub_setup_b.toml").read_text())
    raw["tuning"] = {"target_modes": [1, 2, 3], **tuning}
    return parse_problem(raw, file="tub_setup_b_3.toml", default_name="tub_setup_b_3")


@pytest.fixture(scope="module")
def problem():
    return setup_b_three_modes()


@pytest.fixture(scope="module")
def controller(problem):
    """A design of the multimode tuner on set-up B (rounded): both variants, both signs."""
    ch = modal_channels(analyse_model(problem, PedestrianScenario("empty")), [1, 2, 3])
    chans = (Channel(1, 4430.0, 0.1624, 1.63, "acceleration", 1.0, 1.34),
             Channel(2, 2007.0, 0.2073, 6.82, "velocity", -1.0, 2.49),
             Channel(3, 3091.0, 0.0794, 14.68, "acceleration", 1.0, 3.86))
    return MultiModeController(chans, ch.modal_filter, ch.force_distribution, 0.2, 1e-3)


@pytest.fixture(scope="module")
def package(problem, controller):
    return export_controller(problem, Controller.of_modes(controller, "test"), None)


@pytest.fixture(scope="module")
def lib(package):
    return compile_shared(package.files)


def test_runtime_controller_is_the_designed_one(package, controller):
    """From the numbers that are written (Tustin coefficients, Lagrange taps, K): the same
    transfer matrix as the design's state space, channel by channel."""
    A1, B1, C1, D1 = runtime_controller_ss(package.config)
    A2, B2, C2, D2 = controller.state_space()
    for f in (0.7, 1.33, 2.49, 3.86, 8.0):
        z = np.exp(2j * np.pi * f * 1e-3)
        G1 = C1 @ np.linalg.solve(z * np.eye(A1.shape[0]) - A1, B1) + D1
        G2 = C2 @ np.linalg.solve(z * np.eye(A2.shape[0]) - A2, B2) + D2
        np.testing.assert_allclose(G1, G2, rtol=1e-9, atol=1e-9 * np.abs(G2).max())


def test_exported_loop_has_the_designed_poles(problem, package, controller):
    plants = build_plants(problem, list(problem.scenarios), LOOP, 1e-3)
    ev = evaluate_multi(channel_bank(plants.sampled, controller.W, controller.B), controller)
    ss = runtime_controller_ss(package.config)
    for i, sp in enumerate(plants.sampled):
        lam = np.linalg.eigvals(close_loop(sp, ss, np.eye(3)).A)
        assert np.abs(lam).max() < 1
        assert np.abs(ev.z[i][:, None] - lam[None, :]).min(axis=1).max() < 1e-8


def test_state_size_is_what_the_layout_says(package, lib):
    assert HostController(lib, 3, 6).state_bytes == package.manifest["state_bytes_double"] == \
        state_bytes(package.config, 8)
    cfg = package.config
    assert cfg.n_channels == 3 and cfg.mixed and len(cfg.gain_Ns_per_m[0]) == 3


def test_embedded_rules_hold(package):
    code = re.sub(r"/\*.*?\*/", "", package.files["ribbonopt_ctrl.c"], flags=re.S)
    for banned in ("malloc", "calloc", "realloc", "free(", "printf", "#include <stdio.h>", "#include <stdlib.h>"):
        assert banned not in code, banned
    for bound in re.findall(r"\w+\s+\w+\[([^\]]+)\];", code):
        assert re.fullmatch(r"\d+|RO_[A-Z_]+", bound.strip()), bound
    h = package.files["ribbonopt_ctrl.h"]
    assert "#define RO_N_CHANNELS 3" in h and "#define RO_CHANNEL_MIX 1" in h


def _inputs(n: int, seed: int, random: bool):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    if random:  # beyond the plausible ranges, with tick jumps: every fault path
        tick = np.cumsum(np.where(rng.random(n) < 1e-3, 3, 1)).astype(np.uint32)
        return (tick, rng.uniform(-35, 35, (n, 3)), rng.uniform(-60, 1500, (n, 6)), rng.uniform(0.4e5, 9e5, (n, 6)),
                rng.uniform(-6, 41, (n, 6)))
    env = np.exp(-0.05 * (t % 20.0))[:, None]
    modes = np.column_stack([np.sin(2 * np.pi * 1.33 * t), np.sin(2 * np.pi * 2.49 * t + 0.4),
                             np.sin(2 * np.pi * 3.86 * t + 1.1)])
    shapes = np.array([[1.0, 0.0, -0.9], [0.7, 1.0, 0.6], [0.7, -1.0, 0.6]])  # sensors × modes
    acc = 0.8 * env * (modes @ shapes.T) + 0.02 * rng.standard_normal((n, 3))
    F = 300 + 60 * env * np.sin(2 * np.pi * 1.33 * t + 0.3)[:, None] + rng.standard_normal((n, 6))
    P = 2.4e5 + 3e4 * env * np.sin(2 * np.pi * 1.33 * t)[:, None] + 200 * rng.standard_normal((n, 6))
    K = 10 + 0.4 * env * np.sin(2 * np.pi * 1.33 * t - 0.2)[:, None] + 1e-3 * rng.standard_normal((n, 6))
    return np.arange(n, dtype=np.uint32), acc, F, P, K


def _compare(problem, package, lib, n_each: int):
    host = HostController(lib, 3, 6)
    twin = ControllerTwin(package.config, problem.muscle)
    seen = []
    for inputs in (_inputs(n_each, 1, False), _inputs(n_each, 2, True)):
        s_c, r_c, st_c = host.run(*inputs)
        out = [twin.step(int(inputs[0][k]), inputs[1][k], inputs[2][k], inputs[3][k], inputs[4][k])
               for k in range(n_each)]
        np.testing.assert_array_equal(st_c, np.array([o.status for o in out], np.uint32))
        # compiled with -ffp-contract=off: the same IEEE operations in the same order
        np.testing.assert_array_equal(s_c, np.array([o.spool for o in out]))
        np.testing.assert_array_equal(r_c, np.array([o.force_ref_N for o in out]))
        seen.append(st_c)
    st = np.concatenate(seen)
    assert ((st & B["SAFE_STATE"]) == 0).sum() > n_each // 2
    for flag in ("SAFE_STATE", "ACC_INVALID", "MUSCLE_INVALID", "MISSED_STEP", "FORCE_LIMITED"):
        assert (st & B[flag]).any(), flag


def test_c_equals_the_twin(problem, package, lib):
    _compare(problem, package, lib, 50_000)


@pytest.mark.slow
def test_c_equals_the_twin_over_a_million_steps(problem, package, lib):
    _compare(problem, package, lib, 500_000)


def test_adversarial_inputs_under_sanitizers(problem, package, tmp_path):
    write_package(package.files, tmp_path)
    ms = problem.muscle
    ref_max = float(ms.force_map.force(ms.muscle.max_pressure_bar, -5.0))
    exe = tmp_path / "adv"
    r = subprocess.run([*compiler(), *STRICT_FLAGS, "-g", "-O1", "-fsanitize=address,undefined",
                        "-fno-sanitize-recover=all", f"-DRO_TEST_REF_MAX={ref_max!r}", f"-I{tmp_path}",
                        str(ROOT / "tests" / "c" / "adversarial_main.c"), str(tmp_path / "ribbonopt_ctrl.c"),
                        "-o", str(exe), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "ok 1000000 steps" in run.stdout and "runtime error" not in run.stderr


def test_a_channel_delay_beyond_the_line_is_refused(problem, controller):
    from dataclasses import replace

    from ribbonopt.errors import ProblemError

    long = replace(controller, channels=(replace(controller.channels[0], delay_s=0.6),) + controller.channels[1:])
    with pytest.raises(ProblemError, match=r"channels\[0\]\.delay_s|delay line"):
        runtime_config(problem, Controller.of_modes(long, "t.json"))


def test_a_weak_enough_loop_is_certified_for_the_saturations(problem, controller):
    """A thousandth of the gains: the circle criterion's Re G stays far below 1."""
    from ribbonopt.control.multimode.certify import multi_circle_certificate

    sp = build_plants(problem, [PedestrianScenario("empty")], LOOP, 1e-3).sampled[0]
    weak = multi_circle_certificate(sp, controller.scaled(1e-3))
    assert weak.certified and weak.certified_sector >= 1 and weak.message.startswith("certified")


@pytest.mark.slow
def test_saturation_certificate_scales_with_the_loop_gain(problem, controller):
    """The circle criterion's sector of a linear loop G is inversely proportional to its
    gain: half every channel's gain, twice the sector (to the bisection's 1 % in log k).
    Set-up B's loop is not certified for the saturations, as its single loop is not
    (docs/control.md: [0, 0.007]); the sector proven is reported."""
    from ribbonopt.control.multimode.certify import multi_circle_certificate

    sp = build_plants(problem, [PedestrianScenario("empty")], LOOP, 1e-3).sampled[0]
    full = multi_circle_certificate(sp, controller)
    half = multi_circle_certificate(sp, controller.scaled(0.5))
    assert not full.certified and 0 < full.certified_sector < 1
    assert half.certified_sector / full.certified_sector == pytest.approx(2.0, rel=0.02)
    # the optimised multiplier proves at least what Λ = I shows on the same grid
    assert full.certified_sector >= 0.98 * full.unit_multiplier_sector
    assert "not certified" in full.message and f"{full.certified_sector:.3g}" in full.message


@pytest.fixture(scope="module")
def structured(problem, controller):
    """The same channels, each with a structure of its own (control/loop/filters.py): a
    tuned-damping low-pass with a notch at mode 5 (two biquads), a Butterworth (one, padded
    with the identity section), a first-order low-pass with a band-pass at mode 3 (one)."""
    from dataclasses import replace

    from ribbonopt.control.tuner.structures import structure_base

    f = analyse_model(problem, PedestrianScenario("empty")).modes.frequencies_hz
    texts = ("second_order+notch@5", "butterworth2", "first_order+bandpass@3")
    ctrl = replace(controller, channels=tuple(replace(c, **structure_base(t, f).fields)
                                              for c, t in zip(controller.channels, texts)))
    pkg = export_controller(problem, Controller.of_modes(ctrl, "test"), None)
    return ctrl, pkg, compile_shared(pkg.files)


def test_structured_channels_run_their_own_biquads_in_c_as_in_the_twin(problem, structured):
    """Each channel's sections as written are the design's filter (its transfer matrix), and
    the C code equals the twin bit for bit on the same inputs."""
    ctrl, pkg, lib = structured
    assert pkg.config.n_sos == 2 and "#define RO_N_SOS 2" in pkg.files["ribbonopt_ctrl.h"]
    assert len({pkg.config.sections(c) for c in range(3)}) == 3
    A1, B1, C1, D1 = runtime_controller_ss(pkg.config)
    A2, B2, C2, D2 = ctrl.state_space()
    for f in (0.7, 1.33, 2.49, 3.86, 7.0, 10.0):
        z = np.exp(2j * np.pi * f * 1e-3)
        G1 = C1 @ np.linalg.solve(z * np.eye(A1.shape[0]) - A1, B1) + D1
        G2 = C2 @ np.linalg.solve(z * np.eye(A2.shape[0]) - A2, B2) + D2
        np.testing.assert_allclose(G1, G2, rtol=1e-9, atol=1e-9 * np.abs(G2).max())
    assert HostController(lib, 3, 6).state_bytes == state_bytes(pkg.config, 8)
    _compare(problem, pkg, lib, 50_000)
