"""Results never collide: a folder belongs to one problem file, a study's design has its own,
and the advice a refusal gives never overwrites another design (the full study: test_study.py)."""

from __future__ import annotations

import json

from ribbonopt.cli.main import main
from ribbonopt.study.pipeline import IDENTIFIED_TUNING_KEYS, design_name, design_raw

from conftest import DEFAULT_PROBLEM


def test_two_problems_with_one_name_do_not_overwrite_each_other(tmp_path, capsys):
    a, b = tmp_path / "a" / "bridge.toml", tmp_path / "b" / "bridge.toml"
    for p in (a, b):
        p.parent.mkdir()
    a.write_text(DEFAULT_PROBLEM.read_text())
    b.write_text(DEFAULT_PROBLEM.read_text().replace("prestress_N = 300000", "prestress_N = 320000"))
    out = ["--results", str(tmp_path / "results"), "--json"]
    assert main(["model", str(a), *out]) == 0
    model = tmp_path / "results" / "tub_setup_a" / "model.json"
    first = model.read_bytes()
    capsys.readouterr()
    assert main(["model", str(b), *out]) == 2
    err = capsys.readouterr().err
    assert str(a) in err and str(b) in err and "name of its own" in err and "Traceback" not in err
    assert model.read_bytes() == first  # untouched
    # every stage command is refused alike, before it reads the other problem's tuning
    assert main(["simulate", str(b), "--load", "free", "--duration", "1", *out]) == 2
    assert main(["export", str(b), "--passive", *out]) == 2
    assert "holds the results of" in capsys.readouterr().err
    # the original file itself may run again, edited or not
    a.write_text(a.read_text().replace("prestress_N = 300000", "prestress_N = 310000"))
    assert main(["model", str(a), *out]) == 0 and model.read_bytes() != first
    # a name of its own keeps the copy apart
    b.write_text(b.read_text().replace('name = "tub_setup_a"', 'name = "tub_setup_a_stiffer"'))
    assert main(["model", str(b), *out]) == 0
    assert (tmp_path / "results" / "tub_setup_a_stiffer" / "model.json").is_file()
    # the folder of a problem file that is gone is free again (it was moved or renamed)
    b2 = tmp_path / "b" / "moved.toml"
    a.rename(b2)
    assert main(["model", str(b2), *out]) == 0
    src = json.loads((tmp_path / "results" / "tub_setup_a" / "source.json").read_text())["source_file"]
    assert src == str(b2.resolve())


def test_the_design_has_a_name_and_a_folder_of_its_own():
    raw = {"name": "bridge", "bridge": {"prestress_N": 3e5}, "damping": {"ratios_percent": [0.2]},
           "tuning": {"gain_bounds_Ns_per_m": [0, 9000]}, "simulation": {"seed": 3}}
    ident = {"name": "bridge_identified", "bridge": {"prestress_N": 3.8e5}, "damping": {"ratios_percent": [0.3]},
             "tuning": {"gain_bounds_Ns_per_m": [0, 1], "prestress_range_N": [3.6e5, 4.0e5]}}
    d = design_raw(raw, ident)
    assert d["name"] == design_name("bridge") == "bridge_study" != ident["name"]  # apart from identify's own
    assert d["bridge"] == ident["bridge"] and d["damping"] == ident["damping"] and d["simulation"] == {"seed": 3}
    # the identified uncertainty is carried; every other tuning key is today's problem's, not the copy identify made
    assert d["tuning"] == {"gain_bounds_Ns_per_m": [0, 9000], "prestress_range_N": [3.6e5, 4.0e5]}
    assert set(IDENTIFIED_TUNING_KEYS) >= {"prestress_range_N", "bearing_stiffness_range_N_per_m"}
    assert raw["tuning"] == {"gain_bounds_Ns_per_m": [0, 9000]}  # not changed in place


def test_a_tuning_of_another_problem_file_is_not_fixed_by_retuning_this_one(tmp_path, capsys, default_problem):
    """The refusal names the problem the tuning belongs to instead of advising a re-tune."""
    from ribbonopt.control.loop.structure import ControllerParams
    from ribbonopt.io.results_owner import claim

    from tuning_files import tuning_json

    other = tmp_path / "other.toml"
    other.write_text(DEFAULT_PROBLEM.read_text().replace("prestress_N = 300000", "prestress_N = 320000"))
    folder = tmp_path / "results" / "other_design"
    folder.mkdir(parents=True)
    params = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
    t = folder / "tuning.json"
    t.write_text(json.dumps(tuning_json(default_problem, params, problem_sha256="0" * 64)))
    claim(folder, "other_design", str(other))
    rc = main(["export", str(DEFAULT_PROBLEM), "--tuning", str(t), "--out", str(tmp_path / "pkg")])
    err = capsys.readouterr().err
    assert rc == 2 and f"it was tuned for {other.resolve()}" in err and "re-run" not in err
    # with no owner recorded, re-tuning this problem is the advice
    (folder / "source.json").unlink()
    rc = main(["export", str(DEFAULT_PROBLEM), "--tuning", str(t), "--out", str(tmp_path / "pkg")])
    assert rc == 2 and "re-run 'ribbonopt tune" in capsys.readouterr().err


def test_without_a_tuning_the_advice_points_at_the_studys_design(tmp_path, capsys):
    prob = tmp_path / "tub_setup_a.toml"
    prob.write_text(DEFAULT_PROBLEM.read_text())
    design = tmp_path / "results" / "tub_setup_a" / "study" / "tub_setup_a.design.toml"
    design.parent.mkdir(parents=True)
    design.write_text(DEFAULT_PROBLEM.read_text().replace('name = "tub_setup_a"', 'name = "tub_setup_a_study"'))
    rc = main(["export", str(prob), "--results", str(tmp_path / "results")])
    err = capsys.readouterr().err
    assert rc == 2 and str(design) in err and str(tmp_path / "results" / "tub_setup_a_study") in err
    rc = main(["simulate", str(prob), "--load", "free", "--results", str(tmp_path / "results")])
    assert rc == 2 and str(design) in capsys.readouterr().err
