"""Absurd or contradictory bridge input is refused with one line (issue 14, part 7)."""

from __future__ import annotations

import pytest

from ribbonopt.cli.main import main

BASE = open("problems/tub_setup_a.toml").read()


@pytest.mark.parametrize("old, new, words", [
    ("thickness_m = 0.10", "thickness_m = 1e6", "above the allowed maximum 2"),
    ("prestress_N = 300000", "prestress_N = 1e300", "above the allowed maximum"),
    ("plate_count = 8", "plate_count = 10000", "above the limit of 256 plates"),
    ("plate_count = 8", "plate_count = 9223372036854775807", "above the limit of 256 plates"),
    ("plate_length_m = 1.63", "plate_length_m = 1.63\nlength_m = 13.04", "say the same thing"),
    ("total_mass_kg = 4336", "total_mass_kg = 4336\nplate_masses_kg = 542", "say the same thing"),
    ("gravity_m_per_s2 = 9.81", "gravity_m_per_s2 = 981", "above the allowed maximum 30"),
    ("bearing_stiffness_N_per_m = 7356000", "bearing_stiffness_N_per_m = 1e20", "above the allowed maximum"),
    ("plate_count = 8\nplate_length_m = 1.63", "plate_count = 200\nplate_length_m = 50", "above the limit of 2000 m"),
])
def test_absurd_and_contradictory_bridges_are_refused(tmp_path, capsys, old, new, words):
    assert old in BASE
    f = tmp_path / "p.toml"
    f.write_text(BASE.replace(old, new, 1))
    rc = main(["model", str(f), "--results", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
