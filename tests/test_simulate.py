"""The nonlinear closed-loop simulator: conservation, the linear limit, resonance,
the controller twin, actuator behaviour and bad load definitions."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sla

from ribbonopt.codegen.config import STATUS_BITS
from ribbonopt.control.controller import Controller
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario
from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.loads import DLF, LoadCase
from ribbonopt.simulate.plant import bridge_plant

DESIGN = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)


@pytest.fixture(scope="module")
def model(default_problem):
    return analyse_model(default_problem, PedestrianScenario("empty"))


@pytest.fixture(scope="module")
def sim(default_problem):
    return Simulator(default_problem, Controller.single_loop(DESIGN, default_problem, source="test"))


def _free_run(plant, x0, n):
    fn = plant.step.mapaccum(n)
    X = np.asarray(fn(x0, np.zeros((plant.n_muscles, n)), np.zeros((plant.n_dof, n)),
                      np.zeros((3 * (plant.n_dof + 1), n))))
    return np.hstack([x0[:, None], X])


def test_energy_is_conserved_without_damping_and_control(default_problem, model):
    pl = bridge_plant(default_problem, model.chain, model.C, model.p, model.op.q, muscles=False, damping=False)
    phi = model.modes.shapes[:, 0]
    x0 = np.concatenate([model.op.q + 0.05 * phi, np.zeros(pl.n_dof)])
    X = _free_run(pl, x0, 10_000)  # 10 s at 1 kHz
    mp = np.zeros(3 * (pl.n_dof + 1))
    E = np.asarray(pl.energy.map(X.shape[1])(X, np.tile(mp[:, None], X.shape[1]))).ravel()
    E_rest = float(pl.energy(np.concatenate([model.op.q, np.zeros(pl.n_dof)]), mp))
    drift = np.max(np.abs(E - E[0])) / (E[0] - E_rest)
    assert drift < 1e-6
    assert np.ptp(X[3]) > 0.09  # it really moved: ±5 cm at midspan


def test_small_amplitudes_match_the_linear_model(default_problem, model):
    pl = bridge_plant(default_problem, model.chain, model.C, model.p, model.op.q, muscles=False)
    n = pl.n_dof
    d0 = 1e-3 * (model.modes.shapes[:, 0] + 0.5 * model.modes.shapes[:, 2])
    X = _free_run(pl, np.concatenate([model.op.q + d0, np.zeros(n)]), 4000)
    ss = model.state_space
    Ad = sla.expm(ss.A * 1e-3)
    z = np.concatenate([d0, np.zeros(n)])
    lin = []
    for _ in range(X.shape[1]):
        lin.append(model.chain.midspan_row @ z[:n])
        z = Ad @ z
    nl = model.chain.midspan_row @ (X[:n] - model.op.q[:, None])
    err = np.max(np.abs(nl - np.array(lin))) / np.max(np.abs(lin))
    assert err < 0.01


def test_walking_at_f1_builds_up_as_the_linear_formula_predicts(default_problem):
    """A person walking on the spot at midspan at the first natural frequency (with their
    mass on the deck): the first-harmonic envelope a(t) = a_ss (1 − e^{−ζωt}),
    a_ss = φ² α₁ G / (2 ζ M₁), for the uncontrolled bridge."""
    m_kg, T = 75.0, 12.0
    res = analyse_model(default_problem, PedestrianScenario("one", (m_kg,), (6.52,)))
    f1, z1, M1 = res.modes.frequencies_hz[0], res.damping_ratios[0], res.modes.modal_masses_kg[0]
    phi = float(res.chain.midspan_row @ res.modes.shapes[:, 0])
    s = Simulator(default_problem, None)
    out = s.simulate(LoadCase("walk", T, pacing_hz=float(f1), speed_m_per_s=0.0, position_m=6.52,
                              pedestrian_mass_kg=m_kg))
    r = out.run("uncontrolled")
    a = r.series.y[:, out.slices["midspan"][0]]
    t = r.series.t_s
    G = m_kg * default_problem.bridge.gravity_m_per_s2
    w = 2 * np.pi * f1
    a_ss = phi**2 * DLF["walk"][0] * G / (2 * z1 * M1)
    last = t > T - 2.0  # lock-in over the last two seconds, centred at T − 1
    A = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last]), np.ones(last.sum()), t[last] - T])
    c = np.linalg.lstsq(np.column_stack([A, A[:, :2] * (t[last] - (T - 1))[:, None]]), a[last], rcond=None)[0]
    measured = np.hypot(c[0], c[1])
    predicted = a_ss * (1 - np.exp(-z1 * w * (T - 1)))
    assert measured == pytest.approx(predicted, rel=0.10)


def test_controlled_free_decay_damping_matches_the_tuning(default_problem, sim):
    """The damping the identification code reads off a simulated controlled decay is the
    tuning's predicted ζ₁ (empty deck) within 10 %."""
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.control.loop.evaluate import evaluate
    from conftest import force_loop
    from ribbonopt.identify.decay import damped_sine_fit

    loop = force_loop(default_problem)
    plants = build_plants(default_problem, [PedestrianScenario("empty")], loop, 1e-3)
    predicted = float(evaluate(plants.bank, DESIGN).zeta[0, 0])
    out = sim.simulate(LoadCase("free", 12.0, initial_amplitude_m=0.003), controlled_only=True)
    r = out.run("controlled")
    a = r.series.y[:, out.slices["midspan"][0]]
    k0 = int(0.5 / 1e-3)  # after the controller's settling
    est = damped_sine_fit(r.series.t_s[k0:], a[k0:], [1.33])[0]
    assert est.zeta == pytest.approx(predicted, rel=0.10)
    assert predicted > 0.03


def test_c_loop_controller_is_the_python_twin(default_problem, sim):
    out = sim.simulate(LoadCase("walk", 3.0, pacing_hz=1.8, speed_m_per_s=1.3), controlled_only=True)
    r = out.run("controlled")
    sl = {k: slice(*v) for k, v in out.slices.items()}
    twin = ControllerTwin(sim.configs["controlled"], default_problem.muscle)
    y = r.series.y
    for k in range(y.shape[0]):
        o = twin.step(k, r.series.acc_measured[k], y[k, sl["force"]], y[k, sl["pressure"]], y[k, sl["kappa"]])
        assert o.status == r.series.status[k]
        assert np.array_equal(np.array(o.spool), r.series.spool[k])
    py = Simulator(default_problem, Controller.single_loop(DESIGN, default_problem, source="test"), backend="python")
    out_py = py.simulate(LoadCase("walk", 0.6, pacing_hz=1.8, speed_m_per_s=1.3), controlled_only=True)
    np.testing.assert_allclose(out_py.run("controlled").series.y, y[:600], rtol=1e-9, atol=1e-12)


def test_muscle_limits_saturation_and_no_residual_force(default_problem):
    strong = ControllerParams((60000.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
    s = Simulator(default_problem, Controller.single_loop(strong, default_problem, source="test"))
    out = s.simulate(LoadCase("free", 4.0, initial_amplitude_m=0.01), controlled_only=True)
    r = out.run("controlled")
    F = r.series.y[:, slice(*out.slices["force"])]
    assert F.min() >= 0.0
    assert (r.series.status & (STATUS_BITS["FORCE_LIMITED"] | STATUS_BITS["VALVE_SATURATED"])).any()
    assert r.metrics["force_limited_s"] > 0.1
    # a walker crosses and leaves: the load and the mass go, the tension returns to the pre-tension
    out = Simulator(default_problem, None).simulate(LoadCase("walk", 25.0, pacing_hz=1.8, speed_m_per_s=1.6))
    r = out.run("uncontrolled")
    load = s.load(LoadCase("walk", 25.0, pacing_hz=1.8, speed_m_per_s=1.6))
    gone = np.arange(load.force.shape[0]) * 1e-3 > 13.04 / 1.6 + 0.01
    assert np.all(load.force[gone] == 0) and np.all(load.m_ped[gone] == 0)
    pair = r.metrics["final_pair_tension_N"][0]
    assert pair == pytest.approx(600.0, abs=3.0)


@pytest.mark.parametrize("argv, words", [
    (["--load", "walk", "--speed", "-1"], "speed_m_per_s"),
    (["--load", "walk", "--pacing-hz", "7"], "outside the documented range"),
    (["--load", "crowd", "--class", "TC9"], "TC9"),
    (["--load", "free", "--duration", "0"], "duration_s"),
    (["--load", "jump", "--position", "40"], "off the deck"),
])
def test_bad_load_definitions_exit_2(tmp_path, capsys, argv, words):
    from ribbonopt.cli.main import main

    rc = main(["simulate", "problems/tub_setup_a.toml", *argv, "--results", str(tmp_path), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err
    assert not (tmp_path / "tub_setup_a" / "simulation").exists()


def test_cli_writes_summary_series_and_figures(tmp_path, fitted_problem):
    from ribbonopt.cli.main import main

    from tuning_files import tuning_json

    from ribbonopt.control.loop.structure import ControllerParams

    t = tmp_path / "t.json"
    params = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
    t.write_text(json.dumps(tuning_json(fitted_problem, params)))
    rc = main(["simulate", fitted_problem.source_file, "--load", "crowd", "--class", "TC2", "--duration", "8",
               "--controller", str(t), "--results", str(tmp_path), "--json"])
    assert rc == 0
    d = tmp_path / "tub_setup_a" / "simulation" / "crowd_TC2"
    js = json.loads((d / "simulation.json").read_text())
    assert js["runs"]["uncontrolled"]["comfort_class"] in ("CL1", "CL2", "CL3", "CL4")
    assert js["load"]["traffic_class"] == "TC2" and js["load"]["psi"] > 0
    # set-up A's one sensor sits at midspan: its reduction is the midspan's
    assert js["reduction_peak_by_sensor_percent"]["acc_midspan"] == pytest.approx(js["reduction_peak_percent"],
                                                                                 abs=1e-6)
    with np.load(d / "timeseries.npz") as z:
        assert z["controlled_midspan"].shape == (8000, 1)
    for png in ("acceleration.png", "spectrum.png", "actuator.png"):
        assert (d / png).stat().st_size > 5000


def _standing_crowd_decay(problem, duration_s: float, n: int = 10, mass: float = 80.0):
    """(the tuner's plant of n × mass standing at midspan, t, the band-passed mode-1 midspan
    acceleration of the nonlinear free decay with them standing there, its peak indices)."""
    from scipy.signal import butter, find_peaks, sosfiltfilt

    from conftest import force_loop
    from ribbonopt.control.plant.bank import build_plants

    x = problem.bridge.length_m / 2
    crowd = PedestrianScenario("crowd", (mass,) * n, (x,) * n)
    plants = build_plants(problem, [crowd], force_loop(problem), problem.tuning.sample_time_s)
    out = Simulator(problem, None).simulate(LoadCase("free", duration_s, initial_mode=1, initial_amplitude_m=0.005,
                                                     standing_count=n, pedestrian_mass_kg=mass, position_m=x))
    run = out.run("uncontrolled")
    t, a = run.series.t_s, run.series.y[:, out.slices["midspan"][0]]
    # mode 1 alone (band-pass, zero phase); peaks away from the filter's ends
    band = sosfiltfilt(butter(4, (0.7, 1.8), "bandpass", fs=1 / (t[1] - t[0]), output="sos"), a)
    pk, _ = find_peaks(band * ((t > 5) & (t < t[-1] - 5)))
    return plants, t, band, pk


def test_people_standing_through_a_free_decay_lower_f1_as_the_tuner_says(default_problem):
    """``standing_count`` people at midspan during a free decay: the nonlinear simulator's
    mode-1 frequency equals the tuner's for that scenario within 0.2 % (both add the mass
    through the same per-plate moments; the sag they add changes the tension too)."""
    p = default_problem
    plants, t, band, pk = _standing_crowd_decay(p, 30.0)
    f_tuner = plants.open_loop_hz[0, 0]
    f_sim = 1 / np.mean(np.diff(t[pk]))
    assert f_sim == pytest.approx(f_tuner, rel=0.002)
    assert f_tuner < 0.95 * analyse_model(p).modes.frequencies_hz[0]  # 800 kg lower f1 by more than 5 %


@pytest.mark.parametrize("convention", ["keep_ratios", "mass_only"])
def test_tuner_and_simulator_damp_a_loaded_deck_alike(default_problem, convention):
    """One convention for pedestrians and damping (``[damping] pedestrians``, docs/model.md)
    in both: the open-loop ζ₁ the tuner uses for 10 × 80 kg standing at midspan equals the
    nonlinear simulator's free decay with them standing there, within 2 % (issue 16).
    Under keep_ratios both give the listed 0.22 %; under mass_only less, as 1/(m ω)."""
    from dataclasses import replace

    p = replace(default_problem, damping=replace(default_problem.damping, pedestrians=convention))
    plants, t, band, pk = _standing_crowd_decay(p, 60.0)
    tuner = plants.open_loop_zeta[0, 0]
    # the envelope's slope: ln|peak| = c − ζ ω_n t
    wd = 2 * np.pi / np.mean(np.diff(t[pk]))
    slope = np.polyfit(t[pk], np.log(band[pk]), 1)[0]
    zeta = -slope / np.hypot(wd, slope)
    assert zeta == pytest.approx(tuner, rel=0.02)
    listed = p.damping.ratios[0]
    if convention == "keep_ratios":
        assert tuner == pytest.approx(listed, rel=0.01)
        assert round(100 * zeta, 2) == 0.22  # docs/model.md
    else:
        assert tuner < 0.9 * listed  # 800 kg on a 2083 kg modal mass
        assert (round(100 * tuner, 3), round(100 * zeta, 3)) == (0.173, 0.172)  # docs/model.md


def test_each_sensor_s_peak_is_recorded_and_mode_2_peaks_off_midspan():
    """Set-up B, mode 2 released (antisymmetric: a node at midspan): the quarter points
    carry the response and the midspan next to none, so the midspan figure alone would
    call it quiet. The midspan sensor's peak is the midspan output's (a separate row of
    the plant), and the two quarter points peak alike (a symmetric deck)."""
    from ribbonopt.problem.loader import load_problem

    pr = load_problem("problems/tub_setup_b.toml")
    out = Simulator(pr, None).simulate(LoadCase("free", 3.0, initial_mode=2, initial_amplitude_m=0.005))
    m = out.run("uncontrolled").metrics
    pk = m["peak_by_sensor_m_per_s2"]
    assert set(pk) == {s.name for s in pr.sensors}
    assert pk["acc_midspan"] == pytest.approx(m["peak_acceleration_m_per_s2"], rel=1e-9)
    assert pk["acc_midspan"] < 0.05 * pk["acc_quarter_left"]
    assert pk["acc_quarter_left"] == pytest.approx(pk["acc_quarter_right"], rel=0.05)
    js = out.to_json()
    assert "reduction_peak_by_sensor_percent" not in js  # one run: nothing to compare
