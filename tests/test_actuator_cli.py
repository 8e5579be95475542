"""``ribbonopt actuator``: bad CSVs exit 2; fit and response write their results."""

import json

import pytest

from conftest import PROBLEMS
from ribbonopt.cli.main import main

GOOD = "pressure_bar,contraction_pct,force_N\n6,1,1500\n6,10,900\n6,20,200\n"
BAD = {
    "missing_column": ("pressure_bar,force_N\n6,100\n", "missing column contraction_pct"),
    "nan": ("pressure_bar,contraction_pct,force_N\n6,1,nan\n6,5,100\n", "finite numbers only"),
    "duplicate": ("pressure_bar,contraction_pct,force_N\n6,1,500\n6,1,500\n", "duplicate point"),
    "non_monotone": ("pressure_bar,contraction_pct,force_N\n6,1,500\n6,5,700\n", "non-monotone"),
    "pressure_range": ("pressure_bar,contraction_pct,force_N\n60,1,500\n", "out of range"),
    "contraction_range": ("pressure_bar,contraction_pct,force_N\n6,80,5\n", "out of range"),
    "empty": ("", "empty file"),
    "header_only": ("pressure_bar,contraction_pct,force_N\n", "no data rows"),
    "text_value": ("pressure_bar,contraction_pct,force_N\n6,abc,5\n", "not a number"),
    "length_without_nominal": ("pressure_bar,length_m,force_N\n6,0.29,5\n", "nominal length"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_csv_exit_2(tmp_path, case, capsys):
    text, words = BAD[case]
    f = tmp_path / f"{case}.csv"
    f.write_text(text)
    rc = main(["actuator", "fit", str(f), "--results", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert words in err and str(f) in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.json"))


def test_fit_cli_published_points(tmp_path, capsys):
    from ribbonopt.actuator.data import _data_file

    rc = main(["actuator", "fit", str(_data_file("dmsp20_300_600kPa.csv")), "--model", "physics", "--json",
               "--results", str(tmp_path)])
    assert rc == 0
    js = json.loads(capsys.readouterr().out)
    assert js["rms_pct_of_max_force"] <= 5 and js["shape_violation"] == 0
    assert (tmp_path / "actuator_fit_dmsp20_300_600kPa" / "fit_physics.png").stat().st_size > 10_000


def test_response_cli(tmp_path, capsys):
    rc = main(["actuator", "response", str(PROBLEMS / "tub_setup_a.toml"), "--json", "--results", str(tmp_path)])
    assert rc == 0
    js = json.loads(capsys.readouterr().out)
    assert js["bandwidth_hz"] >= 8
    assert abs(js["phase_lag_at_modes_deg"][0]) < 15
    for f in ("force_loop_frf.png", "force_loop_steps.png", "response.json"):
        assert (tmp_path / "tub_setup_a" / "actuator" / f).exists()


def test_synth_is_seeded(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["actuator", "synth", "--seed", "7", "--out", str(a)]) == 0
    assert main(["actuator", "synth", "--seed", "7", "--out", str(b)]) == 0
    assert a.read_text() == b.read_text()
    from ribbonopt.actuator.data import read_static_map_csv

    assert len(read_static_map_csv(a)) > 40
