"""The designs under ``[damping] pedestrians = "mass_only"``, as docs/model.md quotes them
(slow: two full tunes)."""

from __future__ import annotations

from dataclasses import replace

import pytest

import ribbonopt as ro
from conftest import ROOT

pytestmark = pytest.mark.slow


def _mass_only(name):
    p = ro.load_problem(ROOT / "problems" / name)
    return replace(p, damping=replace(p.damping, pedestrians="mass_only"))


@pytest.mark.parametrize("name, worst_percent", [("tub_setup_a.toml", 4.71), ("tub_setup_b.toml", 6.68)])
def test_mass_only_designs_are_what_the_docs_say(name, worst_percent):
    res = ro.tune(_mass_only(name), certify=False)
    assert round(100 * res.worst_case_zeta1, 2) == worst_percent
