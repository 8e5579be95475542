"""The designs under ``[damping] pedestrians = "mass_only"``, as docs/model.md quotes them
(slow: two full tunes), of set-ups A and B as fitted (their declared uncertainty left out)."""

from __future__ import annotations

from dataclasses import replace

import pytest

import ribbonopt as ro
from conftest import ROOT, undeclared_text

pytestmark = pytest.mark.slow


def _mass_only(name, tmp_path):
    f = tmp_path / name
    f.write_text(undeclared_text(ROOT / "problems" / name), encoding="utf-8")
    p = ro.load_problem(f)
    return replace(p, damping=replace(p.damping, pedestrians="mass_only"))


@pytest.mark.parametrize("name, worst_percent", [("tub_setup_a.toml", 4.71), ("tub_setup_b.toml", 6.68)])
def test_mass_only_designs_are_what_the_docs_say(name, worst_percent, tmp_path):
    res = ro.tune(_mass_only(name, tmp_path), certify=False)
    assert round(100 * res.worst_case_zeta1, 2) == worst_percent
