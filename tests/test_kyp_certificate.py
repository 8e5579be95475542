"""The saturation certificate's KYP LMI decided without the SDP (control/checks/kyp.py):
each answer is a proof, the SDP (cvxpy + Clarabel) agrees with it, and the certificate of a
real loop is the one the SDP alone gives; the continuous check's continuation by shift and
invert picks the root the whole spectrum does."""

import numpy as np
import pytest

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.checks import certify
from ribbonopt.control.checks.continuous import continuous_mode1, nearest_dde_root
from ribbonopt.control.checks.kyp import (KYP_EPS, infeasibility_witness, lmi_holds, riccati_certificate,
                                         rules_out_every_p)
from ribbonopt.control.loop.continuous import closed_loop_dde, dde_roots
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.problem.schema import PedestrianScenario

LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.002)
DESIGN = ControllerParams((5500.0,), 0.16, 0.2, 1.8, variant="acceleration", signs=(-1,))


def _two_modes():
    """Two lightly damped discrete modes (ζ 1 % and 2 %), G = C (zI − A)⁻¹ B."""
    blocks = []
    for w, z in ((0.05, 0.01), (0.4, 0.02)):
        r, th = np.exp(-z * w), w * np.sqrt(1 - z * z)
        blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
    A = np.block([[blocks[0], np.zeros((2, 2))], [np.zeros((2, 2)), blocks[1]]])
    B = np.array([[0.02], [0.05], [0.1], [0.03]])
    C = np.array([[0.3, -0.1, 0.2, 0.4]])
    return A, B, C


def _peak_re_G(A, B, C, n=400001):
    w = np.linspace(0, np.pi, n)
    lam, V = np.linalg.eig(A)
    res = (C @ V)[0] * np.linalg.solve(V, B)[:, 0]
    return float((res[None, :] / (np.exp(1j * w)[:, None] - lam[None, :])).sum(axis=1).real.max())


def test_first_order_loop_is_decided_at_its_analytic_sector():
    """G = cb/(z − a): max Re G on the circle is cb/(1 − a) at ω = 0, so the LMI holds for
    1/k above it and for no P below it."""
    a, b, c = 0.9, 0.5, 0.4
    A, B, C = np.array([[a]]), np.array([[b]]), np.array([[c]])
    peak = c * b / (1 - a)
    P = riccati_certificate(A, B, C, 1.01 * peak)
    assert P is not None
    # the LMI from its definition, not through the module's helper
    M = np.block([[A.T @ P @ A - P, A.T @ P @ B + C.T], [B.T @ P @ A + C, B.T @ P @ B - 2 * 1.01 * peak]])
    assert np.linalg.eigvalsh(P).min() >= KYP_EPS and np.linalg.eigvalsh(M).max() <= -KYP_EPS
    assert riccati_certificate(A, B, C, 0.99 * peak) is None
    w = infeasibility_witness(A, B, C, 0.99 * peak, np.linspace(1e-5, np.pi, 200))
    assert w is not None
    assert (c * b / (np.exp(1j * w) - a)).real >= 0.99 * peak
    assert infeasibility_witness(A, B, C, 1.01 * peak, np.linspace(1e-5, np.pi, 200)) is None


@pytest.mark.parametrize("ratio", [0.9, 0.999, 1.02, 1.5, 4.0])
def test_the_sdp_agrees_with_each_proof(ratio):
    """Two resonant modes, 1/k around the peak of Re G: the Riccati solution is a point of
    the LMI, a witness frequency rules it out, and Clarabel's answer is the same."""
    A, B, C = _two_modes()
    inv_k = ratio * _peak_re_G(A, B, C)
    P = riccati_certificate(A, B, C, inv_k)
    w = infeasibility_witness(A, B, C, inv_k, np.linspace(1e-5, np.pi, 3000))
    assert (P is None) != (w is None)  # exactly one proof, never both
    assert (P is not None) == (ratio > 1)
    if P is not None:
        assert lmi_holds(A, B, C, P, inv_k)
    assert certify._KypLmi(A, B, C, modal=False).feasible(inv_k) == (P is not None)


def test_an_unstable_truncation_rules_out_every_sector():
    """One mode of the two outside the unit circle (|λ| = 1.001, as set-up B's truncation
    had it): no P at any 1/k, the SDP agrees; the stable pair is not ruled out so."""
    A, B, C = _two_modes()
    assert not rules_out_every_p(A)
    A[:2, :2] *= 1.001 / np.exp(-0.01 * 0.05)
    assert rules_out_every_p(A)
    for inv_k in (1.0, 100.0):
        assert riccati_certificate(A, B, C, inv_k) is None
        assert not certify._KypLmi(A, B, C, modal=False).feasible(inv_k)


@pytest.fixture(scope="module")
def nominal(default_problem):
    return build_plants(default_problem, [PedestrianScenario("empty")], LOOP, 1e-3).sampled[0]


@pytest.mark.parametrize("gain_factor", [1.0, 2.2])
def test_certificate_is_the_sdps(nominal, gain_factor, monkeypatch):
    """On the default problem's loop (reduced to 10 states, so that the SDP is quick): a
    design and the same design at 2.2 × its gain, known bad (the frequency test on the
    full loop refuses the sector [0, 1]), certified and refused exactly as by the SDP
    alone."""
    p = DESIGN.with_(gains_Ns_per_m=(DESIGN.gains_Ns_per_m[0] * gain_factor,))
    built = []
    monkeypatch.setattr(certify, "_KypLmi", lambda *a, _cls=certify._KypLmi, **k: built.append(1) or _cls(*a, **k))
    fast = certify.circle_certificate(nominal, p, order=10)
    assert not built  # every answer was proved without the SDP
    monkeypatch.undo()
    monkeypatch.setattr(certify, "riccati_certificate", lambda *a: None)
    monkeypatch.setattr(certify, "infeasibility_witness", lambda *a: None)
    slow = certify.circle_certificate(nominal, p, order=10)
    for f in ("certified_sector", "certified", "multiplier_eta", "truncation_bound", "frequency_check_sector",
              "message"):
        assert getattr(fast, f) == getattr(slow, f), f
    if gain_factor > 1:
        assert fast.frequency_check_sector < 1 and not fast.certified


def test_continuation_step_is_the_whole_spectrums_nearest_root(nominal):
    A0, A1, tau = closed_loop_dde(nominal.cont, DESIGN.with_(gains_Ns_per_m=(0.5 * DESIGN.gains_Ns_per_m[0],)))
    r = dde_roots(A0, A1, tau, 40)
    s = nominal.cont.open_loop_poles[0]
    full = r[np.argmin(np.abs(r - s))]
    assert abs(nearest_dde_root(A0, A1, tau, 40, s) - full) <= 1e-9 * abs(full)


def test_continuous_check_follows_mode_1_as_the_full_spectra_do(nominal):
    """The continuation with every step on the whole spectrum (the check before issue 39)
    ends on the same root, bit for bit (20 nodes, to keep the reference quick)."""
    out = continuous_mode1(nominal.cont, DESIGN, nodes=20)
    A0, A1, tau = closed_loop_dde(nominal.cont, DESIGN)
    s = nominal.cont.open_loop_poles[0]
    for frac in np.linspace(0.1, 1.0, 10):
        rr = dde_roots(*closed_loop_dde(nominal.cont, DESIGN.with_(gains_Ns_per_m=(DESIGN.gains_Ns_per_m[0] * frac,)))[:2],
                       tau, 20)
        s = rr[np.argmin(np.abs(rr - s))]
    assert out["zeta1_continuous"] == float(-s.real / abs(s))
    assert out["rightmost_real_part"] == float(np.max(dde_roots(A0, A1, tau, 20).real))
