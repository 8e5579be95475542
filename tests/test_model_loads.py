"""Pedestrian mass and the handrail actuator."""

import numpy as np
import pytest

from conftest import HandrailSpec, uniform_bridge
from ribbonopt.model.chain import nominal_parameters, plate_chain
from ribbonopt.model.equilibrium import operating_point
from ribbonopt.model.linear import linearise, modal_analysis
from ribbonopt.model.pedestrians import no_pedestrians, pedestrian_moments
from ribbonopt.problem.schema import ActuatorSpec


@pytest.fixture(scope="module")
def bare():
    b = uniform_bridge(8)
    ch = plate_chain(b, HandrailSpec(1.0), (ActuatorSpec("mid", 6.52),))
    p = nominal_parameters(b)
    op = operating_point(ch, p, no_pedestrians(ch.layout))
    lin = linearise(ch, op)
    return ch, p, lin, modal_analysis(lin)


@pytest.mark.parametrize("masses,positions", [([80.0], [6.52]), ([75.0] * 5, [1.0, 3.5, 6.0, 8.0, 12.0])])
def test_pedestrian_mass_lowers_frequencies_as_rayleigh_predicts(bare, masses, positions):
    ch, p, lin0, modes0 = bare
    m_ped = pedestrian_moments(ch.layout, masses, positions)
    op = operating_point(ch, p, m_ped)
    lin = linearise(ch, op)
    modes = modal_analysis(lin)
    # stationary Rayleigh quotient with the unloaded shapes and the loaded M, K
    for j in range(3):
        phi = modes0.shapes[:, j]
        rq = np.sqrt(phi @ lin.K @ phi / (phi @ lin.M @ phi))
        assert modes.omega_rad_s[j] == pytest.approx(rq, rel=2e-3)
        if j == 0:
            assert rq >= modes.omega_rad_s[0] * (1 - 1e-12)  # upper bound for the lowest mode
    # the mode-1 frequency drops, by about the mass ratio (mass dominates the extra sag)
    assert modes.frequencies_hz[0] < modes0.frequencies_hz[0]


def test_pedestrian_kinetic_energy_is_that_of_a_point_on_the_plate(bare, rng):
    """T(with pedestrian) - T(without) = ½ m |v|² of the deck point, from independent geometry."""
    ch, p, lin, _ = bare
    L = np.asarray(ch.bridge.plate_lengths_m)
    m, s = 80.0, 3.0
    pt = ch.layout.locate(s)
    m_ped = pedestrian_moments(ch.layout, [m], [s])
    q = lin.op.q + 0.02 * rng.standard_normal(7)
    qd = rng.standard_normal(7)

    def point(qv):
        z = np.r_[0.0, qv, 0.0]
        short = np.diff(z) ** 2 / (2 * L)
        x = np.r_[0.0, np.cumsum(L - short)] + short.sum() / 2
        i, xi = pt.plate, pt.xi
        return np.array([(1 - xi) * x[i] + xi * x[i + 1], (1 - xi) * z[i] + xi * z[i + 1]])

    v = (point(q + 1e-6 * qd) - point(q - 1e-6 * qd)) / 2e-6
    dT = float(ch.kinetic(q, qd, p, m_ped)) - float(ch.kinetic(q, qd, p, np.zeros_like(m_ped)))
    assert dT == pytest.approx(0.5 * m * v @ v, rel=1e-7)
    # and its weight: potential difference is m g z
    dV = float(ch.potential(q, [0.0], p, m_ped)) - float(ch.potential(q, [0.0], p, np.zeros_like(m_ped)))
    assert dV == pytest.approx(m * 9.81 * point(q)[1], rel=1e-10)


def test_pedestrian_moments_exact_for_point_mass():
    from ribbonopt.geometry.layout import ChainLayout

    lay = ChainLayout((2.0, 2.0))
    mom = pedestrian_moments(lay, [70.0], [3.0])  # plate 2 at xi = 0.5
    np.testing.assert_allclose(mom, [0, 0, 0, 70, 35, 17.5])


def test_handrail_reading_reaches_mode1_better_than_local():
    b = uniform_bridge(8)
    out = {}
    for tr in ("handrail", "local"):
        ch = plate_chain(b, HandrailSpec(1.0), (ActuatorSpec("mid", 6.52, tr),))
        op = operating_point(ch, nominal_parameters(b), no_pedestrians(ch.layout))
        out[tr] = modal_analysis(linearise(ch, op)).participation[0, 0]
    assert abs(out["local"]) > 1e-3
    assert abs(out["handrail"]) > 3 * abs(out["local"])


def test_handrail_force_is_virtual_work_of_its_length(bare, rng):
    """B = -∂l/∂q against a central difference of the handrail length."""
    ch, p, lin, modes = bare
    q = lin.op.q
    eps = 1e-6
    fd = np.array([(float(ch.handrail_length(q + eps * e)) - float(ch.handrail_length(q - eps * e))) / (2 * eps)
                   for e in np.eye(ch.n_dof)])
    # the difference of two lengths of about 13 m is rounded to a few ulp of 13 m: that over
    # 2 eps is the central difference's own noise (3e-9; its asymmetry between mirrored
    # joints shows it), which bounds the absolute agreement
    noise = 4 * np.finfo(float).eps * float(ch.handrail_length(q)) / (2 * eps)
    np.testing.assert_allclose(lin.B[:, 0], -fd, rtol=1e-6, atol=noise)


def test_handrail_force_first_order_is_moments_at_end_plates():
    """Straight chain: l = l0 - h (θ_N - θ_1) to first order, so B = -∂l/∂q = -h/L at q_1 and q_N-1."""
    b = uniform_bridge(8)
    L = b.plate_lengths_m[0]
    for h in (0.5, 1.0, 2.0):
        ch = plate_chain(b, HandrailSpec(h), (ActuatorSpec("mid", 6.52),))
        B = -np.asarray(ch.handrail_jacobian(np.zeros(7))).ravel()
        expected = np.zeros(7)
        expected[[0, -1]] = -h / L
        np.testing.assert_allclose(B, expected, rtol=1e-9, atol=1e-12)


def test_pretension_shifts_operating_point():
    b = uniform_bridge(8)
    ch = plate_chain(b, HandrailSpec(1.0), (ActuatorSpec("mid", 6.52),))
    p = nominal_parameters(b)
    op0 = operating_point(ch, p, no_pedestrians(ch.layout))
    op1 = operating_point(ch, p, no_pedestrians(ch.layout), [2000.0])
    # the tendon runs on the concave side of the sagging deck: pulling it shortens its
    # path by curving the deck more, so pre-tension deepens the sag
    assert op1.midspan_sag_m > op0.midspan_sag_m
    assert float(ch.handrail_length(op1.q)) < float(ch.handrail_length(op0.q))


@pytest.mark.parametrize("geometry", ["small_angle", "exact"])
@pytest.mark.parametrize("transmission", ["handrail", "local"])
def test_the_tendon_length_is_that_of_posts_standing_on_the_plates(geometry, transmission, rng):
    """Independent geometry, at large deflections where second-order terms show: each
    post stands h along its plate's normal, (−sin θ, cos θ), at its fraction of the
    plate; the joints move in by the plates' shortening, both bearings by half of it; the
    tendon is the straight members between consecutive post tops it runs along. The
    first-order test above cannot see which way the posts point, nor their tops' heights."""
    from ribbonopt.geometry.tendons import tendon_members

    b = uniform_bridge(8, geometry=geometry)
    h, fractions = 1.1, (0.25, 0.75)
    act = ActuatorSpec("mid", 6.52, transmission)
    ch = plate_chain(b, HandrailSpec(h, fractions), (act,))
    L = np.asarray(b.plate_lengths_m)
    x0 = np.r_[0.0, np.cumsum(L)]
    posts0 = np.array([x0[i] + f * L[i] for i in range(8) for f in fractions])
    members = list(tendon_members(posts0, act, float(x0[-1])))
    for _ in range(4):
        q = -0.2 + 0.15 * rng.standard_normal(7)  # a sagged, wavy deck: angles up to ~0.3 rad
        z = np.r_[0.0, q, 0.0]
        s = np.diff(z) / L
        theta = np.arcsin(s) if geometry == "exact" else s
        sin_t = s
        cos_t = np.sqrt(1 - s**2) if geometry == "exact" else 1 - theta**2 / 2
        short = L * (1 - cos_t)
        x = x0 + np.r_[0.0, -np.cumsum(short)] + short.sum() / 2
        tops = np.array([((1 - f) * x[i] + f * x[i + 1] - h * sin_t[i], (1 - f) * z[i] + f * z[i + 1] + h * cos_t[i])
                         for i in range(8) for f in fractions])
        length = sum(float(np.hypot(*(tops[k + 1] - tops[k]))) for k in members)
        assert float(ch.handrail_length(q)) == pytest.approx(length, rel=1e-12)
