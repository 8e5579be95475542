"""Loads and verdicts by named design code: the figures each source publishes, the
simulated response against the single-mode resonance formula the codes' hand methods
rest on, refusals of loads a code does not define, and the problem/CLI plumbing."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from ribbonopt.errors import ProblemError
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario
from ribbonopt import codes as dc
from ribbonopt.codes import hivoss, setra, uk_na, young
from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.loads import LoadCase, load_cases


def _with_code(problem, code, **options):
    return dataclasses.replace(problem, simulation=dataclasses.replace(problem.simulation, design_code=code, **options))


# --- the published figures ------------------------------------------------------------------

@pytest.mark.parametrize("f, psi", [(1.0, 0.0), (1.25, 0.0), (1.475, 0.5), (1.7, 1.0), (2.1, 1.0), (2.2, 0.5),
                                    (2.3, 0.0), (2.5, 0.0), (3.4, 0.25), (4.2, 0.25), (4.4, 0.125), (4.6, 0.0)])
def test_hivoss_psi_is_the_guideline_trapezoids(f, psi):
    assert hivoss.hivoss_psi(f) == pytest.approx(psi, abs=1e-12)


def test_hivoss_equivalent_number_below_and_from_one_person_per_m2():
    # n′ = 10.8 √(ζ n)/S for d < 1 P/m², 1.85 √n/S from 1 P/m²; TC1 is 15 persons
    assert hivoss.equivalent_pedestrians("TC2", 100.0, 0.005) == pytest.approx((20.0, 10.8 * math.sqrt(0.1) / 100))
    assert hivoss.equivalent_pedestrians("TC4", 100.0, 0.005) == pytest.approx((100.0, 0.185))
    assert hivoss.equivalent_pedestrians("TC1", 50.0, 0.01)[0] == 15.0


@pytest.mark.parametrize("f, psi, harmonic", [(1.0, 0.0, 1), (1.35, 0.5, 1), (1.9, 1.0, 1), (2.35, 0.5, 1),
                                              (2.6, 0.0, 1), (3.0, 0.5, 2), (3.8, 1.0, 2), (4.6, 0.5, 2), (5.0, 0.0, 2)])
def test_setra_psi_over_its_frequency_ranges(f, psi, harmonic):
    assert setra.setra_psi(f) == pytest.approx((psi, harmonic), abs=1e-12)


def test_setra_cases_by_footbridge_class():
    area, zeta = 100.0, 0.005
    ii = dc.crowd_load(dc.CodeOptions("setra", setra_class="II"), 1.9, area_m2=area, zeta=zeta, span_m=50,
                       effective_span=50)
    n = 0.8 * area  # case 1, dense crowd: d × 280 N × 10.8 √(ζ/n) × ψ
    assert ii.description["case"] == 1 and ii.amplitude_N_per_m2 == pytest.approx(0.8 * 280 * 10.8 * math.sqrt(zeta / n))
    i = dc.crowd_load(dc.CodeOptions("setra", setra_class="I"), 1.9, area_m2=area, zeta=zeta, span_m=50,
                      effective_span=50)  # case 2, very dense: 1.0 × 280 N × 1.85 √(1/n)
    assert i.description["case"] == 2 and i.amplitude_N_per_m2 == pytest.approx(280 * 1.85 / math.sqrt(area))
    i3 = dc.crowd_load(dc.CodeOptions("setra", setra_class="I"), 3.8, area_m2=area, zeta=zeta, span_m=50,
                       effective_span=50)  # case 3, second harmonic: 70 N
    assert i3.description["case"] == 3 and i3.amplitude_N_per_m2 == pytest.approx(70 * 1.85 / math.sqrt(area))
    iii3 = dc.crowd_load(dc.CodeOptions("setra", setra_class="III"), 3.8, area_m2=area, zeta=zeta, span_m=50,
                         effective_span=50)
    assert iii3.amplitude_N_per_m2 == 0.0 and iii3.description["case"] is None


def test_uk_na_tables_and_figures():
    assert {c: v[:2] for c, v in uk_na.UK_BRIDGE_CLASSES.items()} == {"A": (2, 0), "B": (4, 1), "C": (8, 2), "D": (16, 4)}
    assert [v[2] for v in uk_na.UK_BRIDGE_CLASSES.values()] == [0.0, 0.4, 0.8, 1.5]
    assert uk_na.UK_F0_N == {"walk": 280.0, "run": 910.0} and uk_na.UK_SPEED_M_PER_S == {"walk": 1.7, "run": 3.0}
    # Figure NA.8: walkers peak at 1.0 near 1.8–2.0 Hz, joggers at about 1.16 near 2.4 Hz
    f = np.linspace(0.5, 8.0, 1501)
    kw = np.array([uk_na.uk_k_factor(x, "walk") for x in f])
    kj = np.array([uk_na.uk_k_factor(x, "run") for x in f])
    assert kw.max() == pytest.approx(1.0) and 1.8 <= f[kw.argmax()] <= 2.0
    assert kj.max() == pytest.approx(1.16) and f[kj.argmax()] == pytest.approx(2.4)
    # Figure NA.9: γ grows with damping and falls with span; at the figure's nodes it is the reading
    assert uk_na.uk_gamma_group(0.0, 10.0) == pytest.approx(0.68)
    assert uk_na.uk_gamma_group(0.2, 300.0) == pytest.approx(0.513)
    assert uk_na.uk_gamma_group(0.1, 13.0) > uk_na.uk_gamma_group(0.02, 13.0) > uk_na.uk_gamma_group(0.02, 30.0)
    assert uk_na.uk_gamma_crowd(0.1) == pytest.approx(0.115)


@pytest.mark.parametrize("k, limit", [((1.0, 1.0, 1.0, 1.0), 1.0), ((1.3, 1.0, 1.0, 1.0), 1.3),
                                      ((0.6, 0.7, 0.7, 1.0), 0.5), ((1.6, 1.6, 1.1, 1.0), 2.0)])
def test_uk_na_comfort_limit_is_bounded(k, limit):
    # a_lim = 1.0 k1 k2 k3 k4 m/s², held within 0.5 ≤ a_lim ≤ 2.0
    v = dc.verdict(dc.CodeOptions("uk_na", uk_site_factors=k), 0.9)
    assert v["limit_m_per_s2"] == pytest.approx(limit) and v["passes"] == (0.9 <= limit)


def test_young_coefficients():
    # mean α₁ = 0.37 (f − 0.95): the issue's ≈ 0.14 at this bridge's 1.33 Hz; capped at 0.5
    assert young.young_alpha(1, 1.33) == pytest.approx(0.37 * 0.38)
    assert young.young_alpha(1, 2.8) == 0.5 and young.young_alpha(1, 2.8, "design") == 0.56
    assert young.young_alpha(2, 4.0) == pytest.approx(0.054 + 0.0044 * 4.0)
    assert young.young_alpha(4, 8.0, "design") == pytest.approx(0.013 + 0.0065 * 8.0)


@pytest.mark.parametrize("code, peak, cls, passes", [
    ("hivoss", 0.49, "CL1", True), ("hivoss", 1.2, "CL3", False), ("bachmann_ammann", 2.6, "CL4", False),
    ("setra", 0.7, "mean", True), ("setra", 2.6, "unacceptable", False), ("young", 0.69, "within EN 1990", True),
    ("young", 0.71, "above EN 1990", False)])
def test_verdicts_follow_the_codes_limits(code, peak, cls, passes):
    v = dc.verdict(dc.CodeOptions(code), peak)
    assert (v["class"], v["passes"]) == (cls, passes)


@pytest.mark.parametrize("code, kind, words", [
    ("setra", "walk", "'setra' defines no walk load; walk loads are defined by bachmann_ammann, hivoss, uk_na, young"),
    ("hivoss", "jump", "jump loads are defined by bachmann_ammann"),
    ("young", "run", "run loads are defined by bachmann_ammann, uk_na")])
def test_a_code_refuses_loads_it_does_not_define(code, kind, words):
    with pytest.raises(ProblemError, match=words):
        dc.person_load(dc.CodeOptions(code), kind, 1.5, 700.0, zeta=0.005, effective_span=13.0)


def test_uk_na_class_a_has_no_joggers_and_no_crowd():
    a = dc.CodeOptions("uk_na", uk_bridge_class="A")
    with pytest.raises(ProblemError, match="no joggers"):
        dc.person_load(a, "run", 2.5, 700.0, zeta=0.005, effective_span=13.0)
    with pytest.raises(ProblemError, match="no crowd"):
        dc.crowd_load(a, 1.5, area_m2=15.0, zeta=0.005, span_m=13.0, effective_span=13.0)


def test_effective_span_of_one_and_two_half_waves():
    x = (np.arange(200) + 0.5) * 13.0 / 200
    assert uk_na.effective_span_m(np.sin(np.pi * x / 13.0), x) == pytest.approx(13.0)
    assert uk_na.effective_span_m(np.sin(2 * np.pi * x / 13.0), x) == pytest.approx(6.5)


def test_the_docs_figures_of_the_default_bridge(default_problem):
    """docs/simulate.md: TC3 puts 7.8 people on the deck and lowers f₁ from 1.334 to
    1.287 Hz (3.5 %, sixteen times ζ₁); HiVoSS's walker at 1.33 Hz is 52 N against
    Bachmann & Ammann's 294 N; the UK NA's S_eff is 13 m (λ = 0.634)."""
    sim = Simulator(default_problem, None)
    load = sim.load(LoadCase("crowd", 1.0))
    f0 = float(sim.model.modes.frequencies_hz[0])
    z1 = float(sim.model.damping_ratios[0])
    assert round(load.description["persons"], 1) == 7.8
    assert (round(f0, 3), round(load.pacing_hz, 3)) == (1.334, 1.287)
    drop = 1 - load.pacing_hz / f0
    assert round(100 * drop, 1) == 3.5 and round(drop / z1) == 16
    G = 75.0 * default_problem.bridge.gravity_m_per_s2
    assert round(280.0 * hivoss.hivoss_psi(f0)) == 52 and round(0.4 * G) == 294
    x = (np.arange(200) + 0.5) * 13.0 / 200
    shape = sim.model.chain.layout.interpolation_matrix(x) @ sim.model.modes.shapes[:, 0]
    assert uk_na.effective_span_m(shape, x) == pytest.approx(13.0)


# --- the simulated response -----------------------------------------------------------------

def _locked_in_amplitude(t, a, f_hz, T):
    """Amplitude at f over the last two seconds, centred at T − 1, allowing a linear envelope."""
    w = 2 * np.pi * f_hz
    last = t > T - 2.0
    A = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last]), np.ones(last.sum()), t[last] - T])
    c = np.linalg.lstsq(np.column_stack([A, A[:, :2] * (t[last] - (T - 1))[:, None]]), a[last], rcond=None)[0]
    return float(np.hypot(c[0], c[1]))


@pytest.mark.parametrize("code", ["hivoss", "setra", "uk_na"])
def test_crowd_builds_up_as_the_single_mode_formula_says(default_problem, code):
    """The code's crowd on the uncontrolled bridge for 20 s: the midspan envelope is
    a_ss (1 − e^{−ζωt}) with a_ss = |c·φ| p₀ b ∫|φ| dx / (2ζ), φ mass-normalised mode 1 of
    the deck with the crowd on it, the integral by quadrature of its deck shape. The
    formula leaves out the off-resonant modes and the sag's nonlinearity, each below
    1 % at these centimetre amplitudes (test_simulate: the linear limit holds to 1 %),
    hence 2 %. The default pacing is the occupied deck's f₁, so this is resonance."""
    T = 20.0
    pr = _with_code(default_problem, code)
    out = Simulator(pr, None).simulate(LoadCase("crowd", T, pedestrian_mass_kg=75.0))
    d = out.load
    L, b = pr.bridge.length_m, pr.bridge.deck_width_m
    k = max(1, int(round(d["persons"])))
    crowd = PedestrianScenario("crowd", (75.0 * d["persons"] / k,) * k, tuple((np.arange(k) + 0.5) * L / k))
    res = analyse_model(pr, crowd)
    f1, z1 = float(res.modes.frequencies_hz[0]), float(res.damping_ratios[0])
    assert d["pacing_hz"] == pytest.approx(f1, rel=1e-9)
    phi = res.modes.mass_normalised[:, 0]
    x = np.linspace(0.0, L, 20001)
    modal_force = d["load_amplitude_N_per_m2"] * b * np.trapezoid(np.abs(res.chain.layout.interpolation_matrix(x) @ phi), x)
    a_ss = abs(float(res.chain.midspan_row @ phi)) * modal_force / (2 * z1)
    r = out.run("uncontrolled")
    assert r.metrics["within_model_range"]
    measured = _locked_in_amplitude(r.series.t_s, r.series.y[:, out.slices["midspan"][0]], f1, T)
    assert measured == pytest.approx(a_ss * (1 - np.exp(-z1 * 2 * np.pi * f1 * (T - 1))), rel=0.02)


@pytest.mark.parametrize("code, first_harmonic", [
    ("hivoss", lambda f, G: 280.0 * hivoss.hivoss_psi(f)),
    ("young", lambda f, G: young.young_alpha(1, f) * G),
    ("uk_na", lambda f, G: 280.0 * uk_na.uk_k_factor(f, "walk") * math.sqrt(1 + uk_na.uk_gamma_group(2 * math.pi * 0.0022, 13.0) * 3))])
def test_walking_on_the_spot_builds_up_with_the_codes_first_harmonic(default_problem, code, first_harmonic):
    """Walkers on the spot at midspan at the occupied deck's f₁ (UK NA: class B's group of
    four): the envelope of a_ss = (c·φ)² A₁ / (2ζ) with the code's first-harmonic
    amplitude A₁; the higher harmonics are off resonance and outside the lock-in."""
    T, m = 12.0, 75.0
    pr = _with_code(default_problem, code)
    persons = 4 if code == "uk_na" else 1
    res = analyse_model(pr, PedestrianScenario("walkers", (m,) * persons, (6.52,) * persons))
    f1, z1 = float(res.modes.frequencies_hz[0]), float(res.damping_ratios[0])
    out = Simulator(pr, None).simulate(LoadCase("walk", T, pacing_hz=f1, speed_m_per_s=0.0, position_m=6.52,
                                                pedestrian_mass_kg=m))
    assert out.load["persons"] == persons
    phi = res.modes.mass_normalised[:, 0]
    A1 = first_harmonic(f1, m * pr.bridge.gravity_m_per_s2)
    a_ss = float(res.chain.midspan_row @ phi) ** 2 * A1 / (2 * z1)
    r = out.run("uncontrolled")
    measured = _locked_in_amplitude(r.series.t_s, r.series.y[:, out.slices["midspan"][0]], f1, T)
    assert measured == pytest.approx(a_ss * (1 - np.exp(-z1 * 2 * np.pi * f1 * (T - 1))), rel=0.02)


# --- problem file and command line ------------------------------------------------------------

def test_problem_file_choices_are_the_codes_tables():
    """The loader's choices are the registry's: every code, and each code's classes as the
    code's own tables define them (defined once, in ribbonopt.codes)."""
    assert tuple(dc.DESIGN_CODES) == ("bachmann_ammann", "hivoss", "setra", "uk_na", "young")
    opts = dc.option_keys()
    assert opts["hivoss_traffic_class"].choices == tuple(hivoss.TRAFFIC_CLASSES)
    assert opts["setra_class"].choices == tuple(setra.SETRA_CLASSES) == ("I", "II", "III")
    assert opts["uk_bridge_class"].choices == tuple(uk_na.UK_BRIDGE_CLASSES) == ("A", "B", "C", "D")
    assert opts["hivoss_required_class"].choices == tuple(n for n, _ in hivoss.COMFORT_LIMITS_M_PER_S2[:3])
    assert opts["setra_required_comfort"].choices == tuple(n for n, _ in setra.SETRA_LEVELS_M_PER_S2[:3])


def test_standard_set_is_what_the_code_defines(default_problem):
    cases = {c: load_cases(_with_code(default_problem, c)) for c in dc.DESIGN_CODES}
    kinds = {c: [lc.kind for lc in v] for c, v in cases.items()}
    assert kinds == {"bachmann_ammann": ["free", "walk", "run", "jump", "crowd"], "hivoss": ["free", "walk", "crowd"],
                     "setra": ["free", "crowd"], "uk_na": ["free", "walk", "run", "crowd"], "young": ["free", "walk"]}
    # each case's folder names its code, so '--load all --design-code X' never replaces another code's cases;
    # the bare names are the default code's, and HiVoSS crowds are the same load under both HiVoSS codes
    labels = {c: [lc.label for lc in v] for c, v in cases.items()}
    assert labels == {"bachmann_ammann": ["free", "walk", "run", "jump", "crowd_TC3"],
                      "hivoss": ["free", "walk_hivoss", "crowd_TC3"], "setra": ["free", "crowd_setra_II"],
                      "uk_na": ["free", "walk_uk_na_B", "run_uk_na_B", "crowd_uk_na_B"],
                      "young": ["free", "walk_young_mean"]}


def test_problem_file_names_the_code_and_bad_values_are_refused(tmp_path):
    from ribbonopt.problem.loader import load_problem

    text = open("problems/tub_setup_a.toml").read()
    good = tmp_path / "uk.toml"
    assert text.count("[simulation]\n") == 1
    good.write_text(text.replace("[simulation]\n", '[simulation]\ndesign_code = "uk_na"\nuk_bridge_class = "C"\n'
                                                    'uk_site_factors = [1.3, 1.0, 1.1, 1.0]\n'))
    sim = load_problem(str(good)).simulation
    assert (sim.code_options().design_code, sim.uk_bridge_class, sim.uk_site_factors) == ("uk_na", "C", (1.3, 1.0, 1.1, 1.0))
    for key, value, words in [("design_code", '"eurocode"', "'eurocode' is not one of"),
                              ("setra_class", '"IV"', "'IV' is not one of 'I', 'II', 'III'"),
                              ("uk_site_factors", "[1.0, 1.0]", "expected 4 values, got 2"),
                              ("hivoss_required_class", '"CL4"', "'CL4' is not one of")]:
        bad = tmp_path / f"{key}.toml"
        bad.write_text(text.replace("[simulation]\n", f"[simulation]\n{key} = {value}\n"))
        with pytest.raises(ProblemError, match=words) as e:
            load_problem(str(bad))
        assert key in str(e.value) and str(bad) in str(e.value)


def test_cli_design_code_option_writes_the_codes_verdict(tmp_path, fitted_problem, capsys):
    from ribbonopt.cli.main import main
    from ribbonopt.control.loop.structure import ControllerParams
    from tuning_files import tuning_json

    # the model's bridge alone: the shipped file's declared vertices would each be simulated too
    t = tmp_path / "t.json"
    t.write_text(json.dumps(tuning_json(fitted_problem, ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration",
                                                                          1.33, (-1.0,), 1e-3))))
    rc = main(["simulate", fitted_problem.source_file, "--load", "crowd", "--design-code", "setra", "--duration", "6",
               "--controller", str(t), "--results", str(tmp_path), "--json", "--no-figures"])
    assert rc == 0
    js = json.loads((tmp_path / "tub_setup_a" / "simulation" / "crowd_setra_II" / "simulation.json").read_text())
    v = js["runs"]["controlled"]["verdict"]
    assert js["load"]["design_code"] == "setra" and js["load"]["case"] == 1
    assert v["design_code"] == "setra" and v["limit_m_per_s2"] == 1.0
    rc = main(["simulate", fitted_problem.source_file, "--load", "jump", "--design-code", "hivoss",
               "--controller", str(t), "--results", str(tmp_path), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2 and "jump loads are defined by bachmann_ammann" in err and "Traceback" not in err
