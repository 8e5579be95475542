"""`ribbonopt study` on a bridge given by its modes with an inertial actuator (issue 40).

The generic footbridge end to end (model → tune → simulate → export → report; no records,
so no identification, and no force loop for a proof mass, both said):
its report answers the comfort question under HiVoSS for TC1–TC3, in the time
simulation's verdict (limits acting) and in steady state. The fast test tunes with few
scenarios and no certificates and simulates 2 s; the slow one runs the shipped file.
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GENERIC = ROOT / "problems" / "generic_steel_footbridge.toml"

QUICK_TUNING = """
[tuning]
random_scenarios = 2
adversarial_rounds = 1
adversarial_samples = 4
heldout_scenarios = 0
variant = "velocity"
seed = 3
"""


def _text(report: Path) -> str:
    s = re.sub(r"<img[^>]*>|<style.*?</style>", " ", report.read_text(), flags=re.S)
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", s)).split())


def _check_answer(folder: Path, res) -> None:
    """What the report must say: every class's verdict, the steady state, the skipped stages."""
    cases = {c.case: c for c in res.verdict.cases}
    assert {"crowd_TC1", "crowd_TC2", "crowd_TC3", "walk_hivoss", "free"} == set(cases)
    assert res.stages["actuator"]["status"] == "skipped"
    assert (folder / "controller" / "manifest.json").is_file()
    check = json.loads((folder / "host_check.json").read_text())  # the C package against its twin
    assert check["max_command_difference_N"] == 0.0 and check["twin_steps"] == 20000
    text = _text(folder / "report.html")
    assert "Verdict: is the bridge comfortable?" in text
    for tc in ("TC1", "TC2", "TC3"):
        c = cases[f"crowd_{tc}"]
        assert c.judged and c.meets_goal is not None
        row = re.search(rf"crowd_{tc} 1 ([0-9.]+) ([0-9.]+) no declared uncertainty (CL\d) → (CL\d)", text)
        assert row, f"the verdict row of {tc}"
        assert float(row[2]) == pytest.approx(c.peak_controlled_m_per_s2, abs=0.005)
        assert row[4] == c.class_controlled
        # the steady state of the same class: persons, load frequency, both peaks with their classes
        assert re.search(rf"{tc} [0-9.]+ [0-9.]+ [0-9.]+ \(CL\d\) [0-9.]+ \(CL\d\)", text), f"steady state of {tc}"
    assert "HiVoSS traffic classes TC1–TC3 in steady state" in text
    assert "max command difference 0 N" in text
    # the design table says which stroke the tuner held at the design response and why
    assert re.search(r"stroke at the design response [0-9.]+ of 52\.5 mm held \(\d+ %\); held at the stroke "
                     r"limiter's start: 70 % of the 75 mm stroke", text), "the stroke held"


def test_the_generic_footbridge_s_study_answers_hivoss_tc1_to_tc3(tmp_path, monkeypatch):
    """Fast representative: the generic footbridge with a small tuning (no certificates)
    and 2 s load cases, end to end; the classes' crowds are ordered as HiVoSS loads them
    (TC3's denser crowd drives the deck harder than TC1's) and the proof mass stays inside
    its stroke in them, so the verdict is the comfort goal's."""
    from ribbonopt.stages import tune as tune_stage
    from ribbonopt.study.pipeline import run_study

    real = tune_stage.write_tuning
    monkeypatch.setattr(tune_stage, "write_tuning", lambda *a, **k: real(*a, **{**k, "certify": False}))
    text = GENERIC.read_text().replace("#:schema ../docs", f"#:schema {ROOT}/docs")
    text = text.replace('design_code = "hivoss"', 'design_code = "hivoss"\nduration_s = 2.0') + QUICK_TUNING
    path = tmp_path / "generic_steel_footbridge.toml"
    path.write_text(text)
    res = run_study(str(path), str(tmp_path / "results"), figures=False)
    folder = tmp_path / "results" / "generic_steel_footbridge"
    _check_answer(folder, res)
    cases = {c.case: c for c in res.verdict.cases}
    assert cases["crowd_TC3"].peak_uncontrolled_m_per_s2 > cases["crowd_TC1"].peak_uncontrolled_m_per_s2
    for tc in ("TC1", "TC2", "TC3"):
        c = cases[f"crowd_{tc}"]
        assert c.actuator.within and c.passes == c.meets_goal
    summary = json.loads((folder / "study" / "summary.json").read_text())
    assert summary["stages"]["tune"]["status"] == "computed"
    again = run_study(str(path), str(tmp_path / "results"), figures=False)  # resumable: nothing recomputed
    assert {k: v["status"] for k, v in again.stages.items()} == {
        "model": "cached", "actuator": "skipped", "tune": "cached", "simulate": "cached", "export": "cached",
        "report": "cached"}


@pytest.mark.slow
def test_the_shipped_generic_footbridge_study_runs_end_to_end(tmp_path, capsys):
    """The shipped file through the CLI (full tuning with its certificates, the code's
    40 s cases): exit 1 as the goal or a limit is missed, and the report's answer for
    TC1–TC3 (docs/modal-bridge.md quotes it)."""
    from ribbonopt.cli.main import main

    rc = main(["study", str(GENERIC), "--results", str(tmp_path), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == (0 if out["verdict"]["passes"] else 1)
    from ribbonopt.study.pipeline import StudyResult
    from ribbonopt.simulate.verdict import study_verdict
    from ribbonopt.simulate.artefact import read_simulation_summary
    from ribbonopt.problem.loader import load_problem

    folder = tmp_path / "generic_steel_footbridge"
    pr = load_problem(GENERIC)
    sim = read_simulation_summary(folder)
    res = StudyResult(pr.name, folder, stages=out["stages"],
                      verdict=study_verdict(list(sim.cases.values()), pr.simulation.code_options()))
    _check_answer(folder, res)
    c3 = {c.case: c for c in res.verdict.cases}["crowd_TC3"]
    # TC3 needs more stroke than one 30 kg shaker has (the linear loop's steady state: 109 mm);
    # the stroke limiter keeps the mass off its stops and the deck calmer than uncontrolled
    assert c3.actuator.within_stroke and c3.peak_controlled_m_per_s2 < c3.peak_uncontrolled_m_per_s2


def test_a_modal_bridge_with_muscle_pairs_is_refused_before_anything_is_written(tmp_path, capsys):
    from ribbonopt.cli.main import main

    from ribbonopt.model.modal_export import modal_problem_text
    from ribbonopt.problem.loader import load_problem

    path = tmp_path / "muscles_on_modes.toml"
    path.write_text(modal_problem_text(load_problem(ROOT / "problems" / "tub_setup_a.toml"), actuator="muscle_pair"))
    rc = main(["study", str(path), "--results", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and "[actuator.kind]" in err and "inertial" in err and "Traceback" not in err
    assert not any(tmp_path.rglob("*.json"))
