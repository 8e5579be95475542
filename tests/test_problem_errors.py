"""Bad problem files: a clear ProblemError naming file and key, and exit status 2."""

import re
import subprocess
import sys

import pytest

from conftest import DEFAULT_PROBLEM, undeclared_text
from ribbonopt.cli.main import main
from ribbonopt.errors import ProblemError
from ribbonopt.problem.loader import load_problem

BASE = DEFAULT_PROBLEM.read_text()

CASES = {
    "missing_key": (("prestress_N = 300000", ""), "bridge.prestress_N", "missing"),
    "wrong_type": (("prestress_N = 300000", 'prestress_N = "high"'), "bridge.prestress_N", "expected a number"),
    "negative_mass": (("total_mass_kg = 4336", "total_mass_kg = -4336"), "bridge.total_mass_kg", "> 0"),
    "zero_prestress": (("prestress_N = 300000", "prestress_N = 0"), "bridge.prestress_N", "> 0"),
    "one_plate": (("plate_count = 8", "plate_count = 1"), "bridge.plate_count", "at least 2"),
    "actuator_off_deck": (("position_m = 6.52                # between", "position_m = 20.0  # between"),
                          "actuators[0].position_m", "off the deck"),
    "actuator_on_post": (("position_m = 6.52                # between", "position_m = 5.705  # between"),
                         "actuators[0].position_m", "coincides with a handrail post"),
    "non_finite": (("thickness_m = 0.10", "thickness_m = nan"), "bridge.thickness_m", "not finite"),
    "unknown_key": (("thickness_m = 0.10", "thickness_m = 0.10\nthicknes_m = 0.1"), "bridge.thicknes_m", "unknown key"),
    "unknown_choice": (('geometry = "small_angle"', 'geometry = "curvy"'), "bridge.geometry", "not one of"),
    "both_k_and_EA": (("bearing_stiffness_N_per_m = 7356000", "bearing_stiffness_N_per_m = 7356000\nribbon_EA_N = 48e6"),
                      "bridge.bearing_stiffness_N_per_m", "exactly one"),
    "pedestrian_count_mismatch": (("masses_kg = [75.0]", "masses_kg = [75.0, 80.0]"), "scenarios[1].positions_m", "one per pedestrian"),
    "bad_toml": (("[bridge]", "[bridge"), None, "not valid TOML"),
    "pretension_slack": (("pretension_N = 600.0", "pretension_N = 10.0"), "actuators[0].pretension_N", "go slack"),
    "contraction_beyond_reach": (("operating_contraction_pct = 10.0", "operating_contraction_pct = 34.0"),
                                 "muscle.operating_contraction_pct", "beyond the muscle's reach"),
    "unknown_muscle_family": (('family = "sarosi"', 'family = "mckibben"'), "muscle.family", "not one of"),
}


def _write(tmp_path, case):
    old, new = CASES[case][0]
    assert old in BASE, f"test fixture out of date: {old!r}"
    f = tmp_path / f"{case}.toml"
    f.write_text(BASE.replace(old, new, 1))
    return f


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_problem_raises_problem_error(tmp_path, case):
    _, key, words = CASES[case]
    f = _write(tmp_path, case)
    with pytest.raises(ProblemError) as exc:
        load_problem(f)
    msg = str(exc.value)
    assert str(f) in msg
    if key:
        assert f"[{key}]" in msg
    assert words in msg


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_problem_cli_exit_2(tmp_path, case, capsys):
    f = _write(tmp_path, case)
    rc = main(["model", str(f), "--results", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("ribbonopt: error: ") and err.count("\n") == 1
    assert "Traceback" not in err
    assert not (tmp_path / "out" / case).exists() or not any((tmp_path / "out" / case).iterdir())


def test_missing_file_exit_2(tmp_path, capsys):
    assert main(["model", str(tmp_path / "nope.toml")]) == 2
    assert "not found" in capsys.readouterr().err


def test_console_script_reports_without_traceback(tmp_path):
    f = _write(tmp_path, "zero_prestress")
    r = subprocess.run([sys.executable, "-m", "ribbonopt.cli.main", "model", str(f)], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and re.search(r"prestress_N.*> 0", r.stderr)


@pytest.mark.parametrize("edit, words", [
    (("prestress_N = 300000", "prestress_N = 300"), ["bridge.prestress_N = 300 N", "likely kN typed as N",
                                                     "300000 N would sag 1.8 %"]),
    (("prestress_N = 300000", "prestress_N = 3e8"), ["bridge.prestress_N = 3e+08 N", "likely mN typed as N"]),
    (("ratios_percent = [0.22,", "ratios_percent = [0.0022,"), ["damping.ratios_percent[0] = 0.0022 %",
                                                                 "fraction typed as a percentage", "0.22 %"])])
def test_a_value_far_outside_its_physical_range_warns_with_the_key_and_the_likely_slip(tmp_path, caplog, edit,
                                                                                       words):
    p = tmp_path / "p.toml"
    text = undeclared_text()  # a prestress of 300 N is outside the declared prestress range
    assert edit[0] in text
    p.write_text(text.replace(edit[0], edit[1]))
    with caplog.at_level("WARNING", logger="ribbonopt.problem.plausibility"):
        load_problem(p)  # loads: an unusual bridge may be meant
    text = " ".join(r.getMessage() for r in caplog.records)
    for w in words:
        assert w in text, (w, text)
    caplog.clear()
    with caplog.at_level("WARNING", logger="ribbonopt.problem.plausibility"):
        load_problem(DEFAULT_PROBLEM)  # the shipped problem (sag 1.8 %, damping 0.04-0.81 %) is quiet
    assert not caplog.records
