"""Kinds a user names come from registries (issue 37, build 3): a record format or a
design code registered in one place is read, offered and checked everywhere, and adding
one touches the number of files docs/architecture.md states."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from conftest import DEFAULT_PROBLEM, ROOT
from ribbonopt.codes import DESIGN_CODES, CodeOptions, DesignCode, PersonLoad, register_code
from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers import FORMATS, RawRecord, RecordFormat, detect_format, register_format


def _stated_files(kind: str) -> int:
    """The 'files' column of docs/architecture.md's registry table for ``kind``, which is
    the count of the registry's own recipe (the table is generated from it)."""
    from ribbonopt.registry import RECIPES

    text = (ROOT / "docs" / "architecture.md").read_text()
    m = re.search(rf"^\| {re.escape(kind)} \|[^|]*\|[^|]*\|[^|]*\| (\d+) \|", text, re.M)
    assert m, f"docs/architecture.md has no registry row for {kind!r}"
    assert int(m.group(1)) == len(RECIPES[kind].files)
    return int(m.group(1))


def test_the_docs_registry_tables_are_generated_from_the_recipes():
    """docs/architecture.md's and docs/where-to-change-what.md's tables are what the
    registries' recipes say now (python tests/tools/registry_docs.py regenerates them), and
    every registry has a recipe."""
    import sys

    sys.path.insert(0, str(ROOT / "tests" / "tools"))
    import registry_docs

    assert registry_docs.main(["--check"]) == 0, "stale: run python tests/tools/registry_docs.py"
    kinds = {r.kind for r in registry_docs.recipes()}
    assert {"record format", "design code", "tuning objective", "export target", "force-map family",
            "pedestrian load kind", "identification method"} <= kinds


@pytest.fixture
def restored():
    """Registries as they were after the test (a dummy kind must not leak)."""
    saved = dict(FORMATS), dict(DESIGN_CODES)
    yield
    for reg, old in zip((FORMATS, DESIGN_CODES), saved):
        reg.clear()
        reg.update(old)


# --- a record format -------------------------------------------------------------------------

_MAGIC = "#RIBBONDUMP 1"


def _read_dump(raw: bytes, source: str, units) -> list[RawRecord]:
    """'#RIBBONDUMP 1', 'dt <s>', '<name> <unit>' per channel, then one row of samples a line."""
    lines = raw.decode("ascii").splitlines()
    dt = float(lines[1].split()[1])
    head = [ln.split() for ln in lines[2:] if ln.startswith("ch ")]
    data = np.array([[float(x) for x in ln.split()] for ln in lines[2 + len(head):] if ln.strip()])
    t = dt * np.arange(data.shape[0])
    return [RawRecord(t, data, tuple(h[1] for h in head), tuple(h[2] for h in head), "ribbondump")]


def _dump_file(path, fs_hz=200.0, f_hz=2.5, n=4000):
    rng = np.random.default_rng(7)
    t = np.arange(n) / fs_hz
    x = np.exp(-0.05 * t) * np.sin(2 * np.pi * f_hz * t) + 0.01 * rng.normal(size=n)
    rows = "\n".join(f"{a:.6f} {b:.6f}" for a, b in zip(x, -x))
    path.write_text(f"{_MAGIC}\ndt {1 / fs_hz}\nch midspan m/s^2\nch quarter m/s^2\n{rows}\n")
    return path, x


def test_a_registered_record_format_is_detected_read_and_offered(tmp_path, restored):
    from ribbonopt.cli.main import build_parser
    from ribbonopt.identify.records import read_records

    path, x = _dump_file(tmp_path / "run1.rdump")
    assert detect_format(path.read_bytes()) == "text"  # before: taken for delimited text
    register_format(RecordFormat("ribbondump", "ribbon dump", lambda raw, head: head.startswith(_MAGIC), _read_dump,
                                 (".rdump",)))
    assert detect_format(path.read_bytes()) == "ribbondump"  # tried before the catch-all text
    (rec,) = read_records(path)
    assert rec.channels == ("midspan", "quarter") and rec.format == "ribbondump"
    assert np.diff(rec.t_s) == pytest.approx(np.full(rec.t_s.size - 1, 5e-3), rel=1e-9)
    # the cleaned record (its offset and drift removed) is the file's decay, channel by channel
    assert np.corrcoef(rec.data[:, 0], x)[0, 1] > 0.999 and np.allclose(rec.data[:, 1], -rec.data[:, 0], atol=1e-5)
    with pytest.raises(ProblemError, match="ribbondump, which names its own units"):
        read_records(path, units=("s", "g", "g"))
    # the command line's help and the refusal of an unknown binary name it
    identify = build_parser()._subparsers._group_actions[0].choices["identify"]
    assert "ribbon dump" in identify.format_help()
    (tmp_path / "junk.bin").write_bytes(b"\x00\x01junk" * 50)
    with pytest.raises(ProblemError, match="ribbon dump"):
        read_records(tmp_path / "junk.bin")
    with pytest.raises(ValueError, match="registered already"):
        register_format(FORMATS["lvm"])


def test_a_format_whose_extra_is_missing_is_refused_naming_the_pip_extra(tmp_path, restored):
    from ribbonopt.identify.readers import Extra

    path, _ = _dump_file(tmp_path / "run1.rdump")
    register_format(RecordFormat("ribbondump", "ribbon dump", lambda raw, head: head.startswith(_MAGIC), _read_dump,
                                 (".rdump",), extra=Extra("dump", "ribbondump-reader", "no_such_module_37")))
    from ribbonopt.identify.records import read_records

    with pytest.raises(ProblemError, match=r"needs the optional package ribbondump-reader: pip install 'ribbonopt\[dump\]'"):
        read_records(path)


def test_adding_a_record_format_touches_the_files_docs_say():
    """Each built-in format is its reader module and one entry of the registry."""
    readers = ROOT / "ribbonopt" / "identify" / "readers"
    module = {"text": "delimited", "lvm": "lvm", "tdms": "tdms", "uff": "uff"}
    assert set(FORMATS) == set(module)
    for name, fmt in FORMATS.items():
        files = {readers / "__init__.py", readers / f"{module[name]}.py"}
        assert all(f.exists() for f in files)
        assert len(files) == _stated_files("record format")
    assert all(ext.startswith(".") for f in FORMATS.values() for ext in f.extensions)


# --- a design code ---------------------------------------------------------------------------

def _flat_verdict(opts, peak):
    return {"design_code": opts.design_code, "class": "below 0.8" if peak < 0.8 else "above 0.8",
            "required": "0.8 m/s²", "limit_m_per_s2": 0.8, "passes": bool(peak <= 0.8)}


def _one_harmonic(opts, kind, f_hz, weight_N, zeta, effective_span):
    return PersonLoad(((1, 0.3 * weight_N, 0.0),), None, 1, {"design_code": opts.design_code, "dlf": 0.3})


FLAT = DesignCode("flat_limit", "a one-harmonic walker, 0.8 m/s²", ("free", "walk"), (), _flat_verdict, _one_harmonic,
                  goal_source="flat", case_suffix=lambda opts, kind, tc: "flat")


def test_a_registered_design_code_is_loaded_offered_and_simulated(tmp_path, restored):
    from ribbonopt.cli.main import build_parser
    from ribbonopt.codes import crowd_load, person_load, verdict
    from ribbonopt.problem.json_schema import problem_schema
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.simulate.loads import load_cases
    from ribbonopt.simulate.verdict import comfort_goal

    text = DEFAULT_PROBLEM.read_text()
    f = tmp_path / "flat.toml"
    f.write_text(text.replace("[simulation]\n", '[simulation]\ndesign_code = "flat_limit"\n', 1))
    with pytest.raises(ProblemError, match="flat_limit"):
        load_problem(f)
    register_code(FLAT)
    problem = load_problem(f)
    assert problem.simulation.design_code == "flat_limit"
    assert [c.name for c in load_cases(problem)] == ["free", "walk_flat"]
    opts = problem.simulation.code_options()
    assert person_load(opts, "walk", 1.3, 700.0, zeta=0.01, effective_span=5.0).harmonics == ((1, 210.0, 0.0),)
    with pytest.raises(ProblemError, match="'flat_limit' defines no crowd load; crowd loads are defined by .*uk_na$"):
        crowd_load(opts, 1.3, area_m2=26.0, zeta=0.01, span_m=13.0, effective_span=5.0)
    assert verdict(opts, 0.8)["passes"] and not verdict(opts, 0.81)["passes"]
    g = comfort_goal(opts)
    assert (g.limit_m_per_s2, g.name, g.inclusive) == (0.8, "flat 0.8 m/s²", True)
    sim = build_parser()._subparsers._group_actions[0].choices["simulate"]
    assert "flat_limit" in next(a for a in sim._actions if a.dest == "design_code").choices
    enum = problem_schema()["properties"]["simulation"]["properties"]["design_code"]["enum"]
    assert enum[-1] == "flat_limit" and enum[:-1] == ["bachmann_ammann", "hivoss", "setra", "uk_na", "young"]


def test_a_design_code_is_checked_when_it_is_built():
    with pytest.raises(ValueError, match="crowd model"):
        dataclasses.replace(FLAT, kinds=("free", "walk", "crowd"))
    with pytest.raises(ValueError, match="not CodeOptions fields"):
        from ribbonopt.codes import CodeOption

        dataclasses.replace(FLAT, options=(CodeOption("flat_bridge_class", ("X",)),))


def test_adding_a_design_code_touches_the_files_docs_say():
    """Every built-in code is one module of ribbonopt/codes and its line in the registry;
    a code with a new [simulation] option also adds the option's field to CodeOptions."""
    import inspect

    import ribbonopt.codes as codes

    for code in DESIGN_CODES.values():
        files = {inspect.getsourcefile(codes), inspect.getsourcefile(code.person or code.crowd)}
        assert len(files) == _stated_files("design code"), (code.name, files)
        assert all(o.key in CodeOptions.__dataclass_fields__ for o in code.options)
    assert math.isclose(DESIGN_CODES["young"].verdict(CodeOptions("young"), 0.7)["limit_m_per_s2"], 0.7)


def test_the_docs_name_every_registered_kind():
    """docs/simulate.md names every design code; docs/identify.md's reading table every
    format's extensions and the pip extra its reader needs."""
    simulate = (ROOT / "docs" / "simulate.md").read_text()
    assert all(f"`{name}`" in simulate for name in DESIGN_CODES)
    identify = (ROOT / "docs" / "identify.md").read_text()
    table = identify.split("### Reading (`ribbonopt/identify/readers/`)", 1)[1].split("\n\n**", 1)[0]
    for fmt in FORMATS.values():
        if fmt.extra is not None:
            assert f"optional extra `{fmt.extra.name}`, {fmt.extra.distribution}" in table, fmt.name
    assert {".lvm", ".tdms"} <= {e for f in FORMATS.values() for e in f.extensions if f"`{e}`" in table}
