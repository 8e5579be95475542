"""Declared plant uncertainty (prestress, bearing stiffness, mass, force-loop speed,
timing) and the jitter margin: a variant's plant is the plant of the problem file edited
by hand, a timing offset across a sample boundary is the same loop by the continuation
and by LAPACK, the box's vertices and draws, the problem-file keys, the identified
intervals, and the small-gain jitter margin against two independent routes. The design
over such a box end to end is in tests/test_uncertainty_design.py (slow)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import force_loop, undeclared_text
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.checks.certify import loop_realisation, verify_design
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.checks.jitter import jitter_margin
from ribbonopt.control.checks.margins import design_margins
from ribbonopt.control.plant.variants import NOMINAL, PlantVariant, plant_variants, random_variants, variant_from_record
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.loop.directions import loop_directions as _directions
from ribbonopt.errors import ProblemError
from ribbonopt.model.analysis import build_chain
from ribbonopt.problem.loader import load_problem
from ribbonopt.problem.schema import PedestrianScenario

DESIGN = ControllerParams((5737.0,), 0.1595, 0.2, 1.6, "acceleration", 1.33, (-1.0,), 1e-3)
SCENARIOS = [PedestrianScenario("empty"), PedestrianScenario("group", (80.0,) * 6, (5.5, 6.0, 6.5, 7.0, 7.5, 8.0)),
             PedestrianScenario("quarter", (75.0,) * 3, (3.0, 3.3, 3.6))]


def _plants(problem, variants=None, loop=None):
    ch = build_chain(problem)
    return build_plants(problem, SCENARIOS, loop or force_loop(problem), 1e-3, chain=ch,
                        directions=_directions(problem, ch, 0, 0), variants=variants)


def _edited(tmp_path, old: str, new: str):
    text = undeclared_text()
    assert old in text
    f = tmp_path / "edited.toml"
    f.write_text(text.replace(old, new))
    return load_problem(f)


@pytest.mark.parametrize("variant, old, new", [
    (PlantVariant(prestress_N=330000.0), "prestress_N = 300000 ", "prestress_N = 330000 "),
    (PlantVariant(bearing_stiffness_N_per_m=5e6), "bearing_stiffness_N_per_m = 7356000", "bearing_stiffness_N_per_m = 5000000"),
    (PlantVariant(mass_scale=1.07), "total_mass_kg = 4336 ", f"total_mass_kg = {4336 * 1.07!r} "),
])
def test_a_variant_is_the_problem_file_edited_by_hand(default_problem, tmp_path, variant, old, new):
    """The variant's parameters enter the model where the edited file's do: the same
    open-loop frequencies and the same closed-loop poles. The loop is the same (the
    force loop is fitted to the muscle, not to the bridge)."""
    loop = force_loop(default_problem)
    by_variant = _plants(default_problem, [variant] * len(SCENARIOS), loop)
    by_hand = _plants(_edited(tmp_path, old, new), None, loop)
    np.testing.assert_allclose(by_variant.open_loop_hz, by_hand.open_loop_hz, rtol=1e-10)
    a, b = evaluate(by_variant.bank, DESIGN), evaluate(by_hand.bank, DESIGN)
    np.testing.assert_allclose(a.z, b.z, rtol=1e-9, atol=1e-12)
    nominal = _plants(default_problem, None, loop)
    assert np.abs(nominal.open_loop_hz[:, 0] - by_variant.open_loop_hz[:, 0]).max() > 1e-3  # it does move
    assert by_variant.scenarios[0].name == f"empty @ {variant.label()}"
    assert list(by_variant.nominal_rows) == [] and list(by_variant.base_rows) == [0, 1, 2]


def test_a_slower_force_loop_is_the_fitted_one_at_a_lower_frequency(default_problem):
    """Time constants ×λ: the loop's response at f is the fitted loop's at λ f (the
    transport delay aside, which is the timing's dimension)."""
    loop = force_loop(default_problem)
    slow = PlantVariant(force_loop_time_scale=1.5).loop(loop)
    f = np.linspace(0.5, 60, 50)
    no_delay = dataclasses.replace(loop, delay_s=0.0)
    np.testing.assert_allclose(np.abs(slow.response(f)), np.abs(no_delay.response(1.5 * f)), rtol=1e-12)
    assert slow.delay_s == loop.delay_s


def test_a_timing_offset_across_a_sample_boundary_is_one_loop_by_two_routes(default_problem):
    """The force loop's 0.88 ms transport delay plus 0.4 ms crosses into the next sample:
    that plant's input delay is one sample longer. Joined with the nominal plants the
    bank shares the shorter delay and carries the extra sample per row; the continuation
    on it finds eigenvalues LAPACK finds on the variant's own sampled loop."""
    loop = force_loop(default_problem)
    assert 0 < loop.delay_s < 1e-3 < loop.delay_s + 4e-4
    late = _plants(default_problem, [PlantVariant(loop_delay_offset_s=4e-4)] * len(SCENARIOS))
    nominal = _plants(default_problem)
    both = nominal.join(late)
    assert both.bank.m == 0 and both.bank.delay_shift.tolist() == [0, 0, 0, 1, 1, 1]
    assert late.bank.m == 1
    ev = evaluate(both.bank, DESIGN)
    np.testing.assert_allclose(ev.z[3:], evaluate(late.bank, DESIGN).z, rtol=1e-12)  # rebasing is exact
    lap = verify_design(list(late.sampled), DESIGN, (0,))  # its own sampled loop, its own delay line
    assert lap.max_mismatch < 1e-6
    np.testing.assert_allclose(ev.zeta[3:], lap.zeta, atol=1e-6)
    assert not np.allclose(ev.zeta[:3], ev.zeta[3:], atol=1e-5)  # 0.4 ms does move the poles


def test_the_box_of_plants_has_its_vertices_and_seeded_draws(fitted_problem):
    assert plant_variants(fitted_problem.tuning, fitted_problem.bridge) == []  # nothing declared
    spec = dataclasses.replace(fitted_problem.tuning, prestress_range_N=(270e3, 330e3), mass_scale_range=(1.0, 1.05),
                               sample_jitter_s=2e-4)
    v = plant_variants(spec, fitted_problem.bridge)
    # prestress {270, 330} kN × mass {1, 1.05} × timing {−0.2, +0.2} ms: 8 vertices, none the model
    assert len(v) == 8 and NOMINAL not in v and len(set(v)) == 8
    assert {w.prestress_N for w in v} == {270e3, 330e3} and {w.loop_delay_offset_s for w in v} == {-2e-4, 2e-4}
    d1, d2 = (random_variants(spec, fitted_problem.bridge, 50, 3) for _ in range(2))
    assert d1 == d2  # seeded
    p = np.array([w.prestress_N for w in d1])
    assert p.min() >= 270e3 and p.max() <= 330e3 and p.std() > 10e3
    assert all(w.force_loop_time_scale == 1 for w in d1)  # undeclared dimensions stay at the model


def test_a_recorded_variant_is_read_back_and_checked():
    v = PlantVariant(prestress_N=3.3e5, mass_scale=0.95, loop_delay_offset_s=-2e-4)
    assert variant_from_record(v.to_json(), "t.json", "design_scenarios[3]") == v
    assert variant_from_record({}, "t.json", "x") == NOMINAL
    for bad in ({"mass_scale": 50.0}, {"prestress_N": "3e5"}, {"loop_delay_offset_s": float("nan")},
                {"force_loop_time_scale": True}):
        with pytest.raises(ProblemError) as e:
            variant_from_record(bad, "t.json", "design_scenarios[3]")
        assert f"design_scenarios[3].{next(iter(bad))}" in str(e.value)


def test_problem_file_declares_the_box_of_plants(tmp_path):
    text = undeclared_text()
    good = tmp_path / "plants.toml"
    good.write_text(text + "\n[tuning]\nprestress_range_N = [270000, 330000]\nbearing_stiffness_range_N_per_m = "
                    "[5e6, 9e6]\nmass_scale_range = [0.95, 1.05]\nforce_loop_time_scale = [0.8, 1.5]\n"
                    "sample_jitter_ms = 0.2\n")
    t = load_problem(good).tuning
    assert t.prestress_range_N == (270e3, 330e3) and t.bearing_stiffness_range_N_per_m == (5e6, 9e6)
    assert t.mass_scale_range == (0.95, 1.05) and t.force_loop_time_scale == (0.8, 1.5)
    assert t.sample_jitter_s == pytest.approx(2e-4) and t.plant_uncertain and not t.loop_uncertain
    for key, value, words in [("prestress_range_N", "[310000, 330000]", r"around \[bridge\] prestress_N = 300000"),
                              ("bearing_stiffness_range_N_per_m", "[1e6, 2e6]", "around the bearing stiffness"),
                              ("mass_scale_range", "[1.01, 1.1]", "around the modelled mass"),
                              ("mass_scale_range", "[0.2, 1.1]", "below the allowed minimum"),
                              ("force_loop_time_scale", "[1.2, 2]", "around the fitted force loop"),
                              ("sample_jitter_ms", "0.5", "below half the sample time"),
                              ("prestress_range_N", "[-1, 330000]", "must be > 0")]:
        bad = tmp_path / "bad.toml"
        bad.write_text(text + f"\n[tuning]\n{key} = {value}\n")
        with pytest.raises(ProblemError, match=words) as e:
            load_problem(bad)
        assert key in str(e.value)


def test_narrow_identified_intervals_are_declared_in_the_identified_file(fitted_problem):
    """A fit that pins the prestress to ±5 % and the mass to ±2 % declares both; the
    bearing stiffness, known to ±80 %, keeps its prior value, is not declared, and is named."""
    from ribbonopt.identify.parameters import declared_uncertainty, judge_parameters
    from ribbonopt.identify.stage import updated_problem

    fit = type("Fit", (), {})()
    fit.parameters = ("prestress_N", "bearing_stiffness_N_per_m", "mass_scale")
    fit.start = np.array([3e5, 7.356e6, 1.0])
    fit.prior_sd = np.array([9e4, 3.678e6, 0.1])
    fit.values = np.array([2.9e5, 7e6, 1.1])
    fit.ci95 = np.array([[2.9e5 * 0.95, 2.9e5 * 1.05], [7e6 * 0.2, 7e6 * 1.8], [1.1 * 0.98, 1.1 * 1.02]])
    params = judge_parameters(fit)
    declared = declared_uncertainty(params, fitted_problem.tuning)
    raw, header = updated_problem(fitted_problem, params, {}, configuration="test", declared=declared)
    t = raw["tuning"]
    assert t["prestress_range_N"] == pytest.approx([2.755e5, 3.045e5])
    assert t["mass_scale_range"] == pytest.approx([0.98, 1.02])  # relative to the masses written scaled
    assert "bearing_stiffness_range_N_per_m" not in t
    assert raw["bridge"]["bearing_stiffness_N_per_m"] == 7.356e6 and raw["bridge"]["prestress_N"] == 2.9e5
    assert "not identified by the data" in header and "bearing_stiffness_N_per_m" in header


# the jitter margin -------------------------------------------------------------------


@pytest.fixture(scope="module")
def nominal(default_problem):
    return _plants(default_problem)


def test_the_jitter_margin_never_exceeds_the_constant_delay_that_destabilises(nominal):
    """A constant extra delay of N samples is one of the patterns the criterion covers,
    so the margin N* cannot exceed the extra delay at which the eigenvalue scan of
    control/checks/margins.py puts a mode at zero damping (on the default design the two are
    8.8 and 9.9 samples on the empty deck: the criterion is not loose here)."""
    floors = np.zeros(nominal.open_loop_zeta.shape[1])
    scan = design_margins(nominal.bank, DESIGN, floors, tuple(s.name for s in nominal.scenarios))
    to_zero = np.nanmin(scan.extra_delay_to_zero_s, axis=1) / 1e-3
    for i, sp in enumerate(nominal.sampled):
        jm = jitter_margin(sp, DESIGN)
        assert 1 <= jm.samples <= to_zero[i] + 1e-6, (nominal.scenarios[i].name, jm.samples, to_zero[i])
        assert jm.certified_whole_samples < jm.samples <= jm.certified_whole_samples + 1
        if i == 0:  # the figures docs/control.md quotes
            assert (round(jm.samples, 1), round(to_zero[0], 1)) == (8.8, 9.9)


def test_the_jitter_margin_is_the_state_space_closed_loop_norm(nominal):
    """The transfer-function route (residues, filter, Lagrange taps) against the closed
    loop built as a state space with its delay line, solved at each frequency: the peak
    of |(1 − z⁻¹) G/(1 − G)| agrees to 1e-6."""
    sp = nominal.sampled[0]
    jm = jitter_margin(sp, DESIGN)
    A, B, C, D = loop_realisation(sp, DESIGN)
    assert np.abs(D).max() == 0  # no direct feed-through: u = C x
    w0 = 2 * np.pi * jm.peak_hz * sp.Ts
    w = w0 * (1 + np.linspace(-0.02, 0.02, 401))
    Acl = A + B @ C  # positive feedback: w = u
    eye = np.eye(A.shape[0])
    lev = [abs((1 - np.exp(-1j * x)) * (C @ np.linalg.solve(np.exp(1j * x) * eye - Acl, B))[0, 0]) for x in w]
    assert max(lev) == pytest.approx(jm.peak, rel=1e-6)
