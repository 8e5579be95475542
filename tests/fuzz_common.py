"""What the hostile-input tests share (test_fuzz.py, test_fuzz_families.py): the CLI run
in a temporary folder, the one-line refusal check, and the base files they spoil."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from conftest import DEFAULT_PROBLEM
from ribbonopt.cli.main import main

__all__ = ["BASE", "ROOT", "GOOD", "GOOD_LINES", "run_cli", "hidden_chars", "assert_refused", "rename_in_base",
           "hammer_csv"]

BASE = DEFAULT_PROBLEM.read_text()
ROOT = Path(__file__).resolve().parents[1]


def run_cli(argv, tmp_path, capsys, monkeypatch):
    """Run the CLI in ``tmp_path`` with results under tmp_path/results; (rc, stderr lines,
    stdout, files created anywhere in tmp_path)."""
    monkeypatch.chdir(tmp_path)
    before = {p for p in tmp_path.rglob("*")}
    rc = main([*argv])
    out, err = capsys.readouterr()
    created = sorted(p for p in tmp_path.rglob("*") if p not in before)
    return rc, [ln for ln in err.strip().splitlines() if ln], out, created


def hidden_chars(line: str) -> list[str]:
    """Characters of ``line`` that can hide or reorder text (controls, bidi and other format
    characters, line separators), found by category independently of the escaping code."""
    import unicodedata

    return [c for c in line if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp", "Cs")]


#: A stage announced to a non-terminal (cli/common.py): progress, not part of the refusal.
_PROGRESS_LINE = re.compile(r"^[a-z]+: stage \d+ of \d+: ")


def assert_refused(rc, err, created, tmp_path, *, status=2, words=()):
    assert rc == status, err
    err = [e for e in err if not _PROGRESS_LINE.match(e)]
    assert len(err) == 1, err  # one line
    assert "Traceback" not in err[0]
    assert not hidden_chars(err[0]), repr(err[0])  # nothing echoed that could hide or reorder the line
    for w in words:
        assert w in err[0], (w, err[0])
    stray = [p for p in created if p.is_file()]
    assert not stray, stray  # a refused input writes nothing (not even a half file)




def rename_in_base(section_line: str, value: str) -> str:
    old = section_line
    assert old in BASE
    key, _ = old.split(" = ", 1)
    return BASE.replace(old, f'{key} = "{value}"', 1)



def hammer_csv(sep=",", dec=".", header="time [s],acc_midspan [g]", n=5000, fs=500.0):
    t = np.arange(n) / fs
    y = 0.01 * np.exp(-0.05 * t) * np.sin(2 * np.pi * 1.33 * t)
    rows = [f"{a:.6f}{sep}{b:.8f}".replace(".", dec) if dec != "." else f"{a:.6f}{sep}{b:.8f}" for a, b in zip(t, y)]
    return header.replace(",", sep) + "\n" + "\n".join(rows) + "\n"


GOOD = hammer_csv()
GOOD_LINES = GOOD.splitlines()
