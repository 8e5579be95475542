"""Subsidiary force loop against the nonlinear muscle."""

import numpy as np
import pytest

from ribbonopt.actuator.data import published_sarosi_dmsp20
from ribbonopt.actuator.force_control import ForceControlSpec, ForceController, force_loop_response, simulate_force_loop
from ribbonopt.actuator.pneumatics import MuscleSpec

CTRL = ForceController(published_sarosi_dmsp20(), MuscleSpec(), ForceControlSpec())


@pytest.fixture(scope="module")
def response():
    return force_loop_response(CTRL, 300.0, 10.0, frequencies_hz=[0.5, 1.0, 1.33, 2.66, 4.0, 8.0, 10.0, 20.0, 40.0, 80.0])


def test_tracks_mode1_sinusoid(response):
    j = list(response.frequencies_hz).index(1.33)
    assert abs(response.gain[j] - 1) < 0.05
    assert abs(response.phase_deg[j]) < 15.0


def test_bandwidth_at_least_8hz(response):
    assert response.bandwidth_hz >= 8.0
    g10 = response.gain[list(response.frequencies_hz).index(10.0)]
    assert 0.9 < g10 < 1.25


def test_equivalent_model_matches_within_band(response):
    band = response.frequencies_hz <= 10
    G = response.gain[band] * np.exp(1j * np.radians(response.phase_deg[band]))
    err = np.abs(response.equivalent.response(response.frequencies_hz[band]) - G)
    assert err.max() < 0.03
    # its structure: zero and second-order pole from feedforward and valve lag, near the design values
    eq = response.equivalent
    assert eq.a_s == pytest.approx(1 / CTRL.spec.k_p, rel=0.3)
    assert eq.c_s2 == pytest.approx(CTRL.muscle.valve_time_constant_s / CTRL.spec.k_p, rel=0.5)


def test_exact_linearisation_rejects_bridge_motion():
    """Constant reference while the bridge moves the muscle ±1 % at 1.33 Hz."""
    t = np.arange(0, 3.0, 1e-3)
    kap = 10 + np.sin(2 * np.pi * 1.33 * t)
    kd = 2 * np.pi * 1.33 * np.cos(2 * np.pi * 1.33 * t)
    with_rate = simulate_force_loop(CTRL, t, np.full(len(t), 400.0), kap, kd)
    without = simulate_force_loop(CTRL, t, np.full(len(t), 400.0), kap, np.zeros_like(t))
    e1 = np.abs(with_rate["force_N"][1500:, 0] - 400).max()
    e0 = np.abs(without["force_N"][1500:, 0] - 400).max()
    assert e1 < 5.0  # N, about 1 % of the force
    assert e1 < 0.5 * e0  # the κ̇ term of the linearisation is what does it


def test_tension_only_saturation_and_anti_windup():
    t = np.arange(0, 1.2, 1e-3)
    f_max = float(CTRL.force_map.force(6.0, 10.0))
    ref = np.where(t < 0.1, 300.0, np.where(t < 0.6, 3 * f_max, -500.0))  # too much, then a push
    sim = simulate_force_loop(CTRL, t, ref, np.full(len(t), 10.0))
    F = sim["force_N"][:, 0]
    assert np.all(F >= 0) and np.all(sim["pressure_bar"][:, 0] >= -1e-9)
    assert sim["saturated"][:, 0][(t > 0.1) & (t < 0.2)].any()  # the valve was driven to its limit
    assert F[(t > 0.3) & (t < 0.6)].max() == pytest.approx(f_max, rel=0.01)  # held at p_max
    assert sim["pressure_bar"][:, 0].max() <= 6.0 * 1.02  # the 3 ms spool lag overshoots the relief by ~1 %
    # anti-windup: after the over-demand, the force reaches the new (clipped) reference fast
    # (a wound-up integral would hold the force near f_max long after 0.6 s)
    assert F[t > 0.75].max() - CTRL.spec.min_force_N < 2.0
    assert F[t > 0.6].min() > 0.5 * CTRL.spec.min_force_N  # stays taut while venting at full rate
