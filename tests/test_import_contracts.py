"""The import graph points down only (issue 15, part 5): the contracts in pyproject.toml
(layers, and identification without the simulator) are checked by import-linter, and
no module uses another package's private names."""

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


def test_no_private_names_cross_packages():
    """``from ribbonopt.<pkg>.<mod> import _name`` from outside <pkg> is a private name crossing over."""
    bad = []
    pattern = re.compile(r"from ribbonopt\.(\w+)[\w.]* import ([^\n(]+)")
    for f in (ROOT / "ribbonopt").rglob("*.py"):
        here = f.relative_to(ROOT / "ribbonopt").parts[0]
        for m in pattern.finditer(f.read_text()):
            names = [n.strip().split(" as ")[0] for n in m.group(2).split(",")]
            if m.group(1) != here and any(n.startswith("_") and not n.startswith("__") for n in names):
                bad.append(f"{f.relative_to(ROOT)}: {m.group(0)}")
    assert not bad, bad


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
            "assert ro.simulate is api.simulate and ro.identify is api.identify\n"
            "assert sorted(ro.__all__) == sorted(n for n in dir(ro) if n in ro.__all__)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
