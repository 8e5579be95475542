"""Every benchmark module imports (they run in CI only through 'python -m benchmarks',
so a renamed function would otherwise be found there first)."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(p.stem for p in (ROOT / "benchmarks").glob("bench_*.py"))


@pytest.mark.parametrize("name", MODULES)
def test_benchmark_module_imports(name, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))
    mod = importlib.import_module(f"benchmarks.{name}")
    assert callable(getattr(mod, "run"))
