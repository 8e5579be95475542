"""The comfort verdict: per load case of the design code, the goal, the peaks, the actuator's
limits; the exit status it sets; the report section and JSON that carry it.

The logic is tested on constructed simulation summaries (instant); one short ``simulate``
run shows the exit status with every file written; the full study's report is checked in
tests/test_study.py (slow).
"""

from __future__ import annotations

import json

import pytest

from report_check import check_report, section_headings
from ribbonopt.codes import CodeOptions
from ribbonopt.simulate.verdict import STROKE_RANGE_PCT, comfort_goal, study_verdict

from conftest import DEFAULT_PROBLEM, ROOT, undeclared_text


def _run(peak, *, fmin=200.0, fmax=600.0, flim=933.6, p=4.3, k=(8.4, 11.6)):
    return {"peak_acceleration_m_per_s2": peak, "max_rms_1s_m_per_s2": peak / 2, "comfort_class": "CL1",
            "within_model_range": True, "muscle_force_min_N": fmin, "muscle_force_max_N": fmax,
            "muscle_force_limit_N": flim, "min_force_N": 30.0, "pressure_max_bar": p, "pressure_limit_bar": 6.0,
            "contraction_range_pct": list(k)}


def _case(label, kind, pu, pc, **controlled):
    return {"problem": "p", "controller": "test", "case": label, "load": {"kind": kind},
            "runs": {"uncontrolled": _run(pu), "controlled": _run(pc, **controlled)}}


#: shaped like set-up A's study (docs/study.md quotes the real one): walk and run above CL2, the jump beyond
#: the muscles' force, pressure and stroke
STUDY_A = [_case("free", "free", 5.0, 5.0), _case("walk", "walk", 4.74, 1.46, fmin=25.0),
           _case("run", "run", 4.41, 3.01), _case("jump", "jump", 30.1, 23.0, fmin=0.0, fmax=1821.0, p=6.25,
                                                   k=(-1.8, 27.6)),
           _case("crowd_TC3", "crowd", 0.73, 0.06)]


def test_a_class_goal_is_a_half_open_band_and_a_limit_is_met_at_equality():
    g = comfort_goal(CodeOptions())  # bachmann_ammann: HiVoSS CL2 by default
    assert (g.limit_m_per_s2, g.name, g.source) == (1.0, "HiVoSS CL2", "design code")
    assert g.met_by(0.999) and not g.met_by(1.0)  # CL2 is 0.5 <= a < 1.0
    assert comfort_goal(CodeOptions(), "CL1").limit_m_per_s2 == 0.5
    lim = comfort_goal(CodeOptions(), 1.0)
    assert lim.met_by(1.0) and not lim.met_by(1.0001)
    assert comfort_goal(CodeOptions("setra"), "maximum").limit_m_per_s2 == 0.5
    # UK NA: a_lim = 1.0 k1 k2 k3 k4 within 0.5 … 2.0 m/s²; Young: EN 1990's 0.7 m/s²
    assert comfort_goal(CodeOptions("uk_na", uk_site_factors=(1.6, 1.6, 1.1, 1.0))).limit_m_per_s2 == 2.0
    assert comfort_goal(CodeOptions("uk_na", uk_site_factors=(0.6, 0.7, 0.7, 1.0))).limit_m_per_s2 == 0.5
    uk = comfort_goal(CodeOptions("uk_na", uk_site_factors=(1.2, 1.0, 1.0, 1.0)))
    assert uk.limit_m_per_s2 == pytest.approx(1.2) and uk.met_by(1.2)
    assert comfort_goal(CodeOptions("young")).limit_m_per_s2 == 0.7


def test_the_verdict_names_every_failing_case_and_why():
    v = study_verdict(STUDY_A, CodeOptions())
    assert not v.passes
    fails = v.failures()
    assert list(fails) == ["walk", "run", "jump"]
    # walking's 25 N dips under the force loop's 30 N floor but the muscle stays taut: comfort only
    assert fails["walk"] == ["controlled peak 1.46 m/s² not below 1 m/s² (HiVoSS CL2)"]
    jump = " ".join(fails["jump"])
    for words in ("1821 N above its 934 N maximum", "slack", "6.25 bar above its 6 bar", "27.6 % outside the stroke"):
        assert words in jump
    free = v.cases[0]
    assert free.meets_goal is None and free.passes  # 5 m/s² but no code load: only its actuator is judged
    assert [c.class_uncontrolled for c in v.cases[1:]] == ["CL4", "CL4", "CL4", "CL2"]
    assert [c.class_controlled for c in v.cases[1:]] == ["CL3", "CL4", "CL4", "CL1"]
    msg = v.message()
    assert msg.index("walk:") < msg.index("run:") < msg.index("jump:") and "crowd" not in msg
    # a goal of 5 m/s² passes walk and run, not the jump
    lax = study_verdict(STUDY_A, CodeOptions(), 5.0)
    assert list(lax.failures()) == ["jump"] and lax.failures()["jump"][0] == "controlled peak 23.00 m/s² above 5 m/s²"
    js = json.loads(json.dumps(v.to_json()))
    assert js["passes"] is False and js["goal"]["limit_m_per_s2"] == 1.0 and len(js["cases"]) == 5
    assert js["cases"][3]["actuator"]["within_pressure"] is False


@pytest.mark.parametrize("limit, value, words", [
    ("force", dict(fmax=934.0), "934 N above its 934 N"), ("force", dict(fmin=0.0), "slack"),
    ("pressure", dict(p=6.01), "6.01 bar above"), ("stroke", dict(k=(-5.1, 10.0)), "-5.1…10.0 % outside"),
    ("stroke", dict(k=(8.0, 25.1)), "8.0…25.1 % outside")])
def test_each_actuator_limit_fails_the_case_alone(limit, value, words):
    v = study_verdict([_case("crowd_TC3", "crowd", 0.7, 0.1, **value)], CodeOptions())
    c = v.cases[0]
    assert c.meets_goal and not c.passes
    assert {"force": c.actuator.within_force, "pressure": c.actuator.within_pressure,
            "stroke": c.actuator.within_stroke}[limit] is False
    assert words in v.message()
    inside = study_verdict([_case("c", "crowd", 0.7, 0.1, k=STROKE_RANGE_PCT, p=6.0, fmax=933.6, fmin=0.1)], CodeOptions())
    assert inside.passes  # the limits themselves are inside


@pytest.mark.parametrize("code, goal, refused", [
    ("bachmann_ammann", '"CL4"', True), ("bachmann_ammann", '"mean"', True), ("setra", '"mean"', False),
    ("uk_na", '"CL2"', True), ("young", "0.5", False), ("hivoss", "0", True), ("hivoss", "1.2", False),
    ("hivoss", "true", True)])
def test_the_goal_is_a_class_of_the_code_or_a_limit(tmp_path, capsys, code, goal, refused):
    from ribbonopt.cli.main import main

    text = DEFAULT_PROBLEM.read_text().replace("[simulation]\n", f'[simulation]\ndesign_code = "{code}"\n')
    p = tmp_path / "p.toml"
    p.write_text(text + f"\n[study]\ncomfort_goal = {goal}\n")
    rc = main(["model", str(p), "--results", str(tmp_path), "--json"])
    err = capsys.readouterr().err
    if refused:
        assert rc == 2 and "study.comfort_goal" in err and "Traceback" not in err
    else:
        assert rc == 0, err


def test_the_goal_leaves_the_tuning_valid(default_problem, tmp_path):
    from ribbonopt.problem.hashing import problem_hash
    from ribbonopt.problem.loader import load_problem

    p = tmp_path / "p.toml"
    p.write_text(DEFAULT_PROBLEM.read_text() + "\n[study]\ncomfort_goal = 1.5\n")
    assert problem_hash(load_problem(p)) == problem_hash(default_problem)


def _results_with(folder, summaries):
    from ribbonopt.io.atomic import save_figure, write_json
    from ribbonopt.report.simulation_figures import comfort_figure

    write_json(folder / "simulation" / "summary.json", {"problem": "tub_setup_a", "cases": summaries})
    save_figure(folder / "simulation" / "comfort_summary.png", comfort_figure(summaries))


def test_the_report_opens_with_the_verdict_and_holds_together(default_problem, tmp_path):
    from ribbonopt.report.design_report import design_report

    folder = tmp_path / "tub_setup_a"
    _results_with(folder, STUDY_A)
    html = design_report(default_problem, folder)
    assert section_headings(html)[:2] == ["Verdict: is the bridge comfortable?", "The bridge and its model"]
    verdict = html[:html.index("<h2>The bridge")]
    for words in ("bachmann_ammann", "Bachmann &amp; Ammann (1987) loads, HiVoSS (2008) comfort classes",
                  "below 1 m/s² (HiVoSS CL2", "Not met</b> in 3 of 5 cases", "<td>FAIL</td>", "<td>pass</td>",
                  "0–1821 of 934 ✗", "6.25 of 6 ✗", "-1.8–27.6 of -5–25 ✗"):
        assert words in verdict, words
    assert verdict.count("<td>FAIL</td>") == 3 and verdict.count("<td>pass</td>") == 2
    assert check_report(html, folder) == []
    # and a report that met its goal says so
    _results_with(folder, STUDY_A[-1:])
    assert "Met</b> in all 1 cases" in design_report(default_problem, folder)


def test_without_declared_uncertainty_the_table_says_so_rather_than_leaving_blanks(default_problem, tmp_path):
    from ribbonopt.report.design_report import design_report

    folder = tmp_path / "tub_setup_a"
    _results_with(folder, STUDY_A)
    verdict = design_report(default_problem, folder).split("<h2>The bridge")[0]
    assert verdict.count("<td>no declared uncertainty</td>") == len(STUDY_A)
    assert study_verdict(STUDY_A, CodeOptions()).to_json()["uncertainty"] == "no declared uncertainty"


def test_the_worst_vertex_decides_the_goal_the_classes_and_the_actuator(fitted_problem):
    """On a constructed record (instant): ranges, envelope and worst vertex as the verdict reads them."""
    from ribbonopt.control.plant.variants import PlantVariant
    from ribbonopt.simulate.uncertainty import uncertainty_record

    pr = _with_prestress_range(fitted_problem, 0.2)
    model = _case("walk", "walk", 4.2, 0.9)
    soft = {"uncontrolled": _run(3.2), "controlled": _run(1.3, fmax=950.0)}
    stiff = {"uncontrolled": _run(3.9), "controlled": _run(0.7, p=4.9)}
    unc = uncertainty_record(pr, model["runs"], [(PlantVariant(240e3), soft, 1.29), (PlantVariant(360e3), stiff, 1.39)])
    assert unc["peak_range_uncontrolled_m_per_s2"] == [3.2, 4.2] and unc["peak_range_controlled_m_per_s2"] == [0.7, 1.3]
    assert unc["worst_vertex"] == "prestress 240 kN" and unc["covers"] == "prestress 240–360 kN (2 vertices and the model)"
    v = study_verdict([{**model, "uncertainty": unc}], CodeOptions())
    c = v.cases[0]
    assert (c.meets_goal, c.class_controlled, c.worst_vertex) == (False, "CL3", "prestress 240 kN")  # 1.3, not 0.9
    assert not c.actuator.within_force and c.actuator.force_max_N == 950.0  # the soft bridge's muscle
    assert "controlled peak 1.30 m/s² (model 0.90; prestress 240 kN) not below 1 m/s²" in v.message()
    assert v.uncertainty_text == "prestress 240–360 kN (2 vertices and the model)"
    # nothing of the bridge declared, the loop's box declared: said, and not simulated
    import dataclasses

    loop = dataclasses.replace(fitted_problem, tuning=dataclasses.replace(fitted_problem.tuning,
                                                                          actuator_gain_range=(0.8, 1.2)))
    from ribbonopt.simulate.uncertainty import not_simulated, simulated_variants

    assert simulated_variants(loop) == [] and not_simulated(loop) == ["actuator gain"]
    from types import SimpleNamespace

    from ribbonopt.simulate.uncertainty import VertexRuns

    rec = VertexRuns(SimpleNamespace(problem=loop), []).record(SimpleNamespace(label="walk"), model["runs"])
    assert rec == {"covers": "", "vertices": [], "not_simulated": ["actuator gain"]}
    lv = study_verdict([{**model, "uncertainty": rec}], CodeOptions())
    assert lv.cases[0].peak_range_controlled_m_per_s2 is None and lv.cases[0].meets_goal  # the model's 0.9
    assert lv.uncertainty_text == ("no declared uncertainty of the bridge; declared and not simulated (the tuner's "
                                   "linear certificates cover them): actuator gain")
    assert VertexRuns(SimpleNamespace(problem=fitted_problem), []).record(None, model["runs"]) is None
    # asked not to run the declared vertices (simulate --nominal-only): said, not taken for "none declared"
    rec = VertexRuns(SimpleNamespace(problem=pr), [], skipped="prestress 240–360 kN").record(None, model["runs"])
    sv = study_verdict([{**model, "uncertainty": rec}], CodeOptions())
    assert sv.uncertainty_text == "the model only: prestress 240–360 kN declared, its vertices not simulated (--nominal-only)"
    from ribbonopt.report.verdict_section import verdict_section

    assert "<td>not simulated (--nominal-only)</td>" in verdict_section(sv)[1]
    assert simulated_variants(pr) == [PlantVariant(240e3), PlantVariant(360e3)]


def _with_prestress_range(problem, fraction):
    import dataclasses

    P = problem.bridge.prestress_N
    return dataclasses.replace(problem, tuning=dataclasses.replace(
        problem.tuning, prestress_range_N=(P * (1 - fraction), P * (1 + fraction))))


@pytest.mark.slow  # 14 s: four vertex bridges, each plant built and its loops compiled (cached) afresh
def test_a_declared_prestress_range_gives_peak_ranges_that_widen_with_it_and_the_worst_vertex_decides(
        fitted_problem, tmp_path):
    """A walker on the spot at midspan, pacing at the model's f1: the model's bridge is at
    resonance, a vertex's is not (tension stiffens the ribbon, so f1 rises with the
    prestress), and a wider range detunes further, so the uncontrolled peak is the
    model's at the top of the range and the wider range's vertices lie below the
    narrower one's. The goal is held to the worst vertex, the actuator to every run's
    extremes. (Each vertex compiles its loops once: the build cache keeps them.) The problem
    as fitted: the shipped file's own declared intervals would add their vertices."""
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.report.verdict_section import verdict_section
    from ribbonopt.simulate.loads import LoadCase
    from ribbonopt.stages.simulate import write_simulations

    from ribbonopt.control.controller import Controller
    from test_simulate import DESIGN

    f1 = float(analyse_model(fitted_problem).modes.frequencies_hz[0])
    case = LoadCase("walk", 8.0, pacing_hz=f1, speed_m_per_s=0.0, position_m=6.52, name="walk_at_f1")
    said, out = [], {}
    for frac in (0.1, 0.2):
        ranged = _with_prestress_range(fitted_problem, frac)
        [s] = write_simulations(ranged, tmp_path / str(frac), [case], Controller.single_loop(DESIGN, ranged, source="test"),
                                "test", figures=False, noise_rms_m_per_s2=0.0, progress=said.append)
        out[frac] = s
    for frac, s in out.items():
        unc, nominal = s["uncertainty"], s["runs"]
        rows = unc["vertices"]
        P = [r["variant"]["prestress_N"] for r in rows]
        assert P == pytest.approx([300e3 * (1 - frac), 300e3 * (1 + frac)])
        assert rows[0]["f1_hz"] < f1 < rows[1]["f1_hz"]  # stiffer with more tension
        pu = nominal["uncontrolled"]["peak_acceleration_m_per_s2"]
        assert all(r["peak_uncontrolled_m_per_s2"] < pu for r in rows)  # detuned from the pacing
        for run in ("uncontrolled", "controlled"):
            peaks = [nominal[run]["peak_acceleration_m_per_s2"]] + [r[f"peak_{run}_m_per_s2"] for r in rows]
            assert unc[f"peak_range_{run}_m_per_s2"] == [min(peaks), max(peaks)]
        assert unc["covers"] == f"prestress {300 * (1 - frac):g}–{300 * (1 + frac):g} kN (2 vertices and the model)"
        env = unc["controlled_actuator_envelope"]
        assert env["muscle_force_max_N"] == max([nominal["controlled"]["muscle_force_max_N"]]
                                                + [r["controlled_actuator"]["muscle_force_max_N"] for r in rows])
    narrow = [r["peak_uncontrolled_m_per_s2"] for r in out[0.1]["uncertainty"]["vertices"]]
    wide = [r["peak_uncontrolled_m_per_s2"] for r in out[0.2]["uncertainty"]["vertices"]]
    assert max(wide) < min(narrow)  # every wide vertex further from resonance than every narrow one
    assert out[0.2]["uncertainty"]["peak_range_uncontrolled_m_per_s2"][0] < \
        out[0.1]["uncertainty"]["peak_range_uncontrolled_m_per_s2"][0]
    assert sum("vertex 2 of 2 of the declared uncertainty (prestress 360 kN)" in s for s in said) == 1

    # a goal the model meets and the worst vertex does not fails the case, naming the vertex
    s = out[0.1]  # the controller, tuned at the model's f1, does worse on the softer bridge
    pc, worst = s["runs"]["controlled"]["peak_acceleration_m_per_s2"], s["uncertainty"]["peak_range_controlled_m_per_s2"][1]
    assert worst > pc
    v = study_verdict([s], CodeOptions(), (pc + worst) / 2)
    c = v.cases[0]
    assert c.meets_goal is False and c.worst_peak_controlled_m_per_s2 == worst
    assert f"controlled peak {worst:.2f} m/s² (model {pc:.2f}; {s['uncertainty']['worst_vertex']})" in v.message()
    assert v.to_json()["judged_on"].startswith("the worst of the model and every vertex")
    html = verdict_section(v)[1]
    ru, rc = s["uncertainty"]["peak_range_uncontrolled_m_per_s2"], s["uncertainty"]["peak_range_controlled_m_per_s2"]
    assert f"<td>{ru[0]:.2f}–{ru[1]:.2f} → {rc[0]:.2f}–{rc[1]:.2f}</td>" in html and "prestress 270–330 kN" in html
    assert study_verdict([s], CodeOptions(), worst).cases[0].meets_goal  # a limit is met at equality


def test_the_report_check_finds_what_is_broken(tmp_path):
    bad = ("<figure><img alt='x' src='data:image/png;base64,AAAA'></figure><img alt='y' src='gone.png'>"
           "<a href='missing.html'>m</a><a href='https://example.org'>e</a>")
    found = check_report(bad, tmp_path)
    assert any("not a whole PNG" in f for f in found) and any("'gone.png' does not resolve" in f for f in found)
    assert any("'missing.html' does not resolve" in f for f in found) and "a figure without a caption" in found
    assert "an image outside a figure" in found and not any("example.org" in f for f in found)


def test_simulate_exits_1_naming_the_case_after_writing_everything(tmp_path, capsys, fitted_problem):
    """The goal decides: the same run exits 1 under 0.05 m/s² and 0 under 9 m/s²."""
    from ribbonopt.cli.main import main
    from ribbonopt.control.loop.structure import ControllerParams

    from tuning_files import tuning_json

    t = tmp_path / "t.json"
    params = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
    t.write_text(json.dumps(tuning_json(fitted_problem, params)))
    for goal, status in ((0.05, 1), (9.0, 0)):
        p = tmp_path / f"goal_{goal:g}" / "tub_setup_a.toml"
        p.parent.mkdir()
        p.write_text(undeclared_text() + f"\n[study]\ncomfort_goal = {goal}\n")  # the model's bridge alone
        out = tmp_path / f"out_{goal:g}"
        rc = main(["simulate", str(p), "--load", "walk", "--duration", "3", "--no-noise", "--controller", str(t),
                   "--results", str(out), "--json"])
        cap = capsys.readouterr()
        js = json.loads(cap.out)
        assert rc == status, cap.err
        assert list(js)[0] == "verdict" and js["verdict"]["goal"]["limit_m_per_s2"] == goal
        d = out / "tub_setup_a" / "simulation" / "walk"
        for f in ("simulation.json", "timeseries.npz", "acceleration.png", "spectrum.png", "actuator.png"):
            assert (d / f).is_file(), f
        if status:
            peak = js["runs"]["controlled"]["peak_acceleration_m_per_s2"]
            assert f"design goal not met (everything is written): walk: controlled peak {peak:.2f} m/s² above " \
                   "0.05 m/s²" in cap.err
        else:
            assert "design goal" not in cap.err


def test_simulate_nominal_only_says_the_declared_vertices_were_not_simulated(tmp_path, capsys):
    from ribbonopt.cli.main import main

    p = tmp_path / "ranged.toml"
    p.write_text(undeclared_text() + "\n[tuning]\nprestress_range_N = [270000, 330000]\n\n[controller]\n"
                 "gain_Ns_per_m = 6800.0\ndelay_s = 0.157\nvariant = \"acceleration\"\nlowpass_hz = 1.0\nsign = -1\n")
    rc = main(["simulate", str(p), "--load", "free", "--duration", "2", "--no-figures", "--no-noise", "--nominal-only",
               "--results", str(tmp_path), "--json"])
    js = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert js["verdict"]["uncertainty"] == ("the model only: prestress 270–330 kN declared, its vertices not simulated "
                                            "(--nominal-only)")
    assert js["uncertainty"] == {"covers": "", "vertices": [], "not_simulated": [], "skipped": "prestress 270–330 kN"}


def test_every_exit_status_main_returns_is_documented():
    """docs/cli.md's table (ribbonopt.cli.reference) lists exactly the statuses the CLI returns."""
    import ast
    import re

    from ribbonopt.cli.reference import EXIT_STATUSES

    documented = {int(m) for m in re.findall(r"^\| (\d+) \|", "\n".join(EXIT_STATUSES), re.M)}
    returned = set()
    for f in (ROOT / "ribbonopt" / "cli").glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Return) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, int) \
                    and not isinstance(node.value.value, bool):
                returned.add(node.value.value)
    assert documented == {0, 1, 2, 3, 130}
    assert returned <= documented, returned - documented
    assert "exit statuses" in (ROOT / "docs" / "cli.md").read_text().lower()
