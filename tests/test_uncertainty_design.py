"""A design over a declared box of loop uncertainty, end to end (slow): every held-out
draw and every design scenario at every corner keeps all floors by LAPACK, the nominal
margins cover the box, export re-verifies the corner rows, and docs/control.md's
trade-off table is what its command prints."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def boxed(tmp_path_factory):
    from ribbonopt.cli.main import main

    d = tmp_path_factory.mktemp("box")
    prob = d / "box.toml"
    prob.write_text((ROOT / "problems" / "tub_setup_a.toml").read_text()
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
