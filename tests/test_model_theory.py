"""Analytic limits: the two-plate chain by hand, and Irvine's elastic catenary for N = 64."""

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import HandrailSpec, uniform_bridge
from ribbonopt.model.chain import nominal_parameters, plate_chain
from ribbonopt.model.equilibrium import operating_point
from ribbonopt.model.linear import linearise, modal_analysis
from ribbonopt.model.pedestrians import no_pedestrians


def _modes(bridge):
    ch = plate_chain(bridge, HandrailSpec(1.0))
    op = operating_point(ch, nominal_parameters(bridge), no_pedestrians(ch.layout))
    return ch, op, modal_analysis(linearise(ch, op))


def test_two_plates_by_hand():
    # one coordinate q = -w (w: midspan sag). V = P w²/L + k w⁴/(4L²) - m g w
    # equilibrium 2Pw/L + k w³/L² = m g;  K = 2P/L + 3k w²/L²
    # M = m/2 + 2I/L² + m w²/(2L²)  (vertical, rotational, horizontal kinetic energy)
    b = uniform_bridge(2, length=10.0, mass=2000.0, prestress=5e4, k=2e6)
    ch, op, modes = _modes(b)
    L, m, I, P, k, g = 5.0, 1000.0, b.plate_inertias_kgm2[0], 5e4, 2e6, 9.81
    w = brentq(lambda w: 2 * P * w / L + k * w**3 / L**2 - m * g, 0, 5)
    assert op.midspan_sag_m == pytest.approx(w, rel=1e-10)
    K = 2 * P / L + 3 * k * w**2 / L**2
    M = m / 2 + 2 * I / L**2 + m * w**2 / (2 * L**2)
    assert modes.omega_rad_s[0] == pytest.approx(np.sqrt(K / M), rel=1e-10)
    assert op.horizontal_force_N == pytest.approx(P + k * (w**2 / L) / 2, rel=1e-10)


def _irvine_symmetric(lam2: float, n: int) -> float:
    """n-th root ω̄ of tan(ω̄/2) = ω̄/2 - (4/λ²)(ω̄/2)³."""
    f = lambda x: np.tan(x) - x + 4 / lam2 * x**3
    # the n-th root lies in ((2n-1)π/2, (2n+1)π/2) for x = ω̄/2, above the branch point
    lo, hi = (2 * n - 1) * np.pi / 2 + 1e-9, (2 * n + 1) * np.pi / 2 - 1e-9
    return 2 * brentq(f, lo, hi) if f(lo) * f(hi) < 0 else 2 * brentq(f, 1e-3, np.pi / 2 - 1e-9)


def test_many_plates_approach_irvine():
    n = 64
    b = uniform_bridge(n)
    ch, op, modes = _modes(b)
    l, mu, g, k = b.length_m, b.total_mass_kg / b.length_m, 9.81, b.bearing_stiffness_N_per_m
    H = op.horizontal_force_N
    # extensibility lumped in the two bearings: horizontal compliance 2/k for the chain
    lam2 = (mu * g * l / H) ** 2 * l * k / (2 * H)
    scale = np.sqrt(H / mu) / l / (2 * np.pi)  # ω̄ -> Hz
    sym = [_irvine_symmetric(lam2, j) for j in (1, 2)]
    anti = [2 * np.pi, 4 * np.pi]
    expected = sorted([s * scale for s in sym] + [a * scale for a in anti])
    f = modes.frequencies_hz[:4]
    np.testing.assert_allclose(f, expected, rtol=0.005)
    assert modes.types[:4] == ("symmetric", "antisymmetric", "symmetric", "antisymmetric")


def test_irvine_limit_sharpens_with_more_plates():
    """The discrete chain converges towards the continuum: error at 64 plates < error at 16."""
    errs = []
    for n in (16, 64):
        b = uniform_bridge(n)
        _, op, modes = _modes(b)
        mu = b.total_mass_kg / b.length_m
        f_anti = np.sqrt(op.horizontal_force_N / mu) / b.length_m
        errs.append(abs(modes.frequencies_hz[1] / f_anti - 1))
    assert errs[1] < errs[0]
