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
