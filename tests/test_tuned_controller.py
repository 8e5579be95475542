"""The tuned controller is one artefact (issue 15, part 2): tune writes it, and export,
simulate, sweep and the headline read it through TunedController.from_json only, so a
modal loop reaches every one of them with its gain matrix."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import PROBLEMS, ROOT, undeclared_text
from ribbonopt.cli.main import main
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.controller import TunedController
from ribbonopt.problem.loader import load_problem

B_PARAMS = ControllerParams((2900.0,), 0.0358, 0.2, 7.88, "velocity", 1.33, (1.0,), 1e-3)


@pytest.fixture(scope="module")
def setup_b(tmp_path_factory):
    """Set-up B as fitted: simulating its declared vertices too would only slow the sweep test."""
    f = tmp_path_factory.mktemp("setup_b") / "tub_setup_b.toml"
    f.write_text(undeclared_text(PROBLEMS / "tub_setup_b.toml").replace("#:schema ../docs/", f"#:schema {ROOT}/docs/"),
                 encoding="utf-8")
    return load_problem(f)


@pytest.fixture(scope="module")
def b_tuning(setup_b):
    from tuning_files import modal_tuning_json

    return modal_tuning_json(setup_b, B_PARAMS)


def test_a_modal_tuning_gives_the_modal_gain_matrix(setup_b, b_tuning):
    choice = TunedController.from_json(b_tuning, "t.json").choice(setup_b)
    K = choice.gain_matrix()
    b, w = (np.array(b_tuning["loop"][k]) for k in ("input_weights", "output_weights"))
    assert np.allclose(K, 2900.0 * np.outer(b, w), rtol=1e-15)
    assert np.count_nonzero(K) == 9  # every pair reads every sensor, not pair 0 ← sensor 0


def test_content_hash_sees_the_controller_not_the_record(b_tuning):
    a = TunedController.from_json(b_tuning, "t.json")
    same = TunedController.from_json({**b_tuning, "worst_case_zeta1": 0.5}, "t.json")
    other = TunedController.from_json({**b_tuning, "delay_s": 0.0359}, "t.json")
    assert a.content_sha256 == same.content_sha256 != other.content_sha256


def test_a_set_up_b_sweep_simulates_with_the_modal_loop(tmp_path, capsys, setup_b, b_tuning):
    """The sweep's row equals 'ribbonopt simulate' on the same tuning, and differs from
    the single midspan loop the sweep used to build (pair 0 ← sensor 0)."""
    t = tmp_path / "t.json"
    t.write_text(json.dumps(b_tuning))
    prob = setup_b.source_file
    assert main(["sweep", prob, "--over", "simulation.sensor_noise_m_per_s2=0.0", "--stage", "simulate",
                 "--load", "walk", "--duration", "6", "--controller", str(t), "--workers", "1", "--name", "m",
                 "--results", str(tmp_path / "sw")]) == 0
    row = json.loads((tmp_path / "sw" / "tub_setup_b" / "sweep" / "m" / "sweep.json").read_text())["rows"][0]
    capsys.readouterr()
    rc = main(["simulate", prob, "--load", "walk", "--duration", "6", "--no-noise", "--controller", str(t),
               "--no-figures", "--json", "--results", str(tmp_path / "sim")])
    js = json.loads(capsys.readouterr().out)
    assert rc == (0 if js["verdict"]["passes"] else 1)  # 1: the walker is above the code's goal
    peak = js["runs"]["controlled"]["peak_acceleration_m_per_s2"]
    assert row["metrics"]["peak_controlled_m_per_s2"] == pytest.approx(peak, rel=1e-9)

    from ribbonopt.control.controller import Controller
    from ribbonopt.simulate.case import Simulator
    from ribbonopt.simulate.loads import LoadCase

    single = Simulator(setup_b, Controller.single_loop(B_PARAMS, setup_b, source="old sweep"), noise_rms_m_per_s2=0.0)
    old = single.simulate(LoadCase("walk", 6.0)).run("controlled").metrics["peak_acceleration_m_per_s2"]
    assert abs(old - peak) > 0.01 * peak


def test_the_published_schema_is_current_and_the_tuning_files_follow_it(b_tuning):
    from conftest import ROOT
    from ribbonopt.control.controller import TUNING_SCHEMA

    jsonschema = pytest.importorskip("jsonschema")
    doc = ROOT / "docs" / "schemas" / "tuning.schema.json"
    assert json.loads(doc.read_text()) == TUNING_SCHEMA, "regenerate: python -m ribbonopt.stages.schemas"
    jsonschema.validate(b_tuning, TUNING_SCHEMA)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**b_tuning, "gain_Ns_per_m": True}, TUNING_SCHEMA)


def _one_channel_file(modal: dict) -> dict:
    """The modal loop of ``modal`` written as a multimode file of one channel (mode 1)."""
    f = modal["filter"]
    channel = {"mode": 1, "gain_Ns_per_m": modal["gain_Ns_per_m"], "delay_s": modal["delay_s"],
               "lowpass_hz": f["lowpass_hz"], "variant": f["variant"], "sign": modal["sign"],
               "reference_hz": f["reference_hz"], "modal_filter": modal["loop"]["output_weights"],
               "force_distribution": modal["loop"]["input_weights"]}
    return {"problem_sha256": modal["problem_sha256"], "sample_time_s": modal["sample_time_s"],
            "loop": {"kind": "multimode", "target_modes": [1]},
            "controller": {"highpass_hz": f["highpass_hz"], "sample_time_s": modal["sample_time_s"],
                           "channels": [channel]}}


def test_the_modal_loop_is_the_one_channel_case(setup_b, b_tuning):
    """A modal loop and the same numbers as one channel of a multimode file are one
    controller: the same channel, and the same C package byte for byte; the single
    midspan loop with the same parameters is another (its rows are unit vectors)."""
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.control.controller import Controller

    modal = TunedController.from_json(b_tuning, "t.json").choice(setup_b)
    channel = TunedController.from_json(_one_channel_file(b_tuning), "t.json").choice(setup_b)
    (a,), (b,) = modal.channels, channel.channels
    assert (a.params, a.modal_filter, a.force_distribution) == (b.params, b.modal_filter, b.force_distribution)
    assert export_controller(setup_b, modal, None).files == export_controller(setup_b, channel, None).files
    single = Controller.single_loop(B_PARAMS, setup_b, pair=0, sensor=0)
    assert single.channels[0].modal_filter == (1.0, 0.0, 0.0) and single.channels[0].force_distribution == (1.0, 0.0, 0.0)
    K = Controller.single_loop(B_PARAMS.with_(signs=(-1.0,)), setup_b).gain_matrix()
    # where the loop does not act the gain is +0, as the C code has always written it, not −0
    assert K[0, 0] == -2900.0 and np.count_nonzero(K) == 1 and np.signbit(K).sum() == 1
    assert export_controller(setup_b, single, None).files != export_controller(setup_b, modal, None).files


def test_the_file_is_checked_once_without_and_once_with_the_problem(setup_b, b_tuning):
    """from_json checks what needs no problem; checked_design the problem's bounds and
    returns the typed design record (every design row, then the worst case; the force loop)."""
    from ribbonopt.errors import ProblemError

    tc = TunedController.from_json(b_tuning, "t.json")
    rec = tc.checked_design(setup_b)
    assert [r.scenario.name for r in rec.rows][-1] == b_tuning["worst_scenario"]["name"]
    assert rec.rows[-1].zeta == (b_tuning["worst_case_zeta1"],) and rec.checked_modes == (1,)
    assert rec.force_loop.b_s == b_tuning["force_loop_model"]["b_s"]
    hi = setup_b.tuning.gain_bounds_Ns_per_m[1]
    loud = TunedController.from_json({**b_tuning, "gain_Ns_per_m": 2 * hi}, "t.json")  # a number: read
    with pytest.raises(ProblemError, match=r"t\.json.*gain_Ns_per_m.*outside the problem's bounds"):
        loud.checked_design(setup_b)
    with pytest.raises(ProblemError, match=r"t\.json.*sign"):
        TunedController.from_json({**b_tuning, "sign": 0.5}, "t.json")
