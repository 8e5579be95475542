"""The declared scenario space: crowd density, the extremes the adversary screens, and
held-out scenarios drawn from the same space (issue 16)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ribbonopt.control.tuner.adversary import structured_extremes
from ribbonopt.control.plant.scenarios import (ScenarioSpace, group_scenario, random_groups, random_scenarios,
                                               scenario_space, two_groups)
from ribbonopt.control.checks.final import heldout_scenarios


def _gaps(sc):
    return np.diff(np.sort(sc.positions_m))


def test_the_default_space_is_hivoss_tc5_on_the_reconstructed_deck(default_problem):
    space = scenario_space(default_problem)
    # 1.5 P/m² (TC5) on 1.2 m: one person per 1/1.8 m of deck, so 15 need 14/1.8 = 7.78 m
    assert space.min_spacing_m == pytest.approx(1 / 1.8)
    assert space.min_width_m(15) == pytest.approx(14 / 1.8)
    assert space.max_count_admissible == 15  # 13.04 m holds 24 at that spacing; the head-count caps


def test_a_group_never_stands_closer_than_declared():
    space = ScenarioSpace(13.04, 15, (70.0, 80.0), min_spacing_m=0.5)
    sc = group_scenario(space, 15, 80.0, 6.52, 0.0)  # asked for one point
    assert _gaps(sc).min() == pytest.approx(0.5) and sc.positions_m[-1] - sc.positions_m[0] == pytest.approx(7.0)
    for s in random_scenarios(space, 200, seed=4) + random_groups(space, 200, seed=5) + two_groups(space, 80.0):
        if len(s.positions_m) > 1:
            assert _gaps(s).min() >= 0.5 - 1e-9, s.name
        assert all(0 <= x <= 13.04 for x in s.positions_m)


def test_a_dense_deck_caps_the_head_count():
    space = ScenarioSpace(10.0, 50, (70.0, 80.0), min_spacing_m=1.0)
    assert space.max_count_admissible == 11  # 0, 1, …, 10 m
    assert max(len(s.masses_kg) for s in random_scenarios(space, 300, seed=1)) <= 11


def test_the_extremes_slide_the_densest_groups_along_the_deck(default_problem):
    space = scenario_space(default_problem)
    groups, scs, others = structured_extremes(space)
    full = [s for s in scs if len(s.masses_kg) == 15]
    centres = sorted(0.5 * (s.positions_m[0] + s.positions_m[-1]) for s in full)
    # the full crowd packed to 7.78 m reaches from one end of the deck to the other
    assert centres[0] == pytest.approx(space.min_width_m(15) / 2) and centres[-1] == pytest.approx(13.04 - centres[0])
    assert all(s.masses_kg[0] == 80.0 for s in scs)
    assert {len(s.masses_kg) for s in others} == {15}


def test_the_heldout_check_draws_clustered_groups_too(default_problem):
    space = scenario_space(default_problem)
    ho = heldout_scenarios(space, 200, seed=1)
    assert len(ho) == 200
    groups = [s for s in ho if s.name.startswith("group")]
    assert len(groups) == 100
    # clustered: the persons of a group stand at the declared spacing, evenly
    assert any(len(s.positions_m) > 2 and np.ptp(_gaps(s)) < 1e-9 for s in groups)


def test_the_density_is_read_from_the_problem(default_problem, tmp_path):
    from ribbonopt.errors import ProblemError
    from ribbonopt.problem.loader import load_problem

    from conftest import undeclared_text

    text = undeclared_text(default_problem.source_file)
    f = tmp_path / "p.toml"
    f.write_text(text + "\n[tuning]\nmax_crowd_density_per_m2 = 3.0\n", encoding="utf-8")
    p = load_problem(f)
    assert scenario_space(p).min_spacing_m == pytest.approx(1 / 3.6)
    f.write_text(text + "\n[tuning]\nmax_crowd_density_per_m2 = -1\n", encoding="utf-8")
    with pytest.raises(ProblemError) as err:
        load_problem(f)
    assert "max_crowd_density_per_m2" in str(err.value)
    q = dataclasses.replace(p, bridge=dataclasses.replace(p.bridge, deck_width_m=2.4))
    assert scenario_space(q).min_spacing_m == pytest.approx(1 / 7.2)


def test_a_space_that_admits_nobody_designs_for_the_empty_deck_alone():
    """max_pedestrians = 0 (the loader allows it): no group of one is slipped into the
    design set; with people admitted, the head-counts are 1, n/3, 2n/3 and n."""
    from ribbonopt.control.plant.scenarios import ScenarioSpace, design_scenarios

    nobody = design_scenarios(ScenarioSpace(13.0, max_count=0), n_random=5, seed=2)
    assert [s.name for s in nobody] == ["empty"] and nobody[0].masses_kg == ()
    some = design_scenarios(ScenarioSpace(13.0, max_count=15), n_random=0)
    assert sorted({len(s.masses_kg) for s in some}) == [0, 1, 5, 10, 15]
