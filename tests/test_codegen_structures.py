"""The generated C code of filter structures beyond today's (biquad sections after the
filter head, control/loop/filters.py): equal to its Python twin, clean under the
sanitizers, its state as the manifest says, its linear part the tuner's filter, and
today's structure's package unchanged."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sig

from test_codegen import PARAMS, _c_against_twin, realistic_inputs, run_twin

from ribbonopt.codegen.build import STRICT_FLAGS, HostController, compile_shared, compiler
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.package import write_package
from ribbonopt.codegen.runtime_loop import runtime_controller_ss
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.controller import Controller
from ribbonopt.control.loop.transfer import filter_at
from ribbonopt.control.tuner.structures import structure_base

MODES_HZ = (1.33, 2.54, 3.85, 5.34, 6.98, 8.67, 10.09)
#: structure → its biquads: a Butterworth 3 (a real pole in the head) with a notch, and a
#: second-order low-pass with two notches (biquads only)
STRUCTURES = {"butterworth3+notch@5": 2, "second_order+notch@5+notch@7": 3}


def _params(text):
    return structure_base(text, MODES_HZ).apply(PARAMS.with_(gains_Ns_per_m=(3000.0,), lowpass_hz=1.3))


@pytest.fixture(scope="module", params=tuple(STRUCTURES))
def case(request, default_problem):
    p = _params(request.param)
    pkg = export_controller(default_problem, Controller.single_loop(p, default_problem, source="test"), None)
    assert len(pkg.config.filter_sos) == STRUCTURES[request.param]
    return p, pkg, compile_shared(pkg.files)


def test_c_matches_the_twin(default_problem, case):
    """10^5 steps, half realistic and half random readings, every status path."""
    _, pkg, lib = case
    _c_against_twin(default_problem, pkg, lib, 50_000)


@pytest.mark.slow  # 10^6 twin steps
def test_c_matches_the_twin_over_a_million_steps(default_problem, case):
    _c_against_twin(default_problem, case[1], case[2], 500_000)


def test_the_force_references_are_the_twins_bit_for_bit(default_problem, case):
    """The vibration path (filter head, biquads, delay line, gain) is the same operations
    in the same order in C and in the twin: the force references agree exactly."""
    _, pkg, lib = case
    inputs = realistic_inputs(20_000, 5)
    _, r_c, st_c = HostController(lib, 1, 2).run(*inputs)
    _, r_p, st_p = run_twin(ControllerTwin(pkg.config, default_problem.muscle), *inputs)
    assert np.array_equal(st_c, st_p) and np.array_equal(r_c, r_p)


def test_the_runtime_numbers_are_the_tuned_filter(case):
    """The runtime state space (from the coefficients written into the C code) is the
    tuner's H(z) times the Lagrange line and the gain."""
    p, pkg, _ = case
    A, B, C, D = runtime_controller_ss(pkg.config)
    z = np.exp(2j * np.pi * np.array([1.33, 6.98, 10.09, 50.0]) * 1e-3)
    K = np.array([(C @ np.linalg.solve(zk * np.eye(len(A)) - A, B) + D)[0, 0] for zk in z])
    H, _ = filter_at(p, z)
    np.testing.assert_allclose(K, -p.signs[0] * p.gains_Ns_per_m[0] * H * z ** (-p.delay_s / 1e-3), rtol=1e-6)


def test_the_state_is_what_the_manifest_says_and_fits_the_target(case):
    _, pkg, lib = case
    assert HostController(lib, 1, 2).state_bytes == pkg.manifest["state_bytes_double"] <= 4096
    assert pkg.manifest["state_bytes_float"] <= 4096


def test_adversarial_inputs_under_sanitizers(case, tmp_path, default_problem):
    _, pkg, _ = case
    write_package(pkg.files, tmp_path)
    ms = default_problem.muscle
    ref_max = float(ms.force_map.force(ms.muscle.max_pressure_bar, -5.0))
    exe = tmp_path / "adv"
    src = Path(__file__).parent / "c" / "adversarial_main.c"
    for extra in ([], ["-DRIBBONOPT_USE_FLOAT"]):
        r = subprocess.run([*compiler(), *STRICT_FLAGS, "-g", "-O1", "-fsanitize=address,undefined",
                            "-fno-sanitize-recover=all", f"-DRO_TEST_REF_MAX={ref_max!r}", *extra,
                            f"-I{tmp_path}", str(src), str(tmp_path / "ribbonopt_ctrl.c"), "-o", str(exe), "-lm"],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
        assert "ok 1000000 steps" in run.stdout and "runtime error" not in run.stderr


def test_the_float_build_runs_the_sections_to_single_precision(default_problem, case):
    """The biquads' poles sit near z = 1 (a notch at 7 Hz sampled at 1 kHz): in float the
    force references stay within 0.1 % of the force change's range of the double build
    (docs/codegen.md; the head section alone, today's structure, is at 0.07 %)."""
    _, pkg, _ = case
    inputs = realistic_inputs(50_000, 3)
    _, r32, _ = HostController(compile_shared(pkg.files, use_float=True), 1, 2).run(*inputs)
    _, r64, _ = HostController(compile_shared(pkg.files), 1, 2).run(*inputs)
    span = np.ptp(r64[10_000:])
    assert span > 50.0  # the replay drives the filter: a force change of tens of newtons
    assert np.max(np.abs(r32 - r64)) < 1e-3 * span


def test_todays_structure_writes_no_section_code(default_problem):
    pkg = export_controller(default_problem, Controller.single_loop(PARAMS, default_problem, source="test"), None)
    for name in ("ribbonopt_ctrl.c", "ribbonopt_ctrl.h"):
        assert "sos" not in pkg.files[name] and "yq" not in pkg.files[name]
    assert "filter_sos" not in pkg.manifest["runtime"]
    # and the one head section is the tuner's whole filter
    b, a = pkg.config.filter_b, pkg.config.filter_a
    z = np.exp(2j * np.pi * np.array([1.33, 7.0]) * 1e-3)
    np.testing.assert_allclose(sig.freqz(b, a, worN=np.angle(z))[1], filter_at(PARAMS, z)[0], rtol=1e-9)
