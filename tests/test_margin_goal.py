"""Margins as a design goal (`[tuning] min_delay_margin_ms`, `min_gain_margin`): read and
refused like every key, held by the tuner at its margin corners, checked by LAPACK and on
the held-out scenarios, and an unreachable goal is exit 1 naming the mode that binds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ROOT, force_loop, undeclared_text
from margin_lapack import assert_margins_where_lapack_crosses

#: A small problem on set-up A's bridge: one walker at most, few random and held-out
#: scenarios; its design without a goal bears +0.4 ms and gain × 1.01 (mode 5 binds).
SMALL = ("\n[tuning]\nmax_pedestrians = 1\nrandom_scenarios = 2\nheldout_scenarios = 10\n"
         "adversarial_samples = 8\n")


def _small_problem(tmp_path, extra: str):
    text = undeclared_text(ROOT / "problems" / "tub_setup_a.toml")  # the model as fitted
    text = text.split("[[scenarios]]")[0] + text[text.index("[simulation]"):]  # the file's own scenarios left out
    text = text.replace("#:schema ../docs/", f"#:schema {ROOT}/docs/")
    p = tmp_path / "small.toml"
    p.write_text(text + SMALL + extra, encoding="utf-8")
    return p


@pytest.mark.parametrize("line, key", [
    ("min_delay_margin_ms = -1", "min_delay_margin_ms"),
    ("min_delay_margin_ms = 80", "min_delay_margin_ms"),  # beyond the margins' scan: cannot be checked
    ("min_delay_margin_ms = 'ten'", "min_delay_margin_ms"),
    ("min_gain_margin = 0.9", "min_gain_margin"),
    ("min_gain_margin = 11", "min_gain_margin"),
])
def test_bad_goals_are_refused_naming_the_key(tmp_path, capsys, line, key):
    from ribbonopt.cli.main import main

    p = _small_problem(tmp_path, line + "\n")
    assert main(["tune", str(p), "--results", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"tuning.{key}" in err and "small.toml" in err and "Traceback" not in err


def test_the_joint_tuner_refuses_a_goal(tmp_path, capsys):
    from ribbonopt.cli.main import main

    text = (ROOT / "problems" / "tub_setup_b_three_modes.toml").read_text(encoding="utf-8")
    text = text.replace("#:schema ../docs/", f"#:schema {ROOT}/docs/")
    p = tmp_path / "three.toml"
    p.write_text(text.replace("[tuning]\n", "[tuning]\nmin_gain_margin = 1.3\n", 1), encoding="utf-8")
    assert main(["tune", str(p), "--results", str(tmp_path)]) == 2
    assert "tuning.min_gain_margin" in capsys.readouterr().err


def test_margin_corners_step_to_the_goal_and_leave_the_boxs_corners_out():
    from ribbonopt.control.plant.uncertainty import MARGIN_DELAY_STEP_S, MARGIN_GAIN_STEP, margin_corners
    from ribbonopt.problem.schema import TuningSpec

    c = margin_corners(TuningSpec(min_delay_margin_s=0.0195, min_gain_margin=1.3))
    ks = [k for k, g in c if g == 1.0]
    gs = [g for k, g in c if k == 0]
    assert ks[-1] == 20 and np.all(np.diff([0] + ks) <= MARGIN_DELAY_STEP_S / 1e-3)  # rounded up, 4 ms apart
    assert gs[-1] == pytest.approx(1.3) and np.all(np.diff(np.log([1.0] + gs)) <= np.log(MARGIN_GAIN_STEP) + 1e-12)
    boxed = margin_corners(TuningSpec(min_delay_margin_s=0.02, min_gain_margin=1.3, extra_loop_delay_s=(0.0, 0.02),
                                      actuator_gain_range=(1.0, 1.3)))
    assert (20, 1.0) not in boxed and (0, 1.3) not in boxed and (16, 1.0) in boxed
    assert margin_corners(TuningSpec()) == []


@pytest.fixture(scope="module")
def met(tmp_path_factory):
    from ribbonopt.control.tuner.tuning import tune
    from ribbonopt.problem.loader import load_problem

    d = tmp_path_factory.mktemp("goal")
    prob = load_problem(_small_problem(d, "min_delay_margin_ms = 10\nmin_gain_margin = 1.3\n"))
    return tune(prob, force_loop(prob))


@pytest.mark.slow  # a tuning with its certificates, 15 CPU s
def test_a_met_goal_is_where_lapack_puts_every_mode_at_its_floor(met):
    """The tuned design bears the goal; each mode's reported margin is where the closed
    loop's eigenvalues (LAPACK) put that mode on its floor: above it one sample short of
    the reported delay, below it one sample beyond (1 ms), and likewise 3 % either side of
    the reported gain factor."""
    res = met
    goal = res.margin_goal
    assert goal["met"] and goal["lapack_check"]["holds"] and goal["heldout_check"]["holds"]
    tol = res.margins.tolerated()
    assert tol["extra_delay_s"]["value"] >= 0.010 and tol["gain_up"]["value"] >= 1.3
    # docs/control.md's figures, to their digits
    assert 1e3 * tol["extra_delay_s"]["value"] == pytest.approx(10.4, abs=0.05)
    assert tol["gain_up"]["value"] == pytest.approx(1.43, abs=0.005)
    assert 100 * res.worst_case_zeta1 == pytest.approx(6.75, abs=0.005)
    assert tol["extra_delay_s"]["mode"] == tol["gain_up"]["mode"] == 5
    assert assert_margins_where_lapack_crosses(res, 0.010, 1.3) >= 4
    # the goal's rows hold floors only: the reported worst case is not one of them
    assert "(margin goal)" not in res.worst_scenario.name
    js = res.to_json()
    assert js["margin_goal"]["min_delay_margin_ms"] == pytest.approx(10.0)
    json.dumps(js)


@pytest.mark.slow  # the failed tuning, then six bisection steps: 10 CPU s
def test_a_goal_too_high_is_exit_1_naming_the_binding_mode(tmp_path, capsys):
    from ribbonopt.cli.main import main

    p = _small_problem(tmp_path, "min_delay_margin_ms = 60\n")
    assert main(["tune", str(p), "--results", str(tmp_path), "--no-figures"]) == 1
    err = capsys.readouterr().err
    assert "margin goal not met" in err and "tuning.min_delay_margin_ms = 60" in err
    assert "the largest goal met is +" in err and "binds" in err
    import re

    largest = float(re.search(r"the largest goal met is \+([0-9.]+) ms", err).group(1))
    bears = float(re.search(r"its design bears \+([0-9.]+) ms \(mode (\d) binds", err).group(1))
    assert 0 < largest < 60 and bears >= largest - 1.0  # the design found meets the part it claims
    mode = int(re.search(r"its design bears \+[0-9.]+ ms \(mode (\d) binds", err).group(1))
    assert (largest, bears, mode) == (39.4, 40.0, 7)  # docs/control.md
    assert not (tmp_path / "small" / "tuning.json").exists()


@pytest.mark.slow  # a tuning with its certificates, 15 CPU s
def test_a_design_that_fails_the_goals_checks_is_exit_1_with_its_margins(tmp_path, monkeypatch):
    """When the checks after the design find the goal unmet (here made to), the tuning is
    a DesignGoalError giving the design's own margins and the checks' least figures, not a
    bisection that would claim the goal can be met."""
    import ribbonopt.control.tuner.tuning as tuning
    from ribbonopt.errors import DesignGoalError
    from ribbonopt.problem.loader import load_problem

    real = tuning.margin_goal_record
    monkeypatch.setattr(tuning, "margin_goal_record", lambda *a, **k: {**real(*a, **k), "met": False})
    prob = load_problem(_small_problem(tmp_path, "min_delay_margin_ms = 10\n"))
    with pytest.raises(DesignGoalError) as e:
        tuning.tune(prob, force_loop(prob))
    msg = str(e.value)
    assert "the design tuned for +10 ms more loop delay" in msg and "LAPACK at the goal: least" in msg
    assert "bisection" not in msg and "binds" in msg
