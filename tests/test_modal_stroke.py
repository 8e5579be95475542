"""The tuner's stroke constraint for inertial actuators (issue 40; docs/modal-bridge.md,
"The stroke at the design response").

The constraint's value is held against an independent path: the closed loop's steady
state in the frequency domain, the bridge with its proof mass in the tuner's continuous
plant, the designed controller as its discrete response (Tustin filter, Lagrange delay
line) behind a zero-order hold, the sensor reading the deck's acceleration (iω)² w at
its position, and the stroke the mass's state minus the deck's. Its gradient is held
against central differences, and a tuned design whose stroke binds keeps it.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.control.loop.directions import single_loop
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.plant.sampled import continuous_plant
from ribbonopt.control.tuner.nlp import log_filter_gradients
from ribbonopt.control.tuner.stroke import stroke_demand
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.loader import load_problem, parse_problem
from ribbonopt.problem.schema import PedestrianScenario
from ribbonopt.simulate.modal_comfort import _controller_response

from test_modal_export import GENERIC, PARAMS

TS = 1e-3


def _steady_stroke_per_acc(pr, params: ControllerParams, scenario: PedestrianScenario, f_hz: float) -> float:
    """|stroke| / |sensor acceleration| of the closed loop's steady state at f under a
    harmonic load at midspan (any load: the ratio is the loop's, at that frequency)."""
    res = analyse_model(pr, scenario)
    loop = equivalent_loop(pr).equivalent
    cont = continuous_plant(res, loop)
    lin, n = res.linear, res.linear.M.shape[0]
    N = cont.A.shape[0]
    w = 2 * math.pi * f_hz
    S = np.asarray(lin.sensor_rows)[0]  # the sensor's displacement row
    K = _controller_response(params, w) * np.exp(-1j * w * cont.delay_s)  # command per m/s², discrete
    closed = 1j * w * np.eye(N) - cont.A - K * (1j * w) ** 2 * np.outer(cont.B[:, 0], np.r_[S, np.zeros(N - n)])
    load = np.zeros(N, complex)
    load[n:2 * n] = np.linalg.solve(lin.M, lin.B[:, 0] * 100.0)  # 100 N at the actuator's point
    x = np.linalg.solve(closed, load)
    stroke = x[2 * n] - lin.B[:, 0] @ x[:n]
    return float(abs(stroke) / abs((1j * w) ** 2 * (S @ x[:n])))


@pytest.fixture(scope="module")
def generic():
    pr = load_problem(GENERIC)
    return pr, stroke_demand(pr, equivalent_loop(pr).equivalent, single_loop(1, 1, 0, 0), 1.0)


@pytest.mark.parametrize("people", [0, 15])
@pytest.mark.parametrize("shift", [1.0, 0.97, 1.04])
def test_the_stroke_is_the_closed_loop_steady_state_s(generic, people, shift):
    """At the loaded first frequency and beside it, empty and with 15 people: within
    2 (ωTs)² of the discrete loop's steady state (the constraint takes the controller's
    continuous H and the hold as half a sample, exact to O((ωTs)²))."""
    pr, sd = generic
    sc = PedestrianScenario(f"p{people}", (75.0,) * people, tuple((np.arange(people) + 0.5) * 2.0))
    f = shift * float(analyse_model(pr, sc).modes.frequencies_hz[0])
    got = sd.strokes_m(PARAMS, np.array([2 * np.pi * f]))[0]  # at 1 m/s²
    want = _steady_stroke_per_acc(pr, PARAMS, sc, f)
    assert got == pytest.approx(want, rel=2 * (2 * np.pi * f * TS) ** 2)


def test_the_deck_s_motion_and_the_delay_enter_the_stroke(generic):
    """The coil force alone over the suspension (the deck held still, the force range's
    proxy) is not the stroke; and the delay, which leaves the force's amplitude alone,
    moves the stroke."""
    pr, sd = generic
    w = np.array([2 * np.pi * 2.0])
    a = pr.inertial
    Z = abs(a.suspension_stiffness_N_per_m - a.moving_mass_kg * w[0] ** 2 + 1j * a.suspension_damping_Ns_per_m * w[0])
    from ribbonopt.control.tuner.nlp import force_amplitude_N

    still = force_amplitude_N(PARAMS, w, 1.0)[0] / Z
    assert abs(sd.strokes_m(PARAMS, w)[0] - still) > 0.01 * still
    assert abs(sd.strokes_m(PARAMS.with_(delay_s=0.2), w)[0] - sd.strokes_m(PARAMS, w)[0]) > 0.01 * still


def test_the_stroke_s_gradient_is_its_central_difference(generic):
    pr, sd = generic
    w = 2 * np.pi * np.array([2.0, 1.93, 2.07])
    R, dR = sd.ratio_gradient(PARAMS, w, log_filter_gradients(PARAMS, w))
    np.testing.assert_allclose(R, sd.ratios(PARAMS, w), rtol=1e-15)
    moves = [lambda e: PARAMS.with_(gains_Ns_per_m=(3450.0 + e,)),
             lambda e: PARAMS.with_(delay_s=PARAMS.delay_s + e * TS),
             lambda e: PARAMS.with_(lowpass_hz=PARAMS.lowpass_hz + e)]
    for move, h, grad in zip(moves, (1.0, 0.01, 0.01), dR):
        fd = (sd.ratios(move(h), w) - sd.ratios(move(-h), w)) / (2 * h)
        np.testing.assert_allclose(grad, fd, rtol=1e-5)


def _with_actuator(**keys):
    raw = tomllib.loads(GENERIC.read_text())
    raw["actuator"].update(keys)
    return raw


@pytest.mark.parametrize("keys, held", [({}, 0.7 * 0.075),
                                        ({"stroke_limiter_start_fraction": 0.6}, 0.6 * 0.075),
                                        ({"stroke_limiter": False, "stroke_limiter_start_fraction": 0.6}, 0.075),
                                        ({"stroke_limit_m": 0.05, "stroke_limiter_start_fraction": 0.8}, 0.8 * 0.05)])
def test_the_stroke_held_is_the_limiter_s_start_or_the_full_stroke_without_it(generic, keys, held):
    """The stroke limiter brakes from its start fraction of the stroke on, so the tuner
    holds the design response there (the linear law it designs is then what runs at the
    design load); with the limiter off nothing brakes before the stops, so the full stroke.
    The stroke itself does not depend on the keys, only its ratio to the limit held."""
    pr = parse_problem(_with_actuator(**keys), file="generic.toml")
    sd = stroke_demand(pr, equivalent_loop(pr).equivalent, single_loop(1, 1, 0, 0), 1.0)
    assert sd.stroke_limit_m == pytest.approx(held, rel=1e-15)
    assert sd.full_stroke_m == pr.inertial.stroke_limit_m
    assert ("stroke limiter's start" in sd.limit_reason) == pr.inertial.stroke_limiter
    w = 2 * np.pi * np.array([2.0, 1.95])
    np.testing.assert_allclose(sd.strokes_m(PARAMS, w), generic[1].strokes_m(PARAMS, w), rtol=1e-15)
    np.testing.assert_allclose(sd.ratios(PARAMS, w), sd.strokes_m(PARAMS, w) / held, rtol=1e-14)
    R, dR = sd.ratio_gradient(PARAMS, w, log_filter_gradients(PARAMS, w))
    R0, dR0 = generic[1].ratio_gradient(PARAMS, w, log_filter_gradients(PARAMS, w))
    for g, g0 in zip(dR, dR0):  # the gradient scales with 1/limit as the ratio does
        np.testing.assert_allclose(g * held, g0 * generic[1].stroke_limit_m, rtol=1e-12)


@pytest.mark.parametrize("limiter", [True, False])
def test_a_tuned_design_whose_stroke_binds_keeps_it(limiter):
    """The generic footbridge with a 50 mm stroke (a few scenarios, no certificates): the
    stroke binds at the limit held (the limiter's start, 35 mm, with the limiter; the full
    50 mm without), the force well inside the coil's, the steady state of the discrete loop
    agrees, and tune's record says which limit it held and why."""
    from ribbonopt.control.tuner.tuning import tune

    raw = _with_actuator(stroke_limit_m=0.05, stroke_limiter=limiter)
    raw["tuning"] = {"random_scenarios": 2, "adversarial_rounds": 1, "adversarial_samples": 4,
                     "heldout_scenarios": 0, "variant": "velocity", "seed": 3}
    pr = parse_problem(raw, file="generic.toml")
    res = tune(pr, equivalent_loop(pr).equivalent, certify=False)
    held = 0.7 * 0.05 if limiter else 0.05
    assert res.stroke_limit_m == pytest.approx(held, rel=1e-15) and res.stroke_full_m == 0.05
    assert 0.99 <= res.stroke_ratio <= 1 + 1e-6
    assert res.stroke_at_design_response_m <= held * (1 + 1e-6)
    assert res.force_amplitude_N < 0.9 * res.force_available_N and res.force_available_N == 445.0
    assert any(b.startswith("the stroke:") for b in res.binding())
    js = res.to_json()
    assert js["stroke_ratio"] == res.stroke_ratio and js["force_ratio"] < 0.9
    assert js["stroke_limit_m"] == res.stroke_limit_m and js["stroke_full_m"] == 0.05
    assert ("stroke_limiter_start_fraction" if limiter else "stroke_limiter = false") in js["stroke_limit_reason"]
    # the binding row by the independent path, at its first frequency
    steady = [_steady_stroke_per_acc(pr, res.params, sc, f) for sc, f in zip(res.plants.scenarios,
                                                                              res.plants.open_loop_hz[:, 0])]
    tol = 2 * (2 * np.pi * 2.0 * TS) ** 2
    assert max(steady) * pr.tuning.design_acceleration_m_per_s2 == pytest.approx(res.stroke_at_design_response_m, rel=tol)
    assert max(steady) * pr.tuning.design_acceleration_m_per_s2 <= held * (1 + tol)
    assert res.worst_case_zeta1 > res.open_loop_zeta1 + 0.003


@pytest.mark.slow
def test_a_stroke_too_short_for_a_useful_design_is_refused_naming_it(tmp_path, capsys):
    """5 mm of stroke (3.5 mm held, the stroke limiter's start): at 1 m/s² the deck alone would move the 30 kg mass
    m a / |k − m ω² + i c ω| = 8 mm on its suspension; the coil can hold it closer (its
    force against the mass's inertia), but then it hardly damps the deck: tune exits 1
    and says the stroke binds."""
    from ribbonopt.cli.main import main

    pr = load_problem(GENERIC)
    a = pr.inertial
    w = 2 * np.pi * 2.0
    free = a.moving_mass_kg * 1.0 / abs(a.suspension_stiffness_N_per_m - a.moving_mass_kg * w**2
                                        + 1j * a.suspension_damping_Ns_per_m * w)
    assert free == pytest.approx(0.0080, abs=5e-5)
    text = GENERIC.read_text().replace('kind = "inertial"', 'kind = "inertial"\nstroke_limit_m = 0.005', 1)
    text += ('\n[tuning]\nrandom_scenarios = 2\nadversarial_rounds = 1\nadversarial_samples = 4\n'
             'heldout_scenarios = 0\nvariant = "velocity"\n')
    f = tmp_path / "short_stroke.toml"
    f.write_text(text)
    assert main(["tune", str(f), "--no-certify", "--no-figures", "--results", str(tmp_path / "r")]) == 1
    err = capsys.readouterr().err
    assert "no useful design" in err and "the binding constraint is the proof mass's stroke (3.5 mm" in err
    assert "the stroke limiter's start: 70 % of the 5 mm stroke" in err
    assert not (tmp_path / "r" / "generic_steel_footbridge" / "tuning.json").exists()


@pytest.mark.parametrize("text", ["butterworth3+notch@2", "second_order+bandpass@1"])
def test_the_stroke_s_gradient_in_every_filter_value_is_its_central_difference(generic, text):
    """A structure beyond today's: the stroke's gradient in each further filter value
    (d ln H/dθ of the stage) and in the corner, against central differences."""
    from ribbonopt.control.tuner.structures import structure_base

    pr, sd = generic
    p = structure_base(text, (2.0, 8.0, 18.0)).apply(PARAMS.with_(gains_Ns_per_m=(2000.0,), lowpass_hz=6.0))
    assert not p.default_filter and p.filter_values
    w = 2 * np.pi * np.array([2.0, 1.95])
    R, dR = sd.ratio_gradient(p, w, log_filter_gradients(p, w))
    theta = np.r_[p.lowpass_hz, p.filter_values]
    assert len(dR) == 3 + len(p.filter_values)

    def at(th):
        return sd.ratios(p.with_(lowpass_hz=th[0]).with_filter_values(th[1:]), w)

    for j, grad in enumerate(dR[2:]):
        h = 1e-6 * max(abs(theta[j]), 1e-2)
        e = np.zeros_like(theta)
        e[j] = h
        fd = (at(theta + e) - at(theta - e)) / (2 * h)
        np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9, err_msg=f"value {j} of {text}")


def test_a_sensor_away_from_the_actuator_scales_the_deck_s_motion_by_mode_1(tmp_path):
    """ρ: the deck at the actuator (15 m) over the sensor's reading (10 m) in mode 1, a
    half sine read by the spline between its stations: 1/sin(π/3) within the spline's
    3e-4 on a half sine (docs/modal-bridge.md)."""
    text = GENERIC.read_text().replace('name = "acc_midspan"\nposition_m = 15.0', 'name = "acc_10m"\nposition_m = 10.0')
    f = tmp_path / "off.toml"
    f.write_text(text)
    pr = load_problem(f)
    sd = stroke_demand(pr, equivalent_loop(pr).equivalent, single_loop(1, 1, 0, 0), 1.0)
    assert sd.deck_ratios[0] == pytest.approx(1 / math.sin(math.pi / 3), rel=4e-4)


def _limiter_acts_at(cfg, acc_m_per_s2: float, f_hz: float) -> tuple[bool, float]:
    """(whether the controller's stroke limiter acted in the steady state, its observer's
    largest predicted peak there) under a harmonic sensor reading of ``acc_m_per_s2`` at f:
    faded in over 8 s after the offsets settled (a faster start overshoots on the 1 Hz
    suspension and the high-pass), the last 6 s of 20 judged: the loop's steady state at
    that response, whatever load drives it (the command depends on the reading alone)."""
    from ribbonopt.codegen.config import STATUS_BITS
    from ribbonopt.codegen.twin import ControllerTwin

    twin, n, judged = ControllerTwin(cfg), 20000, 14000
    t = np.arange(n) * TS
    acc = acc_m_per_s2 * np.clip((t - cfg.settle_samples * TS) / 8.0, 0.0, 1.0) * np.sin(2 * np.pi * f_hz * t)
    acted, peak = False, 0.0
    for k in range(n):
        o = twin.step(k, acc[k:k + 1])
        if k >= judged:
            acted |= bool(o.status & STATUS_BITS["STROKE_LIMITED"])
            peak = max(peak, o.stroke_estimate_m[0])
    return acted, peak


def test_at_the_design_response_the_tuned_design_runs_linear_and_beyond_it_the_limiter_acts():
    """The point of holding the limiter's start: the controller exported from a tuned
    design (few scenarios, no certificates) leaves its linear law untouched in the steady
    state of 95 % of the design response at the binding row's frequency, its observer's
    peak there 95 % of the stroke the tuner reports (within 2 (ωTs)², the tuner's
    continuous H and the observer's first-order hold; the predicted peak is the travel's
    amplitude while (2πf)² s m / (2 F_b) < 1/2, 0.33 here); at 110 % the limiter acts. The
    design that held the full stroke (test_stroke_limiter.TUNED) had it acting at 95 %."""
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.control.controller import Controller
    from ribbonopt.control.tuner.tuning import tune

    from test_stroke_limiter import TUNED

    raw = tomllib.loads(GENERIC.read_text())
    raw["tuning"] = {"random_scenarios": 2, "adversarial_rounds": 1, "adversarial_samples": 4,
                     "heldout_scenarios": 0, "variant": "velocity", "seed": 3}
    pr = parse_problem(raw, file="generic.toml")
    res = tune(pr, equivalent_loop(pr).equivalent, certify=False)
    assert res.stroke_limit_m == pytest.approx(0.0525, rel=1e-12) and res.stroke_ratio >= 0.99
    f_rows = res.plants.open_loop_hz[:, 0]
    row = int(np.argmax([_steady_stroke_per_acc(pr, res.params, sc, f) for sc, f in zip(res.plants.scenarios, f_rows)]))
    f1 = float(f_rows[row])  # the binding row's: its stroke the largest
    a = pr.tuning.design_acceleration_m_per_s2
    cfg = export_controller(pr, Controller.single_loop(res.params, pr), None).config
    assert cfg.stroke_limiter and cfg.stroke_start_m == pytest.approx(res.stroke_limit_m, rel=1e-12)
    acted, peak = _limiter_acts_at(cfg, 0.95 * a, f1)
    assert not acted and peak == pytest.approx(0.95 * res.stroke_at_design_response_m, rel=2 * (2 * np.pi * f1 * TS) ** 2)
    assert _limiter_acts_at(cfg, 1.10 * a, f1)[0]
    old = export_controller(pr, Controller.single_loop(TUNED, pr), None).config
    assert _limiter_acts_at(old, 0.95 * a, f1)[0]
