"""Every command shown in the docs runs, and the CLI reference is up to date.

Runnable examples are the ``$ ribbonopt …`` lines of ```console blocks in docs/*.md
and README.md. Each document's commands run in order in one fresh folder (with
``problems/`` linked in), as a user would type them; documents with long commands
(tune, study) are marked slow.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]
SLOW = re.compile(r"^ribbonopt (study|tune)\b")


def doc_commands(path: Path) -> list[str]:
    out, inside = [], False
    for line in path.read_text().splitlines():
        if line.startswith("```"):
            inside = line.strip() == "```console"
            continue
        if inside and line.startswith("$ ribbonopt "):
            out.append(line[2:].strip())
    return out


CASES = [(p, doc_commands(p)) for p in DOCS if doc_commands(p)]


@pytest.mark.parametrize("path, commands", [
    pytest.param(p, c, id=p.name, marks=[pytest.mark.slow] if any(SLOW.match(x) for x in c) else [])
    for p, c in CASES])
def test_documented_commands_run(path, commands, tmp_path, monkeypatch, capsys):
    from ribbonopt.cli.main import main

    (tmp_path / "problems").symlink_to(ROOT / "problems")
    monkeypatch.chdir(tmp_path)
    for cmd in commands:
        argv = shlex.split(cmd)[1:]
        rc = main(argv)
        out = capsys.readouterr()
        # exit 1 is a result, not a failure: the comfort goal or an actuator limit missed,
        # said in one line after everything was written (docs/cli.md, exit statuses)
        goal_missed = rc == 1 and "design goal not met (everything is written)" in out.err
        assert rc == 0 or goal_missed, f"{path.name}: '{cmd}' ended with {rc}: {out.err[-1500:]}"


def test_some_documents_carry_runnable_examples():
    names = {p.name for p, _ in CASES}
    assert {"getting-started.md", "study.md", "example-setup-b.md"} <= names


def test_getting_started_quotes_the_model_s_modes_and_a_time_range_its_measurements_fit():
    """The guide's first command's modes at its three decimals; its study time a range
    ('It takes one to three minutes', what ``python -m benchmarks bench_study`` holds the
    study to) that the measurements it quotes beside it lie in."""
    from benchmarks.bench_study import stated_range_s
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.loader import load_problem

    text = " ".join((ROOT / "docs" / "getting-started.md").read_text().split())  # lines joined
    quoted = re.search(r"It prints the modes \(([0-9.]+), ([0-9.]+), ([0-9.]+) … Hz\)", text)
    assert quoted, "getting-started no longer quotes the modes"
    f = analyse_model(load_problem(ROOT / "problems" / "tub_setup_a.toml")).modes.frequencies_hz
    assert list(quoted.groups()) == [f"{v:.3f}" for v in f[:3]]
    lo, hi = stated_range_s(text)
    measured = re.search(r"measured: (\d+) s on a", text)
    assert measured, "getting-started no longer says what the study took"
    assert lo <= float(measured.group(1)) <= hi, (measured.group(1), (lo, hi))
    assert "first run also compiles" in text


def test_cli_reference_is_current():
    from ribbonopt.cli.reference import cli_reference

    assert (ROOT / "docs" / "cli.md").read_text() == cli_reference(), \
        "docs/cli.md is stale: python -m ribbonopt.cli.reference > docs/cli.md"


def test_readme_keeps_exactly_two_setup_commands():
    text = (ROOT / "README.md").read_text()
    setup = text.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```\n(.*?)\n```", setup, flags=re.S)
    assert blocks == ["pip install -e '.[test]' && ribbonopt model problems/tub_setup_a.toml",
                      "python3 -m pytest -q -n auto --dist loadfile"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert f'TESTS="{blocks[1]}"\n' in ci  # CI runs the README's command, both sets
    assert ci.count("$TESTS --durations=10") == 1 and 'run_set "default set"\n' in ci and 'run_set "slow set" -m slow\n' in ci


def doc_python(path: Path) -> list[str]:
    out, block, inside = [], [], False
    for line in path.read_text().splitlines():
        if line.startswith("```"):
            if inside:
                out.append("\n".join(block))
                block = []
            inside = line.strip() == "```python"
            continue
        if inside:
            block.append(line)
    return out


PY_DOCS = [p for p in DOCS if doc_python(p)]


@pytest.mark.slow  # docs/python-api.md tunes
@pytest.mark.parametrize("path", PY_DOCS, ids=[p.name for p in PY_DOCS])
def test_documented_python_runs(path, monkeypatch, capsys):
    """The ```python blocks of a document run in order in one namespace, from the repository root."""
    monkeypatch.chdir(ROOT)
    ns: dict = {}
    for code in doc_python(path):
        exec(compile(code, str(path), "exec"), ns)  # noqa: S102 (our own documentation)
    assert capsys.readouterr().out  # each walk prints what it shows


def test_every_public_api_function_has_numpydoc_parameters_and_returns():
    import inspect

    import ribbonopt.api as api

    for name in api.__all__:
        doc = inspect.getdoc(getattr(api, name)) or ""
        for section in ("Parameters\n----------", "Returns\n-------"):
            assert section in doc, f"ro.{name} lacks a numpydoc '{section.splitlines()[0]}' section"
