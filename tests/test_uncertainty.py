"""Declared loop uncertainty (extra or less delay, actuator gain): the box's corners, the
exactness of a shifted plant against the shifted controller, the delay bound that makes
less delay realisable, and the problem file's keys. The end-to-end design over a box is
in tests/test_uncertainty_design.py (slow)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import force_loop
from ribbonopt.control.plant.bank import at_corners, build_plants
from ribbonopt.control.checks.certify import verify_design
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.loop.directions import loop_directions as _directions
from ribbonopt.control.plant.uncertainty import uncertainty_corners, with_realisable_delay
from ribbonopt.errors import ProblemError
from ribbonopt.model.analysis import build_chain
from ribbonopt.problem.schema import PedestrianScenario

DESIGN = ControllerParams((5700.0,), 0.159, 0.2, 1.6, "acceleration", 1.334, (-1.0,), 1e-3)


def _spec(problem, delay_ms=(0.0, 0.0), gains=(1.0, 1.0), **kw):
    return dataclasses.replace(problem.tuning, extra_loop_delay_s=(delay_ms[0] / 1e3, delay_ms[1] / 1e3),
                               actuator_gain_range=gains, **kw)


def test_the_box_has_its_structured_corners(fitted_problem):
    assert uncertainty_corners(fitted_problem.tuning) == []  # nothing declared: the nominal loop only
    c = uncertainty_corners(_spec(fitted_problem, (-5.0, 10.0), (0.8, 1.2)))
    assert sorted(c) == sorted((k, g) for k in (-5, 0, 10) for g in (0.8, 1.0, 1.2) if (k, g) != (0, 1.0))
    assert uncertainty_corners(_spec(fitted_problem, (0.0, 20.0))) == [(20, 1.0)]


@pytest.fixture(scope="module")
def plants(default_problem):
    ch = build_chain(default_problem)
    scs = [PedestrianScenario("empty"), PedestrianScenario("group", (80.0,) * 6, (5.5, 6.0, 6.5, 7.0, 7.5, 8.0))]
    return build_plants(default_problem, scs, force_loop(default_problem), 1e-3, chain=ch,
                        directions=_directions(default_problem, ch, 0, 0))


@pytest.mark.parametrize("corner", [(10, 1.0), (-5, 1.3), (20, 0.7), (-40, 1.0)])
def test_a_shifted_plant_is_the_loop_of_the_shifted_controller(plants, corner):
    """The continuation on the residue plant multiplied by z^−k and scaled by γ finds
    eigenvalues of the nominal sampled plant closed by the controller with k samples more
    delay and γ times the gain (LAPACK): two routes to one loop."""
    v = verify_design(list(plants.sampled), DESIGN, (0,), corners=[corner] * len(plants.sampled))
    assert v.max_mismatch < 1e-6
    nominal = verify_design(list(plants.sampled), DESIGN, (0,))
    assert not np.allclose(v.zeta, nominal.zeta, atol=1e-4)  # the corner does move the poles


def test_corner_rows_are_named_and_kept_apart_from_the_nominal(plants):
    more = at_corners(plants, [0, 1], [(10, 0.8), (-5, 1.0)])
    assert [s.name for s in more.scenarios] == ["empty @ +10 ms, gain ×0.8", "group @ -5 ms"]
    both = plants.join(more)
    assert list(both.nominal_rows) == [0, 1] and both.bank.delay_shift.tolist() == [0, 0, 10, -5]
    with pytest.raises(ValueError, match="base rows"):
        at_corners(both, [2], [(1, 1.0)])


def test_less_delay_keeps_the_controller_delay_long_enough(default_problem):
    s = with_realisable_delay(_spec(default_problem, (-20.0, 0.0)), default_problem)
    assert s.delay_bounds_s[0] == pytest.approx(0.022)  # 20 samples plus the stencil's two
    with pytest.raises(ProblemError, match="needs a controller delay of at least 52 ms"):
        with_realisable_delay(_spec(default_problem, (-50.0, 0.0), delay_bounds_s=(0.0, 0.04)), default_problem)


def test_problem_file_declares_the_box(tmp_path):
    from ribbonopt.problem.loader import load_problem

    from conftest import undeclared_text

    text = undeclared_text("problems/tub_setup_a.toml")
    assert "[tuning]" not in text
    good = tmp_path / "box.toml"
    good.write_text(text + "\n[tuning]\nextra_loop_delay_ms = [-5, 10]\nactuator_gain_range = [0.8, 1.2]\n")
    t = load_problem(str(good)).tuning
    assert t.extra_loop_delay_s == (-0.005, 0.01) and t.actuator_gain_range == (0.8, 1.2) and t.uncertain
    for key, value, words in [("extra_loop_delay_ms", "[5, 10]", "must be \\[less ≤ 0, more ≥ 0\\] ms"),
                              ("extra_loop_delay_ms", "[-5, 500]", "above the allowed maximum"),
                              ("actuator_gain_range", "[1.1, 1.2]", "must be \\[low ≤ 1, high ≥ 1\\]")]:
        bad = tmp_path / "bad.toml"
        bad.write_text(text + f"\n[tuning]\n{key} = {value}\n")
        with pytest.raises(ProblemError, match=words) as e:
            load_problem(str(bad))
        assert key in str(e.value)
