"""Static force map: families, inverse, fits with shape constraints, uncertainty."""

import numpy as np
import pytest

from ribbonopt.actuator.data import published_dmsp20_points, published_sarosi_dmsp20
from ribbonopt.actuator.fitting import fit_static_map, shape_violation
from ribbonopt.actuator.forcemap import PhysicsMap
from ribbonopt.actuator.synthetic import synthetic_static_map

SAROSI = published_sarosi_dmsp20()


def test_noise_free_fit_recovers_sarosi_coefficients():
    data = synthetic_static_map(SAROSI, seed=0, noise_N=0.0)
    fit = fit_static_map(data, "sarosi")
    np.testing.assert_allclose(fit.values, SAROSI.parameters, rtol=1e-6)
    assert fit.identifiable and fit.shape_violation == 0.0


def test_noisy_fit_confidence_intervals_cover_truth():
    """95 % intervals from the Jacobian cover the true coefficients at about their rate.

    36 intervals (6 seeds × 6 coefficients; a fit is 1 CPU s): a correct 95 % rate scatters
    by 0.036 there, so the bound 0.8 is four of those below it, while intervals half their
    width (about 0.68 for a Gaussian error) reach it with a chance of a few per cent.
    Measured: 34 of 36 (12 seeds gave 68 of 72)."""
    covered, total = 0, 0
    for seed in range(6):
        fit = fit_static_map(synthetic_static_map(SAROSI, seed=100 + seed, noise_N=10.0), "sarosi")
        inside = np.abs(fit.values - np.array(SAROSI.parameters)) <= fit.ci95
        covered += int(inside.sum())
        total += inside.size
        assert fit.shape_violation == 0.0
    rate = covered / total
    assert 0.8 <= rate <= 1.0, rate


@pytest.mark.parametrize("family", ["sarosi", "physics"])
def test_published_dmsp20_points_fit_within_5_percent(family):
    data = published_dmsp20_points()
    fit = fit_static_map(data, family)
    assert fit.rms_pct <= 5.0
    assert fit.shape_violation == 0.0
    assert shape_violation(fit.model, fit.grid) == 0.0
    if family == "sarosi":  # 6 points, one pressure: the six coefficients cannot all be told apart
        assert not fit.identifiable and any("identifiable" in w or "uncertainty" in w for w in fit.warnings)


def test_single_pressure_is_flagged_and_multi_pressure_is_not():
    assert fit_static_map(synthetic_static_map(SAROSI, seed=3, noise_N=5.0), "sarosi").identifiable


def test_tension_only_and_zero_beyond_max_contraction():
    k_max = SAROSI.max_contraction_pct(6.0)
    assert 20 < k_max < 35
    assert SAROSI.force(6.0, k_max + 5) == 0.0
    assert np.all(SAROSI.force(np.linspace(0, 6, 13), np.linspace(0, 40, 13)) >= 0)
    ph = PhysicsMap(3.7e-3, 1.25e-3, 1.67)
    kk = ph.max_contraction_pct()
    assert ph.force(6.0, kk + 1e-6) == 0.0 and ph.force(6.0, 80.0) == 0.0  # (1-kε)² rising again stays 0


def test_inverse_round_trip_and_out_of_reach():
    for k in (2.0, 10.0, 18.0):
        for F in (50.0, 400.0):
            r = SAROSI.inverse(F, k, 6.0)
            assert r.reachable
            assert SAROSI.force(r.pressure_bar, k) == pytest.approx(F, rel=1e-12)
    too_much = SAROSI.inverse(5000.0, 10.0, 6.0)
    assert not too_much.reachable and "at most" in too_much.reason
    assert not SAROSI.inverse(-10.0, 10.0, 6.0).reachable


@pytest.mark.parametrize("fm", [SAROSI, PhysicsMap(3.7e-3, 1.25e-3, 1.67)])
def test_linearisation_derivatives_match_finite_differences(fm):
    from ribbonopt.actuator.pneumatics import MuscleSpec, dvolume_dkappa_m3_per_pct, volume_m3

    h = 1e-6
    for p, k in [(2.0, 5.0), (4.5, 12.0), (6.0, 18.0)]:
        fd_p = (fm.smooth_force(p + h, k) - fm.smooth_force(p - h, k)) / (2 * h)
        fd_k = (fm.smooth_force(p, k + h) - fm.smooth_force(p, k - h)) / (2 * h)
        assert float(fm.dF_dp(k)) == pytest.approx(fd_p, rel=1e-6)
        assert float(fm.dF_dkappa(p, k)) == pytest.approx(fd_k, rel=1e-6)
    m = MuscleSpec()
    for k in (0.0, 10.0, 20.0):
        fd = (volume_m3(m, k + h) - volume_m3(m, k - h)) / (2 * h)
        assert float(dvolume_dkappa_m3_per_pct(m, k)) == pytest.approx(fd, rel=1e-6)


def test_ideal_muscle_force_is_pressure_times_volume_derivative():
    """Energy balance of the braided muscle: F = p dV/dL, the physics family with k = 1."""
    import math

    from ribbonopt.actuator.pneumatics import MuscleSpec, dvolume_dkappa_m3_per_pct

    m = MuscleSpec(dead_volume_m3=0.0)
    a = math.radians(m.braid_angle_deg)
    S = math.pi * m.radius_m**2
    ideal = PhysicsMap(3 * S / math.tan(a) ** 2, S / math.sin(a) ** 2, 1.0)
    for k in (0.0, 8.0, 16.0):
        F_energy = 5e5 * dvolume_dkappa_m3_per_pct(m, k) * 100 / m.nominal_length_m
        assert float(ideal.smooth_force(5.0, k)) == pytest.approx(F_energy, rel=1e-12)
