"""The import graph points down only (issue 15, part 5): the contracts in pyproject.toml
(layers, and identification without the simulator) are checked by import-linter, and
no module imports another module's private names, and no import cycle (issue 37)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_hold():
    exe = shutil.which("lint-imports")
    if exe is None:
        pytest.skip("import-linter is not installed (pip install -e '.[test]')")
    r = subprocess.run([exe, "--config", str(ROOT / "pyproject.toml")], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "0 broken" in r.stdout


def _graph():
    sys.path.insert(0, str(ROOT / "tests" / "tools"))
    try:
        import import_graph
    finally:
        sys.path.pop(0)
    return import_graph


def test_no_import_cycle_inside_ribbonopt():
    """No two modules import each other, directly or round a longer way, counting the
    imports inside functions too (issue 37: codegen.verify and codegen.verify_multimode
    did; now one module re-verifies the typed controller of control.controller)."""
    g = _graph()
    edges, _ = g.module_imports()
    assert len(edges) > 100 and "ribbonopt.control.controller" in edges["ribbonopt.codegen.verify"]
    assert g.cycles(edges) == []
    # the detector sees a cycle when there is one, also a long one
    assert g.cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_private_name_imported_across_modules():
    """``from ribbonopt.x.y import _name`` takes another module's private name: share it
    through a public name of a module both import instead."""
    _, names = _graph().module_imports()
    bad = [f"{m}: from {base} import {n}" for m, base, n in names if n.startswith("_") and not n.startswith("__")]
    assert not bad, bad
    assert len(names) > 500  # the scan reads the from-imports at all


def test_no_module_class_assignment():
    """No module is turned into something else by assigning its ``__class__`` (issue 37):
    the API is plain functions. Any ``.__class__ =`` (also through setattr) is refused."""
    assign = re.compile(r"\.__class__\s*=[^=]|setattr\([^)]*[\"']__class__[\"']")
    bad = [f"{f.relative_to(ROOT)}:{i}: {line.strip()}"
           for f in (ROOT / "ribbonopt").rglob("*.py")
           for i, line in enumerate(f.read_text().splitlines(), 1) if assign.search(line)]
    assert not bad, bad
    assert assign.search("    module.__class__ = cls") and assign.search('setattr(m, "__class__", c)')
    assert not assign.search("if x.__class__ == y:")


def test_api_functions_win_over_their_packages_in_a_fresh_interpreter():
    """Importing the subpackage first (as ``python -m ribbonopt.simulate...`` or a test
    does) still leaves ``ro.simulate`` and ``ro.identify`` the API functions."""
    code = ("import ribbonopt.simulate.case, ribbonopt.identify.stage\n"
            "import ribbonopt as ro, ribbonopt.api as api\n"
            "assert ro.simulate is api.simulate and ro.identify is api.identify and not hasattr(ro, 'ribbonopt')\n"
            "assert sorted(ro.__all__) == sorted(n for n in dir(ro) if n in ro.__all__)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]


def test_architecture_page_shows_the_current_import_graph():
    """docs/architecture.md's mermaid picture is what tests/tools/import_graph.py draws now."""
    g = _graph()
    edges, _ = g.module_imports()
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = text.split("```mermaid\n", 1)[1].split("```", 1)[0].rstrip("\n")
    assert block == g.mermaid(g.package_edges(edges)), "stale: regenerate with python tests/tools/import_graph.py"
    # and the layers table names every layer of the contract, in its order
    import tomllib

    layers = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]["layers"]
    rows = [ln for ln in text.splitlines() if re.match(r"^\| \d+ \|", ln)]
    assert len(rows) == len(layers)
    for row, layer in zip(rows, layers):
        names = {p.strip().removeprefix("ribbonopt.") for p in layer.split("|")}
        assert names == set(re.findall(r"`(\w+)`", row.split("|")[2])), (row, layer)
