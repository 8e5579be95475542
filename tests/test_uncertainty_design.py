"""A design over a declared box of loop uncertainty, end to end (slow): every held-out
draw and every design scenario at every corner keeps all floors by LAPACK, the nominal
margins cover the box, export re-verifies the corner rows, and docs/control.md's
trade-off table is what its command prints."""

from __future__ import annotations

import json

import numpy as np

import pytest

from conftest import ROOT, undeclared_text

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def boxed(tmp_path_factory):
    from ribbonopt.cli.main import main

    d = tmp_path_factory.mktemp("box")
    prob = d / "box.toml"
    prob.write_text(undeclared_text(ROOT / "problems" / "tub_setup_a.toml")
                    + "\n[tuning]\nextra_loop_delay_ms = [-5, 10]\nactuator_gain_range = [0.8, 1.2]\n")
    assert main(["tune", str(prob), "--results", str(d), "--no-figures"]) == 0
    return d, prob, json.loads((d / "tub_setup_a" / "tuning.json").read_text())


def test_every_corner_and_every_heldout_draw_keeps_the_floors(boxed):
    _, _, js = boxed
    unc = js["uncertainty"]
    assert unc["extra_loop_delay_ms"] == [-5.0, 10.0] and len(unc["corners"]) == 8
    bc = unc["box_check"]
    assert bc["all_floors_hold"] and bc["max_spectral_radius"] < 1 and bc["max_tracking_mismatch"] < 1e-6
    assert bc["checks"] == 8 * sum(1 for s in js["design_scenarios"] if "gain_factor" not in s)
    assert js["heldout"]["all_constraints_hold"]
    assert bc["worst_zeta1"] >= js["worst_case_zeta1"] - 0.0005  # the reported worst case is over the box


def test_the_nominal_margins_cover_the_declared_box(boxed):
    tol = boxed[2]["margins"]["tolerated"]
    assert tol["extra_delay_ms"] is None or tol["extra_delay_ms"] >= 10.0 - 1.0  # the scan's 1 ms
    assert tol["less_delay_ms"] is None or tol["less_delay_ms"] >= 5.0 - 1.0
    assert tol["gain_up_factor"] is None or tol["gain_up_factor"] >= 1.2 / 1.03
    assert tol["gain_down_factor"] is None or tol["gain_down_factor"] <= 0.8 * 1.03


def test_export_reverifies_the_rows_at_corners(boxed, capsys):
    from ribbonopt.cli.main import main

    d, prob, js = boxed
    corners = [s for s in js["design_scenarios"] if "gain_factor" in s]
    assert corners
    assert main(["export", str(prob), "--results", str(d), "--no-compile-check"]) == 0
    # the same file with one corner row's gain factor changed is refused
    t = d / "tub_setup_a" / "tuning.json"
    bad = json.loads(t.read_text())
    i = next(i for i, s in enumerate(bad["design_scenarios"]) if "gain_factor" in s)
    bad["design_scenarios"][i]["gain_factor"] *= 1.1
    other = d / "tampered.json"
    other.write_text(json.dumps(bad))
    capsys.readouterr()
    rc = main(["export", str(prob), "--tuning", str(other), "--out", str(d / "pkg2"), "--no-compile-check"])
    assert rc == 2 and "re-verification" in capsys.readouterr().err


def test_docs_trade_off_table_is_what_the_command_prints():
    from ribbonopt.report.robustness_tradeoff import markdown_table, tradeoff_rows

    table = markdown_table(tradeoff_rows(str(ROOT / "problems" / "tub_setup_a.toml")))
    assert table in (ROOT / "docs" / "control.md").read_text(encoding="utf-8"), \
        "docs/control.md's trade-off is stale: python -m ribbonopt.report.robustness_tradeoff"


#: the box docs/control.md quotes figures for ("The plant")
PLANT_BOX = ("\n[tuning]\nprestress_range_N = [270000, 330000]\nmass_scale_range = [0.95, 1.05]\n"
             "force_loop_time_scale = [0.8, 1.5]\nsample_jitter_ms = 0.2\n")


@pytest.fixture(scope="module")
def plant_boxed(tmp_path_factory):
    from ribbonopt.cli.main import main

    d = tmp_path_factory.mktemp("plantbox")
    prob = d / "plants.toml"
    prob.write_text(undeclared_text(ROOT / "problems" / "tub_setup_a.toml") + PLANT_BOX)
    assert main(["tune", str(prob), "--results", str(d), "--no-figures"]) == 0
    return d, prob, json.loads((d / "tub_setup_a" / "tuning.json").read_text())


def test_every_design_scenario_on_every_vertex_of_the_plant_box_keeps_the_floors_by_lapack(plant_boxed):
    """The tuner's product check runs the continuation on every (scenario, vertex) and
    LAPACK on the least-margin dozen; here LAPACK closes every one of them."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.control.checks.certify import verify_design
    from ribbonopt.control.plant.variants import plant_variants
    from ribbonopt.control.controller import read_tuned_controller
    from ribbonopt.control.loop.directions import loop_directions as _directions
    from ribbonopt.model.analysis import build_chain
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.problem.schema import PedestrianScenario

    d, prob, js = plant_boxed
    unc = js["uncertainty"]
    pc = unc["plant_check"]
    assert len(unc["plant_variants"]) == 16 and pc["all_floors_hold"] and pc["max_tracking_mismatch"] < 1e-6
    # docs/control.md's figures for this box, at the two decimals it prints
    assert 100 * js["worst_case_zeta1"] == pytest.approx(2.98, abs=0.005) and pc["checks"] == 864
    assert 100 * js["heldout"]["worst_zeta1"] == pytest.approx(3.25, abs=0.005)
    # between the vertices: the searches from the worst vertex rows find no broken floor
    inside = pc["interior_search"]
    assert inside["margin"]["worst_margin_other_modes"] >= -1e-6 and inside["margin"]["starts"] == 3
    assert inside["zeta1"]["worst_zeta1"] >= js["worst_case_zeta1"] - 0.0005
    assert js["heldout"]["all_constraints_hold"] and js["jitter_margin"]["declared_jitter_covered"]
    assert pc["worst_zeta1"] >= js["worst_case_zeta1"] - 0.0005  # the reported worst case is over the box
    problem = load_problem(prob)
    params = read_tuned_controller(d / "tub_setup_a" / "tuning.json")[0].params
    nominal = [PedestrianScenario(s["name"], tuple(s["masses_kg"]), tuple(s["positions_m"]))
               for s in js["design_scenarios"] if " @ " not in s["name"]]
    vs = plant_variants(problem.tuning, problem.bridge)
    ch = build_chain(problem)
    pl = build_plants(problem, [s for s in nominal for _ in vs], equivalent_loop(problem).equivalent, 1e-3,
                      chain=ch, directions=_directions(problem, ch, 0, 0), variants=vs * len(nominal))
    v = verify_design(list(pl.sampled), params, (0,))
    floors = np.array(js["mode_floors"])
    live = pl.bank.other_modes
    assert v.spectral_radius.max() < 1 and v.max_mismatch < 1e-6
    assert np.where(live, v.zeta - floors[None, :], np.inf).min() >= -1e-6
    assert v.zeta[:, 0].min() >= js["worst_case_zeta1"] - 0.0005


def test_export_reverifies_the_rows_on_other_plants(plant_boxed, capsys):
    from ribbonopt.cli.main import main

    d, prob, js = plant_boxed
    rows = [s for s in js["design_scenarios"] if "prestress_N" in s or "force_loop_time_scale" in s]
    assert rows
    assert main(["export", str(prob), "--results", str(d), "--no-compile-check"]) == 0
    t = d / "tub_setup_a" / "tuning.json"
    bad = json.loads(t.read_text())
    i = next(i for i, s in enumerate(bad["design_scenarios"]) if "prestress_N" in s)
    bad["design_scenarios"][i]["prestress_N"] *= 0.7  # another plant than the row's record
    other = d / "tampered.json"
    other.write_text(json.dumps(bad))
    capsys.readouterr()
    rc = main(["export", str(prob), "--tuning", str(other), "--out", str(d / "pkg2"), "--no-compile-check"])
    assert rc == 2 and "re-verification" in capsys.readouterr().err
