"""The identified problem file is the user's file with the identified values put in:
every comment survives, and it parses to exactly what identification decided (issue 18)."""

from __future__ import annotations

import tomllib

import pytest

from conftest import ROOT
from ribbonopt.identify.stage import identify
from ribbonopt.io.toml_edit import edited_toml
from ribbonopt.problem.loader import load_problem


def _comments(text: str) -> list[str]:
    out = []
    for line in text.splitlines():
        if "#" in line:  # a whole-line or an inline comment (the shipped files have no # in strings)
            out.append(line[line.index("#"):].strip())
    return out


@pytest.mark.parametrize("name", ["tub_setup_a.toml", "tub_setup_b.toml"])
def test_every_comment_of_the_shipped_problem_survives_identification(name):
    problem = load_problem(ROOT / "problems" / name)
    res = identify(problem)
    text = res.updated_toml
    src = (ROOT / "problems" / name).read_text(encoding="utf-8")
    missing = [c for c in _comments(src) if c not in text]
    assert not missing, missing[:3]
    assert tomllib.loads(text) == res.updated_raw
    assert res.updated_raw["bridge"]["prestress_N"] != problem.raw["bridge"]["prestress_N"]  # something was changed
    assert text.startswith("# tub_setup_") and "not carried over" not in text


def test_a_file_changed_since_loading_falls_back_to_the_plain_writer(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("# mine\n[bridge]\nprestress_N = 1.0  # guessed\n")
    orig = {"bridge": {"prestress_N": 1.0}}
    want = {"bridge": {"prestress_N": 2.0, "bearing_stiffness_N_per_m": 5.0}, "name": "x"}
    text = edited_toml(f, orig, want, "header line")
    assert text.startswith("# header line\n# mine\n") and tomllib.loads(text) == want
    f.write_text("[bridge]\nprestress_N = 3.0\n")  # edited by someone after it was loaded
    assert edited_toml(f, orig, want) is None
    assert edited_toml(tmp_path / "gone.toml", orig, want) is None


def test_keys_the_identification_removes_are_removed_with_their_table_kept(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[bridge]\n# the ribbon\nribbon_EA_N = 7e6  # from the datasheet\nprestress_N = 3e5\n")
    orig = tomllib.loads(f.read_text())
    want = {"bridge": {"prestress_N": 3.1e5, "bearing_stiffness_N_per_m": 2e5}}
    text = edited_toml(f, orig, want)
    assert tomllib.loads(text) == want and "# the ribbon" in text
