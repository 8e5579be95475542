"""Tuning objectives: one registry, exact gradients, and each design best for its own objective."""

from __future__ import annotations

import dataclasses
import typing

import numpy as np
import pytest

from conftest import force_loop, undeclared_text
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.tuner.objectives import OBJECTIVES
from ribbonopt.control.plant.scenarios import ScenarioSpace, design_scenarios
from ribbonopt.control.loop.sensitivity import pole_gradient
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.tuner.starts import solve_from_starts
from ribbonopt.control.loop.directions import loop_directions as _directions
from ribbonopt.control.tuner.floors import available_force_along as _available_force_along, design_floors
from ribbonopt.model.analysis import build_chain
from ribbonopt.problem.schema import TuningSpec

# set-up A's shipped design (docs/control.md)
DESIGN = ControllerParams((6403.053,), 0.15774, 0.2, 1.0, variant="acceleration", signs=(-1.0,), sample_time_s=1e-3)


def test_the_registry_and_the_schema_name_the_same_objectives():
    hints = typing.get_type_hints(TuningSpec)
    assert set(typing.get_args(hints["objective"])) == set(OBJECTIVES)
    assert TuningSpec().objective == "worst_zeta1"


def seeded_design_plants(p):
    """The plants of eight design scenarios of ``p`` (the seeded draw the tuner makes with
    seed 3 and 4 random ones) and the loop's directions."""
    chain = build_chain(p)
    dirs = _directions(p, chain, 0, 0)
    space = ScenarioSpace(p.bridge.length_m, p.tuning.max_pedestrians, p.tuning.pedestrian_mass_range_kg)
    scs = design_scenarios(space, n_random=4, seed=3)
    return build_plants(p, scs, force_loop(p), p.tuning.sample_time_s, chain=chain,
                        directions=dirs), dirs


def design_set_on(p, plants, dirs, spec=None) -> DesignSet:
    """The tuner's design set of ``plants`` (floors, ω₁, force range as tune makes them)."""
    spec = spec or p.tuning
    return DesignSet(spec, plants, design_floors(spec, plants.open_loop_zeta), 2 * np.pi * plants.open_loop_hz[:, 0],
                     _available_force_along(p, dirs), 0, 0, dirs)


@pytest.fixture(scope="module")
def design_set(default_problem):
    p = default_problem
    plants, dirs = seeded_design_plants(p)

    def make(objective: str) -> DesignSet:
        return design_set_on(p, plants, dirs, dataclasses.replace(p.tuning, objective=objective))

    return make


def test_decay_rate_is_zeta_times_omega_over_the_reference(design_set):
    P = design_set("worst_decay_rate")
    ev = evaluate(P.plants.bank, DESIGN)
    s = np.log(ev.z[:, 0]) / DESIGN.sample_time_s
    w_ref = abs(np.log(P.plants.bank.structural_z[0, 0])) / DESIGN.sample_time_s
    np.testing.assert_allclose(P.objective.of(ev), ev.zeta[:, 0] * np.abs(s) / w_ref, rtol=1e-12)
    # on the empty deck (scenario 0) the decay objective is within the frequency shift of ζ₁
    assert abs(P.objective.of(ev)[0] / ev.zeta[0, 0] - np.abs(s[0]) / w_ref) < 1e-12


@pytest.mark.parametrize("name", sorted(OBJECTIVES))
def test_objective_gradient_matches_finite_differences(design_set, name):
    P = design_set(name)
    bank = P.plants.bank.subset([0, 1, 2])
    ev, dz, dzeta = pole_gradient(bank, DESIGN)
    grad = P.objective.gradient(ev, dzeta, dz)
    for k, (field, h) in enumerate((("gain", 1e-3), ("delay", 1e-3), ("lowpass", 1e-5))):
        def at(step):
            if field == "gain":
                q = DESIGN.with_(gains_Ns_per_m=(DESIGN.gains_Ns_per_m[0] * (1 + step),))
                dx = DESIGN.gains_Ns_per_m[0] * step
            elif field == "delay":
                q = DESIGN.with_(delay_s=DESIGN.delay_s + step * DESIGN.sample_time_s)
                dx = step  # θ counts the delay in samples
            else:
                q = DESIGN.with_(lowpass_hz=DESIGN.lowpass_hz * (1 + step))
                dx = DESIGN.lowpass_hz * step
            return P.objective.of(evaluate(bank, q, steps=12, newton=8)), dx
        (jp, dx), (jm, _) = at(h), at(-h)
        fd = (jp - jm) / (2 * dx)
        np.testing.assert_allclose(grad[:, k], fd, rtol=2e-4, atol=1e-9 * np.abs(fd).max())


def test_each_design_is_the_better_one_for_its_own_objective(design_set):
    Pz, Pd = design_set("worst_zeta1"), design_set("worst_decay_rate")
    best_z, jz, _ = solve_from_starts(Pz, [DESIGN])
    best_d, jd, _ = solve_from_starts(Pd, [DESIGN])
    assert best_z is not None and best_d is not None
    # both meet every floor and the force range on the same scenarios
    for P, b in ((Pz, best_z), (Pd, best_d)):
        _, marg, fr, _ = P.score(b)
        assert marg >= -1e-7 and fr <= 1 + 1e-7
    # each wins on its own objective, by more than IPOPT's tolerance (1e-7 on the scaled
    # problem, 1e-6 allowed): the crowds lower ω₁, so the decay objective weighs them more
    assert Pz.score(best_z)[0] - Pz.score(best_d)[0] > 1e-5
    assert Pd.score(best_d)[0] - Pd.score(best_z)[0] > 1e-5


def test_the_problem_file_names_the_objective(tmp_path, default_problem):
    from ribbonopt.errors import ProblemError
    from ribbonopt.problem.loader import load_problem

    from conftest import undeclared_text

    text = undeclared_text(default_problem.source_file)
    assert "[tuning]" not in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text + '\n[tuning]\nobjective = "fastest"\n', encoding="utf-8")
    with pytest.raises(ProblemError) as err:
        load_problem(bad)
    msg = str(err.value)
    assert "objective" in msg and "fastest" in msg and "worst_decay_rate" in msg
    good = tmp_path / "good.toml"
    good.write_text(text + '\n[tuning]\nobjective = "worst_decay_rate"\n', encoding="utf-8")
    assert load_problem(good).tuning.objective == "worst_decay_rate"


def test_a_design_on_its_bound_comes_back_on_it_not_a_hair_outside(design_set):
    """IPOPT relaxes bounds by 1e-8; export refuses a filter corner below the problem's
    bound, so the solver's answer is put back on the bound (found by a study of set-up B)."""
    P = design_set("worst_zeta1")
    P = dataclasses.replace(P, spec=dataclasses.replace(P.spec, lowpass_bounds_hz=(2.0, 30.0)))
    best, _, sols = solve_from_starts(P, [DESIGN.with_(gains_Ns_per_m=(5738.7,), delay_s=0.1594, lowpass_hz=2.0)])
    for s in sols:
        lo, hi = P.spec.lowpass_bounds_hz
        assert lo <= s.params.lowpass_hz <= hi
        assert P.spec.gain_bounds_Ns_per_m[0] <= s.params.gains_Ns_per_m[0] <= P.spec.gain_bounds_Ns_per_m[1]
    assert best is not None and 2.0 <= best.lowpass_hz <= 2.0 * (1 + 1e-6)  # it wants lower (1.6 Hz unbounded)


def test_on_bounds_puts_a_hair_outside_back_on_the_bound():
    """What IPOPT's bound relaxation returned for set-up B's identified bridge (0.99999999 Hz)."""
    from ribbonopt.control.tuner.nlp import on_bounds

    bounds = {"gain": (0.0, 15000.0), "delay_samples": (0.0, 400.0), "lowpass_hz": (1.0, 30.0)}
    p = on_bounds(DESIGN.with_(lowpass_hz=0.9999999901366093, gains_Ns_per_m=(15000.0000001,), delay_s=0.4000000001),
                  bounds)
    assert (p.lowpass_hz, p.gains_Ns_per_m[0], p.delay_s) == (1.0, 15000.0, 0.4)
    assert on_bounds(DESIGN, bounds) == DESIGN


def _log_decrement(z, zeta, Ts, w_ref):
    return 2 * np.pi * zeta / np.sqrt(1 - zeta ** 2)


def _log_decrement_gradient(z, dzeta, dz, Ts, w_ref):
    zeta = np.abs(np.log(np.abs(z))) / np.abs(np.log(z))  # ζ = −Re s / |s|, s = ln z / Ts
    return 2 * np.pi * (1 - zeta ** 2)[..., None] ** -1.5 * dzeta


def test_a_registered_objective_is_loaded_and_tuned_for_touching_the_files_its_recipe_names(
        design_set, default_problem, tmp_path, monkeypatch):
    """A dummy objective, the logarithmic decrement δ = 2πζ/√(1−ζ²) of mode 1: registered
    in the objectives' registry alone, the loader still refuses it (the schema's Literal is
    the second file of the recipe); with both, the tuner maximises it. δ rises with ζ, so
    the max–min design for δ is the one for ζ₁ and its worst δ is δ(worst ζ₁)."""
    import inspect

    from ribbonopt.control.tuner import objectives
    from ribbonopt.errors import ProblemError
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.registry import RECIPES

    monkeypatch.setattr(objectives, "OBJECTIVES", dict(objectives.OBJECTIVES))
    objectives.register_objective(objectives.Objective("worst_log_decrement", "worst-case logarithmic decrement of "
                                                       "mode 1", _log_decrement, _log_decrement_gradient))
    with pytest.raises(ValueError, match="registered already"):
        objectives.register_objective(objectives.OBJECTIVES["worst_zeta1"])
    f = tmp_path / "delta.toml"
    f.write_text(undeclared_text() + '\n[tuning]\nobjective = "worst_log_decrement"\n', encoding="utf-8")
    with pytest.raises(ProblemError, match="worst_log_decrement"):
        load_problem(f)  # one file is not enough
    names = typing.get_args(typing.get_type_hints(TuningSpec)["objective"])
    monkeypatch.setitem(TuningSpec.__annotations__, "objective", typing.Literal[(*names, "worst_log_decrement")])
    assert load_problem(f).tuning.objective == "worst_log_decrement"
    touched = {inspect.getsourcefile(objectives.register_objective), inspect.getsourcefile(TuningSpec)}
    root = inspect.getsourcefile(objectives).split("ribbonopt/control/")[0] + "ribbonopt/"
    assert {t.removeprefix(root) for t in touched} == set(RECIPES["tuning objective"].files)

    Pz, Pd = design_set("worst_zeta1"), design_set("worst_log_decrement")
    bank = Pd.plants.bank.subset([0, 1, 2])
    ev, dz, dzeta = pole_gradient(bank, DESIGN)
    zeta = ev.zeta[:, 0]
    np.testing.assert_allclose(Pd.objective.of(ev), 2 * np.pi * zeta / np.sqrt(1 - zeta ** 2), rtol=1e-12)
    # its gradient, through the registry's entry, against central differences in the gain
    g, h = DESIGN.gains_Ns_per_m[0], 1e-3
    jp, jm = (Pd.objective.of(evaluate(bank, DESIGN.with_(gains_Ns_per_m=(g * (1 + s),)), steps=12, newton=8))
              for s in (h, -h))
    np.testing.assert_allclose(Pd.objective.gradient(ev, dzeta, dz)[:, 0], (jp - jm) / (2 * g * h), rtol=2e-4)
    best_z, _, _ = solve_from_starts(Pz, [DESIGN])
    best_d, _, _ = solve_from_starts(Pd, [DESIGN])
    worst_z, worst_d = Pz.score(best_z)[0], Pd.score(best_d)[0]
    # IPOPT's tolerance on the scaled problem is 1e-7 in ζ; δ ≈ 2πζ scales it by 2π
    assert abs(worst_d - _log_decrement(None, worst_z, None, None)) < 2 * np.pi * 1e-6
