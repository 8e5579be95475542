"""The C toolchain: $CC honoured (and passed over with a warning when it names nothing),
and without any compiler the model and tuning need none, the simulator falls back to its
Python back end and export writes the package unchecked (or refuses)."""

from __future__ import annotations

import json
import os
import shutil
import stat

import pytest

from ribbonopt.codegen.build import find_compiler

GCC = shutil.which("gcc") or shutil.which("cc")
needs_cc = pytest.mark.skipif(GCC is None, reason="no C compiler on this machine")


@needs_cc
def test_cc_is_split_like_a_command_line_and_resolved():
    c = find_compiler({"CC": f"{os.path.basename(GCC)} -O0"})
    assert c.argv == (GCC, "-O0") and c.found_as == "$CC"


@pytest.mark.parametrize("cc, words", [("no-such-compiler-xyz", "'no-such-compiler-xyz', which is not an executable"),
                                       ("'unterminated", "is not a command line")])
def test_a_cc_that_names_nothing_runnable_is_passed_over_with_a_warning(cc, words, caplog, monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert find_compiler({"CC": cc}) is None
    assert any(words in r.getMessage() and "$CC" in r.getMessage() for r in caplog.records)


def test_without_cc_the_search_is_cc_gcc_clang(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert find_compiler({}) is None
    fake = tmp_path / "clang"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    assert find_compiler({}).argv == (str(fake),)


@needs_cc
def test_export_compiles_with_the_compiler_cc_names(tmp_path, monkeypatch, capsys):
    from ribbonopt.cli.main import main

    log = tmp_path / "calls.log"
    wrapper = tmp_path / "mycc"
    wrapper.write_text(f'#!/bin/sh\necho "$@" >> "{log}"\nexec "{GCC}" "$@"\n')
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("CC", str(wrapper))
    rc = main(["export", "problems/tub_setup_a.toml", "--passive", "--out", str(tmp_path / "pkg"), "--json"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["compile_check"] == "passed"
    assert "ribbonopt_ctrl.c" in log.read_text()


def test_export_without_a_compiler_warns_or_refuses(tmp_path, monkeypatch, capsys, caplog):
    from ribbonopt.cli.main import main

    monkeypatch.setenv("CC", str(tmp_path / "nowhere" / "cc"))  # a stale $CC as well
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    rc = main(["export", "problems/tub_setup_a.toml", "--passive", "--out", str(tmp_path / "pkg"), "--json"])
    out = capsys.readouterr()
    assert rc == 0 and json.loads(out.out)["compile_check"] == "skipped: no C compiler"
    assert any("no C compiler" in r.getMessage() for r in caplog.records) and "Traceback" not in out.err
    assert (tmp_path / "pkg" / "ribbonopt_ctrl.c").is_file()
    rc = main(["export", "problems/tub_setup_a.toml", "--passive", "--out", str(tmp_path / "pkg2"), "--require-compile"])
    err = capsys.readouterr().err
    assert rc == 2 and "--require-compile" in err and "apt-get install gcc" in err and "Traceback" not in err
    assert not (tmp_path / "pkg2").exists()


def test_simulation_without_a_compiler_runs_on_the_python_back_end(default_problem, tmp_path, monkeypatch, caplog):
    from ribbonopt.simulate.case import Simulator
    from ribbonopt.simulate.loads import LoadCase

    monkeypatch.setenv("CC", "gcc-that-is-not-there")
    monkeypatch.setenv("PATH", str(tmp_path))
    sim = Simulator(default_problem, None)
    assert sim.backend == "python"
    assert any("no C compiler" in r.getMessage() for r in caplog.records)
    res = sim.simulate(LoadCase("walk", 0.2))
    assert res.backend == "python" and res.run("uncontrolled").series.t_s.size == 200


def test_model_and_tune_need_no_compiler(tmp_path, monkeypatch, capsys):
    from ribbonopt.cli.main import main

    monkeypatch.setenv("CC", str(tmp_path / "nowhere"))
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["model", "problems/tub_setup_a.toml", "--results", str(tmp_path), "--json"]) == 0
    assert (tmp_path / "tub_setup_a" / "model.json").is_file()
