"""``ribbonopt model``: JSON keys and values, files written."""

import json

from conftest import PROBLEMS
from ribbonopt.cli.main import main


def test_model_json_keys_and_files(tmp_path, capsys):
    rc = main(["model", str(PROBLEMS / "tub_setup_a.toml"), "--json", "--results", str(tmp_path)])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    for k in ("frequencies_hz", "mode_types", "midspan_sag_m", "modal_masses_kg", "actuator_participation"):
        assert k in data
    assert len(data["frequencies_hz"]) == 7
    assert set(data["mode_types"]) == {"symmetric", "antisymmetric"}
    assert abs(data["midspan_sag_m"] - 0.209) < 0.002
    assert list(data["actuator_participation"]) == ["midspan"]
    on_disk = json.loads((tmp_path / "tub_setup_a" / "model.json").read_text())
    assert on_disk["frequencies_hz"] == data["frequencies_hz"]
    png = (tmp_path / "tub_setup_a" / "mode_shapes.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_model_setup_b_has_three_actuators_reaching_antisymmetric_modes(tmp_path, capsys):
    rc = main(["model", str(PROBLEMS / "tub_setup_b.toml"), "--json", "--results", str(tmp_path)])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    part = data["actuator_participation"]
    assert list(part) == ["midspan", "quarter_left", "quarter_right"]
    # mode 2 is antisymmetric: the whole-handrail pair misses it, the quarter pairs reach it
    assert abs(part["midspan"][1]) < 1e-9
    assert abs(part["quarter_left"][1]) > 0.1
    assert abs(part["quarter_left"][1] + part["quarter_right"][1]) < 1e-9


def test_model_table_output(tmp_path, capsys):
    assert main(["model", str(PROBLEMS / "tub_setup_a.toml"), "--results", str(tmp_path),
                 "--scenario", "tc1_15_spread"]) == 0
    out = capsys.readouterr().out
    assert "tc1_15_spread" in out and "midspan sag" in out


def test_unknown_scenario_exit_2(tmp_path, capsys):
    assert main(["model", str(PROBLEMS / "tub_setup_a.toml"), "--results", str(tmp_path), "--scenario", "x"]) == 2
    assert "scenario 'x' not defined" in capsys.readouterr().err
