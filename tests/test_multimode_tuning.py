"""Several target modes: the problem keys, the joint tuner on set-up B, its Pareto front,
its file and the re-verification of that file before export."""

from __future__ import annotations

import copy
import json
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.multimode.document import multimode_document
from ribbonopt.control.multimode.tuning import tune_multimode
from ribbonopt.control.controller import TUNING_SCHEMA, Controller, TunedController
from ribbonopt.errors import DesignGoalError, ProblemError
from ribbonopt.problem.loader import parse_problem

ROOT = Path(__file__).resolve().parents[1]
LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.002)


def _raw(name="tub_setup_b.toml"):
    return tomllib.loads((ROOT / "problems" / name).read_text())


def _problem(tuning: dict, name="tub_setup_b.toml"):
    raw = _raw(name)
    raw["tuning"] = tuning
    return parse_problem(raw, file="t.toml", default_name="t")


@pytest.mark.parametrize("value, says", [
    (2, "list of distinct mode numbers"), ([], "list of distinct mode numbers"), ([1, 1], "distinct"),
    ([1, 0], "≥ 1"), ([1, 2.0], "mode numbers"), ([1, True], "mode numbers"), (list(range(1, 9)), "at most 6")])
def test_bad_target_modes_are_refused_naming_the_key(value, says):
    with pytest.raises(ProblemError, match="target_modes") as e:
        _problem({"target_modes": value})
    assert says in str(e.value)


def test_weights_and_floors_need_one_entry_per_target_mode():
    with pytest.raises(ProblemError, match=r"target_mode_weights.*expected 3 values"):
        _problem({"target_modes": [1, 2, 3], "target_mode_weights": [1, 2]})
    with pytest.raises(ProblemError, match="target_mode_floors_percent"):
        _problem({"target_modes": [1, 2], "target_mode_floors_percent": [1, 60]})
    with pytest.raises(ProblemError, match="shared_delay"):
        _problem({"target_modes": [1, 2], "shared_delay": "yes"})


def test_the_modal_loop_key_and_the_plant_s_uncertainty_are_refused_with_several_modes():
    """The loop box is taken (tests/test_multimode_structures.py); the plant's is not yet."""
    with pytest.raises(ProblemError, match=r"\[tuning.loop\].*one channel per mode"):
        _problem({"target_modes": [1, 2], "loop": "modal"})
    with pytest.raises(ProblemError, match=r"\[tuning.mass_scale_range\].*plant's uncertainty"):
        _problem({"target_modes": [1, 2], "mass_scale_range": [0.9, 1.1]})
    assert _problem({"target_modes": [1, 2], "extra_loop_delay_ms": [0, 5]}).tuning.loop_uncertain


def test_mode_1_alone_is_the_single_loop_of_today():
    """``target_modes = [1]`` is the default: the same specification, so the same tuner
    and the same designs (the multivariable tuner is used for anything else only)."""
    for name in ("tub_setup_a.toml", "tub_setup_b.toml"):
        raw = _raw(name)
        base = parse_problem(copy.deepcopy(raw), file="t.toml").tuning
        raw.setdefault("tuning", {})["target_modes"] = [1]
        same = parse_problem(raw, file="t.toml").tuning
        assert same == base and not same.multimode
    assert _problem({"target_modes": [1, 2]}).tuning.multimode


def test_more_target_modes_than_the_sensors_separate_is_a_design_goal_error():
    with pytest.raises(DesignGoalError, match="3 sensor"):
        tune_multimode(_problem({"target_modes": [1, 5]}), LOOP)


@pytest.fixture(scope="module")
def quick():
    """A short tuning of set-up B for modes 1, 2, 3 (few scenarios and rounds)."""
    pr = _problem({"target_modes": [1, 2, 3], "random_scenarios": 4, "adversarial_rounds": 2,
                   "adversarial_samples": 10, "heldout_scenarios": 20, "pareto_points": 4})
    return pr, tune_multimode(pr, LOOP, saturation=False)


def test_the_joint_design_damps_every_target_mode_and_keeps_the_floors(quick):
    pr, r = quick
    assert r.score.feasible
    z = r.score.evaluation.zeta
    # the objective is the worst weighted target damping, and it is what the record says
    assert r.score.objective == pytest.approx(z[:, :3].min(), abs=1e-12)
    np.testing.assert_allclose(r.worst_per_mode, z.min(axis=0))
    # each target mode five times its open-loop damping or more (0.22, 0.40, 0.66 %)
    assert (r.worst_per_mode[:3] > 5 * r.open_loop_worst[:3]).all()
    fl = r.design.floors
    live = np.isfinite(fl)
    assert (z[:, live] >= fl[live] - 1e-7).all()
    assert r.design.force_ratios(r.controller).max() <= 1 + 1e-7
    assert r.binding  # something holds the design where it is, and it is named


def test_the_full_eigenvalue_check_agrees_with_the_continuation(quick):
    _, r = quick
    assert r.full.stable and r.full.largest_pole_distance < 1e-7 and r.full.zeta_difference < 1e-6
    assert r.heldout["count"] == 20 and r.heldout["all_converged"]


def test_the_pareto_front_trades_mode_1_for_mode_2(quick):
    """Each point a solved design: along increasing ε on ζ₂ the best ζ₁ does not rise, the
    ends are the best of each mode alone, and the tuned design lies on or under it."""
    _, r = quick
    pts = r.pareto.points
    z1 = np.array([p.zeta1 for p in pts])
    z2 = np.array([p.zeta2 for p in pts])
    assert all(p.feasible for p in pts)
    assert np.all(np.diff(z2) > 0) and np.all(np.diff(z1) <= 1e-4)
    from ribbonopt.control.multimode.pareto import EPSILON_TOLERANCE

    for p in pts[1:-1]:
        assert p.zeta2 >= p.epsilon_zeta2 - EPSILON_TOLERANCE
    d1, d2 = r.pareto.design
    assert z1[0] >= d1 - 1e-4 and z2[-1] >= d2 - 1e-4
    # at the design's own ζ₂ the front offers at least its ζ₁ (interpolated between solved points)
    assert np.interp(d2, z2, z1) >= d1 - 1e-3


def test_the_file_follows_its_schema_and_reads_back(quick):
    jsonschema = pytest.importorskip("jsonschema")
    pr, r = quick
    js = json.loads(json.dumps(multimode_document(pr, r, LOOP)))
    jsonschema.validate(js, TUNING_SCHEMA)
    tc = TunedController.from_json(js, "tuning.json")
    assert tc.multimode == r.controller
    tc.check_problem(pr)
    # the single loop's required keys are not asked of a multimode file, and vice versa
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({k: v for k, v in js.items() if k != "controller"}, TUNING_SCHEMA)


@pytest.mark.parametrize("path, value, says", [
    (("controller", "channels", 0, "sign"), 0.5, "1 or -1"),
    (("controller", "channels", 1, "variant"), "pid", "velocity"),
    (("controller", "channels", 2, "gain_Ns_per_m"), True, "finite number"),
    (("controller", "channels", 0, "lowpass_hz"), 900.0, "Nyquist"),
    (("controller", "channels", 0, "modal_filter"), [1.0, "x", 2.0], "finite numbers"),
    (("controller", "channels"), [], "1 … 6 channels")])
def test_a_damaged_file_is_refused_naming_the_field(quick, path, value, says):
    pr, r = quick
    js = json.loads(json.dumps(multimode_document(pr, r, LOOP)))
    d = js
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value
    with pytest.raises(ProblemError, match=says) as e:
        TunedController.from_json(js, "tuning.json")
    assert str(path[-2]) in str(e.value) or "channels" in str(e.value)


def _on_binding_scenarios(js: dict) -> dict:
    """The file with its design record cut to the empty deck and each target mode's worst
    scenario: a file of the same design, which export re-verifies on those rows. Every row
    costs a full eigen-decomposition with vectors (0.25 s, 43 of them in this design);
    that every design scenario's poles are LAPACK's is the full check's test above."""
    z = np.array(js["zeta_per_scenario"])
    rows = sorted({0, *map(int, z[:, :3].argmin(axis=0))})
    return {**js, "design_scenarios": [js["design_scenarios"][i] for i in rows],
            "zeta_per_scenario": [js["zeta_per_scenario"][i] for i in rows],
            "frequency_hz_per_scenario": [js["frequency_hz_per_scenario"][i] for i in rows]}


def test_export_re_verifies_the_file_and_refuses_an_edited_gain(quick):
    from ribbonopt.codegen.verify import verified_choice

    pr, r = quick
    js = _on_binding_scenarios(json.loads(json.dumps(multimode_document(pr, r, LOOP))))
    choice = verified_choice(pr, TunedController.from_json(js, "tuning.json"))
    assert choice == Controller.of_modes(r.controller, choice.source)
    bad = copy.deepcopy(js)
    bad["controller"]["channels"][1]["gain_Ns_per_m"] *= 1.3
    with pytest.raises(ProblemError, match="re-verification|unstable"):
        verified_choice(pr, TunedController.from_json(bad, "tuning.json"))
    wrong = copy.deepcopy(js)
    wrong["controller"]["channels"][0]["gain_Ns_per_m"] = 1e9
    with pytest.raises(ProblemError, match="outside the problem's bounds"):
        verified_choice(pr, TunedController.from_json(wrong, "tuning.json"))


def test_a_shared_delay_is_one_delay(quick):
    pr, _ = quick
    pr2 = replace(pr, tuning=replace(pr.tuning, shared_delay=True, pareto_points=0, adversarial_rounds=0,
                                     heldout_scenarios=0))
    r = tune_multimode(pr2, LOOP, pareto=False, full_check=False)
    d = {c.delay_s for c in r.controller.channels}
    assert len(d) == 1
    assert r.score.feasible
    # one delay for 1.3, 2.5 and 3.9 Hz still damps all three (from the mean of the
    # channels' delays alone, the solve ended at zero gain; it is also started from each)
    assert (r.worst_per_mode[:3] > 5 * r.open_loop_worst[:3]).all()


@pytest.mark.slow
def test_the_study_runs_several_target_modes_end_to_end(tmp_path, capsys):
    """``ribbonopt study`` on the three-mode problem, figures on: the joint tuning, the
    simulation, the C package held against its twin and a report whose controller section
    is the typed controller's channels and each target mode's worst case, as tuning.json has them."""
    import json

    from ribbonopt.cli.main import main
    from ribbonopt.control.controller import read_tuned_controller
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.report.verdict_section import VERDICT_HEADING

    src = ROOT / "problems" / "tub_setup_b_three_modes.toml"
    rc = main(["study", str(src), "--results", str(tmp_path)])
    out, err = capsys.readouterr()
    assert rc in (0, 1) and "Traceback" not in err  # 1: the verdict says not comfortable
    summary = json.loads(next(tmp_path.glob("*/study/summary.json")).read_text())
    design = Path(summary["design_folder"])
    tc = read_tuned_controller(design / "tuning.json")[0]
    doc = tc.document
    assert doc["loop"]["kind"] == "multimode" and doc["loop"]["target_modes"] == [1, 2, 3]
    tune = summary["summary"]["tune"]
    targets = doc["loop"]["target_modes"]  # tuning.json's per-mode lists hold every mode
    assert tune["worst_case_zeta_per_target_mode"] == [doc["worst_case"]["per_mode"][m - 1] for m in targets]
    assert all(w > 5 * o for w, o in zip(tune["worst_case_zeta_per_target_mode"], tune["open_loop_zeta_per_target_mode"]))
    host = json.loads((design / "host_check.json").read_text())
    assert host["max_spool_difference"] <= 1e-12 and host["twin_steps"] == 20000
    report = next(tmp_path.glob("*/report.html")).read_text()
    assert "several target modes" in report and VERDICT_HEADING in report
    ctrl = tc.choice(load_problem(summary["design_file"]))
    for c in ctrl.channels:  # each channel's gain and delay, as the report prints them
        assert (f"<td>{c.mode}</td><td>{c.params.gains_Ns_per_m[0]:.0f}</td><td>{c.params.signs[0]:+.0f}</td>"
                f"<td>{1e3 * c.params.delay_s:.1f}</td>") in report, c
    for m in targets:
        assert f"<td>{m}</td><td>{100 * doc['worst_case']['open_loop_per_mode'][m - 1]:.2f} %</td>" \
               f"<td>{100 * doc['worst_case']['per_mode'][m - 1]:.2f} %</td>" in report, m
    assert (design / "damping_per_mode.png").is_file()


def test_a_decay_rate_objective_with_several_target_modes_is_refused_not_ignored(tmp_path, capsys):
    """The joint tuner maximises ζ; another ``[tuning] objective`` is refused before any
    work (exit 2, naming the key, the value and what is allowed), and with mode 1 alone
    the single loop takes it."""
    from ribbonopt.cli.main import main
    from ribbonopt.control.tuner.tuning import tuning_strategy

    problem = _problem({"target_modes": [1, 2], "objective": "worst_decay_rate"})
    with pytest.raises(ProblemError, match=r"t\.toml: \[tuning\.objective\] value 'worst_decay_rate'") as e:
        tuning_strategy(problem)
    assert "allowed: 'worst_zeta1'" in str(e.value)
    assert tuning_strategy(_problem({"objective": "worst_decay_rate"})).name == "single"
    assert tuning_strategy(_problem({"target_modes": [1, 2]})).name == "joint"
    path = tmp_path / "p.toml"
    text = (ROOT / "problems" / "tub_setup_b_three_modes.toml").read_text()
    path.write_text(text.replace("\n[tuning]\n", '\n[tuning]\nobjective = "worst_decay_rate"\n'), encoding="utf-8")
    rc = main(["tune", str(path), "--results", str(tmp_path), "--no-figures", "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "[tuning.objective]" in err and "Traceback" not in err
    assert not list(tmp_path.rglob("tuning.json"))


def test_every_tuning_strategy_is_written_and_summarised():
    """A strategy behind ``tune()`` needs the stage's writer, the CLI's summary and the
    sweep's quick options and metrics; the single loop honours every objective of the
    registry."""
    from ribbonopt.cli.tune_cmd import _SUMMARIES
    from ribbonopt.control.tuner.objectives import OBJECTIVES
    from ribbonopt.control.tuner.tuning import STRATEGIES
    from ribbonopt.stages.tune import _OUTPUTS
    from ribbonopt.study.sweep import _QUICK_TUNING, _TUNE_METRICS

    assert set(STRATEGIES) == set(_OUTPUTS) == set(_SUMMARIES) == set(_QUICK_TUNING) == set(_TUNE_METRICS) \
        == {"single", "joint"}
    assert set(STRATEGIES["single"].objectives) == set(OBJECTIVES)


def test_a_sweep_tunes_several_target_modes_with_the_joint_tuner():
    from ribbonopt.study.sweep import _metrics

    # the three-mode problem's muscles and filter bounds: on set-up B's own (600 N, the
    # [1, 30] Hz low-pass) this two-mode case ended at the open loop when BLAS ran on one
    # thread, as a sweep worker runs it (it passed with two)
    pr = _problem({"target_modes": [1, 2], "random_scenarios": 2, "adversarial_rounds": 0, "heldout_scenarios": 0,
                   "pareto_points": 0, "lowpass_bounds_hz": [1.0, 6.0]}, name="tub_setup_b_three_modes.toml")
    m = _metrics(pr, "tune", {})
    assert set(m) == {"worst_objective", "worst_case_zeta1", "worst_case_zeta2"}
    assert m["worst_objective"] == pytest.approx(min(m["worst_case_zeta1"], m["worst_case_zeta2"]), abs=1e-12)
    assert m["worst_objective"] > 0.02


def test_a_start_that_breaks_a_floor_is_restored_not_scaled_to_zero_gain(monkeypatch):
    """Each channel admissible alone, together they broke mode 7's floor, which sits at its
    open-loop damping (0.04 %, no slack): SLSQP from there went to zero gain and the tuner
    wrote an open loop (ζ = 0.22/0.40/0.66 %) as its design (lowpass_bounds_hz [1, 4.5],
    the centred pretension). Phase one moves the start's delays and low-passes at its gains
    until every floor holds; the joint solve goes on from there."""
    import ribbonopt.control.multimode.tuning as mt

    raw = _raw("tub_setup_b_three_modes.toml")
    raw["tuning"].update({"adversarial_rounds": 0, "heldout_scenarios": 0, "pareto_points": 0,
                          "lowpass_bounds_hz": [1.0, 4.5]})
    for a in raw["actuators"]:
        a["pretension_N"] = 964.0
    pr = parse_problem(raw, file="t.toml", default_name="t")
    seen = []
    real = mt.restore_floors

    def spy(P, start, *a, **k):
        sol = real(P, start, *a, **k)
        seen.append((P, start, sol))
        return sol

    monkeypatch.setattr(mt, "restore_floors", spy)
    r = tune_multimode(pr, LOOP, pareto=False, heldout=False, full_check=False)
    assert seen, "the joint start of this case breaks a floor: phase one must run"
    P, start, sol = seen[0]
    assert not P.score(start).feasible and P.score(sol.controller).feasible
    # at the start's gains (only delays and low-passes move), within their bounds
    np.testing.assert_allclose([c.gain_Ns_per_m for c in sol.controller.channels],
                               [c.gain_Ns_per_m for c in start.channels], rtol=1e-12)
    assert all(1.0 - 1e-9 <= c.lowpass_hz <= 4.5 + 1e-9 for c in sol.controller.channels)
    assert r.score.feasible
    assert (r.worst_per_mode[:3] > 5 * r.open_loop_worst[:3]).all()


def test_a_design_no_better_than_the_open_loop_is_refused_not_written():
    """Mode 4's floor at its open-loop damping (min_other_damping_percent 0.5 is above
    it: the floor is capped there) leaves no room: the best admissible design reached
    ζ₁ 0.222 % against 0.220 % open loop and was written as the tuned controller."""
    raw = _raw("tub_setup_b_three_modes.toml")
    raw["tuning"].update({"adversarial_rounds": 0, "heldout_scenarios": 0, "pareto_points": 0,
                          "min_other_damping_percent": 0.5})
    for a in raw["actuators"]:
        a["pretension_N"] = 600.0
    pr = parse_problem(raw, file="t.toml", default_name="t")
    with pytest.raises(DesignGoalError, match=r"beyond their open loop.*mode 4 at its floor.*min_other_damping_percent"):
        tune_multimode(pr, LOOP, pareto=False, heldout=False, full_check=False)
