"""Inside the box of plants (issue 21 point 2): the compass search from the worst vertex
reports a plant no worse than any of a grid of interior plants, to the 0.05 pp the
crowd's dense scan is held to (docs/control.md)."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from test_plant_uncertainty import DESIGN, SCENARIOS

from conftest import force_loop
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.tuner.tuning import mode_floors
from ribbonopt.control.checks.plant_box import _variant, interior_search
from ribbonopt.control.plant.variants import declared_ranges, plant_variants
from ribbonopt.control.loop.directions import loop_directions as _directions
from ribbonopt.control.plant.uncertainty import VariantPool
from ribbonopt.model.analysis import build_chain


@pytest.fixture(scope="module")
def boxed(fitted_problem):
    """docs/control.md's box: prestress 270–330 kN, mass × 0.95–1.05, force loop × 0.8–1.5,
    ±0.2 ms of timing."""
    t = dataclasses.replace(fitted_problem.tuning, prestress_range_N=(270e3, 330e3), mass_scale_range=(0.95, 1.05),
                            force_loop_time_scale=(0.8, 1.5), sample_jitter_s=2e-4)
    p = dataclasses.replace(fitted_problem, tuning=t)
    ch = build_chain(p)
    dirs = _directions(p, ch, 0, 0)
    loop = force_loop(p)
    pool = VariantPool(lambda s, v: build_plants(p, s, loop, 1e-3, chain=ch, directions=dirs, variants=v))
    plants = build_plants(p, SCENARIOS, loop, 1e-3, chain=ch, directions=dirs)
    return p, plants, pool, mode_floors(t, plants.open_loop_zeta)


@pytest.mark.parametrize("objective", ["zeta1", "margin"])
def test_no_grid_plant_inside_the_box_is_worse_than_the_search_found(boxed, objective):
    p, plants, pool, floors = boxed
    vertices = plant_variants(p.tuning, p.bridge)
    found = interior_search(plants, DESIGN, vertices, p.tuning, p.bridge, floors, pool, objective=objective)
    assert found is not None and found.evaluations > 0
    ranges = declared_ranges(p.tuning, p.bridge)
    assert len(ranges) == 4
    # the vertices and a 3-point grid in every dimension (3⁴ = 81 plants per scenario)
    grid = [_variant(ranges, np.array(u)) for u in itertools.product((0.0, 0.5, 1.0), repeat=len(ranges))]
    built = pool.get([(sc, v) for sc in plants.scenarios for v in grid])
    ev = evaluate(built.bank, DESIGN)
    assert ev.converged.all()
    if objective == "zeta1":
        grid_worst, reported = float(ev.zeta[:, 0].min()), found.worst_zeta1
    else:
        grid_worst = float(np.where(built.bank.other_modes, ev.zeta - floors[None, :], np.inf).min())
        reported = found.worst_margin
    print(f"\n{objective}: search {100 * reported:.3f} % ({found.evaluations} plants, {found.found}), "
          f"grid of {len(grid) * len(plants.scenarios)} {100 * grid_worst:.3f} %")
    assert grid_worst >= reported - 5e-4


def test_without_a_declared_box_there_is_no_search(fitted_problem):
    ch = build_chain(fitted_problem)
    loop = force_loop(fitted_problem)
    plants = build_plants(fitted_problem, SCENARIOS[:1], loop, 1e-3, chain=ch,
                          directions=_directions(fitted_problem, ch, 0, 0))
    assert interior_search(plants, DESIGN, [], fitted_problem.tuning, fitted_problem.bridge,
                           np.zeros(8), None) is None
