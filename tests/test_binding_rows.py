"""IPOPT on the rows that can bind (control/tuner/binding_rows.py) and the corners' warm start
(evaluate_near): each must give what the whole computation gives. The NLP posed on a
few rows, with the rows its answer breaks added pass by pass, reaches the design and the
bound of the NLP over every row; the corners' poles from the nominal ones are the poles a
continuation from g = 0 finds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from test_objectives import design_set_on, seeded_design_plants
from test_plant_uncertainty import DESIGN

import ribbonopt.control.tuner.binding_rows as BR
import ribbonopt.control.loop.evaluate as E
from ribbonopt.control.plant.bank import at_corners
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.loop.evaluate import evaluate, evaluate_near

#: The loop box of the benchmark, in samples of 1 ms and gain factors.
BOX = [(-5, 0.8), (-5, 1.0), (-5, 1.2), (0, 0.8), (0, 1.2), (10, 0.8), (10, 1.0), (10, 1.2)]


@pytest.fixture(scope="module")
def design_set(default_problem):
    """Eight pedestrian scenarios and the empty deck at every corner of the loop box."""
    plants, dirs = seeded_design_plants(default_problem)
    plants = plants.join(at_corners(plants, [0] * len(BOX), BOX))
    return lambda: design_set_on(default_problem, plants, dirs)


BOUNDS = {"gain": (0.0, 20000.0), "delay_samples": (20.0, 400.0), "lowpass_hz": (1.4, 10.0)}


def _meets_every_row(P: DesignSet, params, t: float) -> None:
    z1, marg, fr, ev = P.score(params)
    assert ev.converged.all()
    assert marg >= -BR.SLACK and fr <= 1 + BR.SLACK
    assert z1 >= t - BR.SLACK  # the bound IPOPT reports holds on the rows it did not see


def test_posed_on_the_binding_rows_the_nlp_gives_what_it_gives_on_every_row(design_set, monkeypatch):
    P = design_set()
    ev = P.evaluation(DESIGN)
    posed = BR.binding_rows(P, ev, DESIGN)
    assert 0 < len(posed) < len(P.plants.bank)  # some rows are left out, or this tests nothing
    few = BR.solve_on_binding_rows(P, DESIGN, BOUNDS)
    _meets_every_row(P, few.params, few.t)
    monkeypatch.setattr(BR, "OBJECTIVE_BAND", np.inf)  # every row posed: the plain NLP
    whole = BR.solve_on_binding_rows(design_set(), DESIGN, BOUNDS)
    # IPOPT's tolerance (1e-7 on the scaled problem, 1e-5 acceptable) and not the code's
    assert abs(few.t - whole.t) < 1e-5
    np.testing.assert_allclose(P.score(few.params)[0], P.score(whole.params)[0], atol=1e-5)


def test_rows_the_answer_breaks_are_added_until_it_breaks_none(design_set, monkeypatch):
    """With no band, only the worst row and the largest force demand are posed: the first
    answer breaks rows it never saw, and the passes must find and add them."""
    monkeypatch.setattr(BR, "OBJECTIVE_BAND", 0.0)
    monkeypatch.setattr(BR, "OBJECTIVE_BAND_MIN", 0.0)
    monkeypatch.setattr(BR, "FLOOR_BAND", -np.inf)
    P = design_set()
    seen, passes = [], []
    real = BR.solve_tuning_nlp

    def spy(bank, *a, **k):
        seen.append(len(bank))
        passes.append(real(bank, *a, **k))
        return passes[-1]

    monkeypatch.setattr(BR, "solve_tuning_nlp", spy)
    sol = BR.solve_on_binding_rows(P, DESIGN, BOUNDS)
    assert seen[0] <= 2 and len(seen) >= 2 and seen == sorted(seen)  # rows were added, never removed
    _meets_every_row(P, sol.params, sol.t)
    # every pass counted
    assert (sol.iterations, sol.evaluations) == (sum(q.iterations for q in passes), sum(q.evaluations for q in passes))
    monkeypatch.undo()
    whole = BR.solve_on_binding_rows(design_set(), DESIGN, BOUNDS)
    assert abs(P.score(sol.params)[0] - design_set().score(whole.params)[0]) < 1e-4


def test_a_lost_pole_poses_every_row(design_set):
    P = design_set()
    ev = P.evaluation(DESIGN)
    lost = dataclasses.replace(ev, converged=np.zeros_like(ev.converged))
    assert len(BR.binding_rows(P, lost, DESIGN)) == len(P.plants.bank)


def test_the_corners_from_the_nominal_poles_are_the_corners_from_zero_gain(design_set):
    P = design_set()
    nominal = P.evaluation(DESIGN)
    base = P.plants.base_rows
    rows = np.repeat(base, len(BOX))
    cs = np.tile(np.asarray(BOX, float), (len(base), 1))
    bank = P.plants.bank.at_corners(rows, cs[:, 0].astype(int), cs[:, 1])
    fresh = evaluate(bank, DESIGN)
    assert fresh.converged.all()
    _, jumped = E._newton_rows(bank, DESIGN, nominal.z[rows], 8)
    # both paths are taken: most corners jump, some move too far and are continued
    assert 0 < jumped.sum() < len(rows)
    near = evaluate_near(bank, DESIGN, nominal.z[rows])
    assert near.converged.all()
    np.testing.assert_allclose(near.z, fresh.z, rtol=0, atol=1e-10)
    np.testing.assert_allclose(near.zeta, fresh.zeta, rtol=0, atol=1e-8)
    np.testing.assert_allclose(near.frequency_hz, fresh.frequency_hz, rtol=1e-9)
    # a row without poles to start from is continued from g = 0 too
    z0 = nominal.z[rows].copy()
    z0[0, 0] = np.nan
    np.testing.assert_allclose(evaluate_near(bank, DESIGN, z0).z, fresh.z, rtol=0, atol=1e-10)


def test_a_row_below_the_bound_is_reported_as_broken(design_set):
    """The bound t holds only where it was posed: the row with the lowest ζ₁, left out,
    is below the t of the others and must come back, and nothing else (DESIGN keeps every
    floor and the force range on this set)."""
    P = design_set()
    J = P.objective.of(P.evaluation(DESIGN))
    worst = int(np.argmin(J))
    posed = np.setdiff1d(np.arange(len(J)), [worst])
    assert list(BR._violated_rows(P, DESIGN, float(J[posed].min()), posed)) == [worst]
    assert BR._violated_rows(P, DESIGN, float(J.min()), posed).size == 0


def test_a_jump_that_has_not_converged_is_refused(design_set):
    """One Newton step from poles 1e-7 off moves them by about 1e-7: not the 1e-9 the
    acceptance asks, so every row must be refused and left to the continuation, even
    though the step took the residual close to zero (Newton squares the error)."""

    P = design_set()
    nominal = P.evaluation(DESIGN)
    bank = P.plants.bank
    _, ok = E._newton_rows(bank, DESIGN, nominal.z * (1 + 1e-7), 1)
    assert not ok.any()
    _, ok = E._newton_rows(bank, DESIGN, nominal.z, 1)  # from the poles themselves: every row
    assert ok.all()
