"""The generated C code of filter structures beyond today's (biquad sections after the
filter head, control/loop/filters.py): equal to its Python twin, clean under the
sanitizers, its state as the manifest says, its linear part the tuner's filter, and
today's structure's package unchanged."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sig

from test_codegen import PARAMS, _c_against_twin, adversarial_run_under_sanitizers, realistic_inputs, run_twin

from ribbonopt.codegen.build import HostController, compile_shared
from ribbonopt.codegen.config import STATUS_BITS
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.runtime_loop import runtime_controller_ss
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.controller import Controller
from ribbonopt.control.loop.filters import FilterStage
from ribbonopt.control.loop.transfer import filter_at
from ribbonopt.control.tuner.structures import structure_base

MODES_HZ = (1.33, 2.54, 3.85, 5.34, 6.98, 8.67, 10.09)
#: structure → its biquads: a Butterworth 3 (a real pole in the head) with a notch, and a
#: second-order low-pass with two notches (biquads only)
STRUCTURES = {"butterworth3+notch@5": 2, "second_order+notch@5+notch@7": 3}
#: the long replays (10^5 twin steps, the sanitizer build) on the first structure in the
#: default run, which passes both code paths (the head's real pole and a biquad); the
#: biquads-only one in the slow set: the bit-for-bit force references below hold both
LONG_REPLAY_CASES = [pytest.param("butterworth3+notch@5"),
                     pytest.param("second_order+notch@5+notch@7", marks=pytest.mark.slow)]


def _params(text):
    return structure_base(text, MODES_HZ).apply(PARAMS.with_(gains_Ns_per_m=(3000.0,), lowpass_hz=1.3))


@pytest.fixture(scope="module", params=tuple(STRUCTURES))
def case(request, default_problem):
    p = _params(request.param)
    pkg = export_controller(default_problem, Controller.single_loop(p, default_problem, source="test"), None)
    assert len(pkg.config.filter_sos) == STRUCTURES[request.param]
    return p, pkg, compile_shared(pkg.files)


@pytest.mark.parametrize("case", LONG_REPLAY_CASES, indirect=True)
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


@pytest.mark.parametrize("case", LONG_REPLAY_CASES, indirect=True)
def test_adversarial_inputs_under_sanitizers(case, tmp_path, default_problem):
    _, pkg, _ = case
    adversarial_run_under_sanitizers(pkg.files, tmp_path, default_problem)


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


#: the best set-up A structure with −5 … +20 ms and gain ×0.7 … 1.3 declared (docs/control.md),
#: as the tuner left it
BEST_A = PARAMS.with_(gains_Ns_per_m=(6885.4,), delay_s=0.17060, variant="velocity", signs=(1.0,),
                      lowpass_hz=1.1936, lowpass_kind="butterworth2", stages=(FilterStage("notch", (5.2389, 1.0, 0.0)),))


def test_the_best_structure_exports_from_its_tuning_file_for_the_cortex_m4f(default_problem, tmp_path, capsys):
    """Through the CLI: tuning.json's structure read back, the design re-verified, the
    package cross-compiled within 16 KiB of code and 4 KiB of state, replayed in QEMU."""
    import json

    from tuning_files import tuning_json

    from ribbonopt.cli.main import main
    from ribbonopt.codegen.firmware import cross_tools, find_qemu
    from ribbonopt.codegen.targets import TARGETS
    from ribbonopt.control.loop.structure import structure_json

    t = TARGETS["cortex-m4f"]
    if cross_tools(t) is None or find_qemu() is None:
        pytest.skip("no arm-none-eabi-gcc or qemu-system-arm")
    js = tuning_json(default_problem, BEST_A)
    js["filter"].update(structure_json(BEST_A))
    f = tmp_path / "tuning.json"
    f.write_text(json.dumps(js))
    out = tmp_path / "fw"
    assert main(["export", default_problem.source_file, "--tuning", str(f), "--out", str(out), "--target",
                 "cortex-m4f", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    fig = summary["target"]["figures"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["runtime"]["filter_sos"]) == 2  # the Butterworth's biquad and the notch
    assert fig["double_operations"] == 0 and 0 < fig["text_bytes"] <= 16 * 1024 == t.text_budget
    assert fig["state_bytes"] == summary["state_bytes_float"] <= 4096 == t.state_budget
    assert fig["instructions_per_step"]["mean"] > 0
    print(f"\nbest set-up A structure on {t.name}: .text {fig['text_bytes']} B, state {fig['state_bytes']} B, "
          f"{fig['instructions_per_step']['mean']:.0f} instructions per step")


def test_the_target_answers_as_the_host_float_build_with_sections(default_problem, tmp_path):
    """10^5 steps in QEMU (half realistic, half adversarial) against the host's float build
    of the same package: every status word bit for bit, and every force reference the
    vibration path (head, biquads, q15 line, gain) sets."""
    from test_codegen import random_inputs
    from test_firmware import SPOOL_ULPS

    from ribbonopt.codegen.firmware import build_firmware, cross_tools, find_qemu, run_replay
    from ribbonopt.codegen.targets import TARGETS

    t = TARGETS["cortex-m4f"]
    tools, qemu = cross_tools(t), find_qemu()
    if tools is None or qemu is None:
        pytest.skip("no arm-none-eabi-gcc or qemu-system-arm")
    res = export_controller(default_problem, Controller.single_loop(BEST_A, default_problem, source="test"), None,
                            target=t.name)
    b = build_firmware(res.files, t, tools, tmp_path)
    lib = compile_shared(res.files, use_float=True)
    for inputs in (realistic_inputs(50_000, 21), random_inputs(50_000, 22)):
        tick, *rest = inputs
        f32 = [np.asarray(x, np.float32).astype(np.float64) for x in rest]
        run = run_replay(b, t, tick, *f32, qemu=qemu)
        s_h, r_h, st_h = HostController(lib, 1, 2).run(tick, *f32)
        np.testing.assert_array_equal(run.status, st_h)
        # a reference clipped to F(p_max, κ) takes the muscle terms' value, from the two C
        # libraries' powf and expf (docs/codegen.md): a few float ulps; every other one is exact
        clipped = (st_h & STATUS_BITS["FORCE_LIMITED"]) != 0
        np.testing.assert_array_equal(run.force_ref_N[~clipped], r_h[~clipped])
        ulp = np.spacing(np.abs(r_h).astype(np.float32)).astype(np.float64)
        assert np.all(np.abs(run.force_ref_N - r_h) <= 16 * ulp)
        assert np.max(np.abs(run.spool - s_h)) <= SPOOL_ULPS


def test_python_control_closes_the_exported_structure_with_the_tuners_damping(default_problem):
    """The python-control form of an exported structure (the runtime's sections) closed
    with control.feedback: every mode's pole is the continuation's (interop/python_control.py)."""
    pytest.importorskip("control", reason="python-control is the optional extra 'control'")
    from test_interop import LOOP

    from ribbonopt.control.loop.directions import single_loop
    from ribbonopt.control.loop.evaluate import evaluate
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.interop.python_control import control_loops
    from ribbonopt.problem.schema import PedestrianScenario

    sc = PedestrianScenario("empty")
    ev = evaluate(build_plants(default_problem, [sc], LOOP, 1e-3, directions=single_loop(1, 1, 0, 0)).bank, BEST_A)
    z = control_loops(default_problem, Controller.single_loop(BEST_A, default_problem, source="test"), LOOP, sc).closed.poles()
    for zk in ev.z[0]:
        assert np.min(np.abs(z - zk)) < 1e-8 * abs(zk)
    assert np.max(np.abs(z)) < 1
