"""The designs under ``[damping] pedestrians = "mass_only"``, as docs/model.md quotes them
(slow: two full tunes)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import ribbonopt as ro
from conftest import ROOT
from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.control.bank import build_plants
from ribbonopt.control.evaluate import evaluate
from ribbonopt.control.structure import ControllerParams
from ribbonopt.control.tuning import _directions
from ribbonopt.model.analysis import build_chain
from ribbonopt.problem.schema import PedestrianScenario

pytestmark = pytest.mark.slow


def _mass_only(name):
    p = ro.load_problem(ROOT / "problems" / name)
    return replace(p, damping=replace(p.damping, pedestrians="mass_only"))


@pytest.mark.parametrize("name, worst_percent", [("tub_setup_a.toml", 3.34), ("tub_setup_b.toml", 0.42)])
def test_mass_only_designs_are_what_the_docs_say(name, worst_percent):
    res = ro.tune(_mass_only(name), certify=False)
    assert round(100 * res.worst_case_zeta1, 2) == worst_percent


def test_set_up_b_old_design_puts_mode_6_below_its_floor_under_mass_only():
    p = _mass_only("tub_setup_b.toml")
    chain = build_chain(p)
    group = PedestrianScenario("g", (80.0,) * 15, tuple(np.linspace(3.26 - 1.63, 3.26 + 1.63, 15)))
    pl = build_plants(p, [PedestrianScenario("empty"), group], equivalent_loop(p).equivalent, p.tuning.sample_time_s,
                      chain=chain, directions=_directions(p, chain, 0, 0))
    old = ControllerParams((2908.888,), 0.03581, 0.2, 7.882, variant="velocity", signs=(1.0,), sample_time_s=1e-3)
    z6 = evaluate(pl.bank, old).zeta[1, 5]
    assert (round(100 * z6, 3), round(100 * pl.open_loop_zeta[1, 5], 2), round(100 * pl.open_loop_zeta[0, 5], 2)) == \
        (0.078, 0.58, 0.81)
    assert z6 < p.tuning.min_other_damping
