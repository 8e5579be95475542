"""The identified problem file is the user's file with the identified values put in:
every comment survives, and it parses to exactly what identification decided (issue 18)."""

from __future__ import annotations

import tomllib

import pytest

from conftest import ROOT, undeclared_text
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
    # the schema line stays first, where editors read it; the header follows
    assert text.startswith("#:schema ../docs/schemas/problem.schema.json\n# tub_setup_")
    assert "not carried over" not in text and text.count("#:schema") == 1


def test_the_written_file_points_its_schema_line_at_the_same_schema_from_its_folder(tmp_path):
    from ribbonopt.stages.identify import write_identification

    problem = load_problem(ROOT / "problems" / "tub_setup_a.toml")
    write_identification(problem, tmp_path / "deep" / "er", figures=False)
    f = tmp_path / "deep" / "er" / "identification" / "tub_setup_a_identified.toml"
    first = f.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("#:schema ")
    target = (f.parent / first.removeprefix("#:schema ")).resolve()
    assert target == (ROOT / "docs" / "schemas" / "problem.schema.json").resolve()
    assert load_problem(f).name == "tub_setup_a_identified"


def test_the_plain_writer_keeps_the_schema_line_first_and_urls_unchanged(tmp_path):
    from ribbonopt.io.toml_edit import with_schema_directive

    src = tmp_path / "p.toml"
    src.write_text("#:schema https://example.org/problem.schema.json\n[bridge]\nprestress_N = 1.0\n")
    plain = "# header\n[bridge]\nprestress_N = 2.0\n"  # what the plain writer gives: no comments
    out = with_schema_directive(plain, src, tmp_path / "elsewhere")
    assert out == "#:schema https://example.org/problem.schema.json\n" + plain
    # a relative target moves with the folder; a source without the line changes nothing
    src.write_text("#:schema schemas/p.json\n[bridge]\nprestress_N = 1.0\n")
    assert with_schema_directive(plain, src, tmp_path / "a" / "b").splitlines()[0] == "#:schema ../../schemas/p.json"
    src.write_text("[bridge]\nprestress_N = 1.0\n")
    assert with_schema_directive(plain, src, tmp_path) == plain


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



@pytest.mark.slow
def test_set_up_bs_identified_intervals_are_declared_and_tuned_over(tmp_path):
    """Issue 33's must-show on seven measured modes (docs/identify.md, "Identified or not"):
    both identified intervals, the bearing stiffness's at ±42 % too, become the identified
    file's declared uncertainty, and `tune` designs over them; its closing scan finds no
    scenario below the reported worst case."""
    import json

    from ribbonopt.cli.main import main

    # the shipped file's own declared ranges left out: the identified file then declares
    # exactly what the data leave open (the shipped ranges would be joined with them)
    shipped = tmp_path / "tub_setup_b.toml"
    shipped.write_text(undeclared_text(ROOT / "problems" / "tub_setup_b.toml").replace(
        "#:schema ../docs/", f"#:schema {ROOT}/docs/"), encoding="utf-8")
    assert main(["identify", str(shipped), "--no-figures", "-q", "--results", str(tmp_path)]) == 0
    folder = tmp_path / "tub_setup_b" / "identification"
    ident = json.loads((folder / "identification.json").read_text())
    upd = load_problem(folder / "tub_setup_b_identified.toml")
    par = {q["name"]: q for q in ident["parameters"]}
    for name, declared in (("prestress_N", upd.tuning.prestress_range_N),
                           ("bearing_stiffness_N_per_m", upd.tuning.bearing_stiffness_range_N_per_m)):
        assert par[name]["identified"] and declared == pytest.approx(par[name]["ci95"])
    lo, hi = upd.tuning.bearing_stiffness_range_N_per_m
    assert (hi - lo) / 2 > 0.4 * upd.bridge.bearing_stiffness_N_per_m  # docs: ±42 %
    assert main(["tune", str(folder / "tub_setup_b_identified.toml"), "--no-figures", "-q",
                 "--results", str(tmp_path)]) == 0
    tun = json.loads((tmp_path / "tub_setup_b_identified" / "tuning.json").read_text())
    assert tun["uncertainty"]["bearing_stiffness_range_N_per_m"] == pytest.approx([lo, hi])
    assert tun["worst_case_zeta1"] == pytest.approx(0.0608, abs=5e-5)  # docs/identify.md: 6.08 %
    ev = tun["worst_case_evidence"]
    assert ev["worst_zeta1"] == pytest.approx(0.0659, abs=5e-5)  # docs/identify.md: no lower than 6.59 %
    assert ev["worst_zeta1"] >= tun["worst_case_zeta1"]
