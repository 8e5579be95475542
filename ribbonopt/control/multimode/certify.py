"""Absolute stability of the multivariable loop under every pair's force saturation: the
multivariable circle criterion with a diagonal multiplier, posed as linear matrix
inequalities in cvxpy and solved by Clarabel, on a dense frequency grid.

The saturations sit between the commanded force changes u (one per pair) and the
applied ones w = φ(u), each φ_a monotone in the sector [0, k]. With the linear part
u = G(z) w (the sampled plant with its force loops, the controller's channels with
their Lagrange delay lines), the loop is absolutely stable if the loop without the
saturations (k = 0) is stable and a diagonal Λ ≻ 0 gives

    He(Λ G(e^{iω})) ≺ (2/k) Λ    for every ω,

one multiplier per pair because each saturates on its own. For a fixed k this is linear
in Λ; a 3 × 3 Hermitian inequality is written as the 6 × 6 real one. The grid holds
every structural mode densely; the LMI is solved on its worst frequencies, checked on
all of them, and the violators are added (cutting planes) until none is left. The
largest k up to 1 is found by bisection in log k, from the sector Λ = I shows up to 8
times it.

Why not the KYP LMI on a state space, as the single loop does: G has about 490 states
(three delay lines) whose Hankel singular values decay slowly (a balanced truncation
to 40 states leaves an H∞ bound of 25 against a loop gain of about 140), so the
truncation's error bound eats any sector. The test here holds at the grid's
frequencies, which is what the report says; between them it is not a proof.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from ribbonopt.control.loop.transfer import filter_at
from ribbonopt.control.multimode.structure import MultiModeController
from ribbonopt.control.plant.sampled import SampledPlant
from ribbonopt.control.loop.structure import lagrange_taps

__all__ = ["MultiSectorCertificate", "multi_circle_certificate", "loop_frequency_response_multi", "frequency_grid"]


def frequency_grid(sp: SampledPlant, n: int = 3000) -> np.ndarray:
    """rad/sample: uniform, plus ±20 % around every structural mode, densely."""
    w = [np.linspace(1e-4, np.pi, n)] + [abs(s.imag) * sp.Ts * (1 + np.linspace(-0.2, 0.2, 401))
                                         for s in sp.cont.open_loop_poles]
    w = np.concatenate(w)
    return np.unique(w[(w > 0) & (w <= np.pi)])


def loop_frequency_response_multi(sp: SampledPlant, ctrl: MultiModeController, w: np.ndarray) -> np.ndarray:
    """G(e^{iω}) (F, pairs, pairs): applied force changes → commanded ones, the plant by
    its sampled state space, the channels with their Tustin filters and exact Lagrange
    lines (the runtime's, not the ideal delay)."""
    z = np.exp(1j * np.asarray(w, float))
    n = sp.Ad.shape[0]
    m = sp.m
    jd = m + 1 if sp.cont.delay_s / sp.Ts - m > 1e-12 else m
    Gd = sp.G0[None] * (z ** -m)[:, None, None] + sp.G1[None] * (z ** (-m - 1))[:, None, None]
    X = np.linalg.solve(z[:, None, None] * np.eye(n)[None] - sp.Ad[None], Gd)
    P = sp.C[None] @ X + sp.D[None] * (z ** -jd)[:, None, None]  # (F, sensors, pairs)
    lam = []
    for j, c in enumerate(ctrl.channels):
        p = ctrl.channel_params(j)
        H, _ = filter_at(p, z)
        n0, wts = lagrange_taps(p.delay_s / p.sample_time_s)
        line = sum(wt * z ** -(n0 + i) for i, wt in enumerate(wts))
        lam.append(-c.sign * c.gain_Ns_per_m * H * line)
    K = ctrl.B[None] @ (np.stack(lam, -1)[:, :, None] * ctrl.W[None])  # (F, pairs, sensors)
    return K @ P


@dataclass(frozen=True)
class MultiSectorCertificate:
    """The multivariable circle criterion's verdict (:func:`multi_circle_certificate`): the
    sector [0, k] shown on the frequency grid for every pair's saturation, the diagonal
    multiplier that shows it, and how it was found."""

    certified_sector: float  # k: the test holds for every pair's nonlinearity in [0, k]
    certified: bool  # k ≥ 1: the saturations
    method: str
    frequencies: int
    multipliers: tuple[float, ...]  # Λ, normalised to its smallest entry
    unit_multiplier_sector: float  # the sector with Λ = I, for comparison
    lmi_solves: int
    scenario: str
    message: str

    def to_json(self) -> dict:
        """Every field as the multimode tuning file's ``certificate`` table holds it (tuples as lists)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def _worst_eig(G: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Per frequency, λ_max(Λ^{-1/2} He(Λ G) Λ^{-1/2}) / 2: the test holds for k below its reciprocal."""
    s = np.sqrt(lam)
    H = lam[None, :, None] * G
    H = 0.5 * (H + np.conj(np.swapaxes(H, 1, 2))) / np.outer(s, s)[None]
    return np.linalg.eigvalsh(H)[:, -1]


class _Lmi:
    """Feasibility of He(Λ G_f) ⪯ 2 t Λ − ε I on a set of frequencies, Λ ⪰ I diagonal."""

    def __init__(self, p: int):
        self.p = p
        self.lam = cp.Variable(p)
        self.solves = 0

    def feasible(self, G: np.ndarray, t: float):
        L = cp.diag(self.lam)
        cons = [self.lam >= 1, self.lam <= 1e4]
        for Gf in G:
            Hr = 0.5 * ((L @ Gf.real) + (L @ Gf.real).T)
            Hi = 0.5 * ((L @ Gf.imag) - (L @ Gf.imag).T)
            R = 2 * t * L - Hr
            M = cp.bmat([[R, Hi], [-Hi, R]])  # [[Re, −Im], [Im, Re]] of 2tΛ − He(ΛG) ⪰ 0
            cons.append(0.5 * (M + M.T) >> 1e-9 * np.eye(2 * self.p))
        prob = cp.Problem(cp.Minimize(cp.sum(self.lam)), cons)
        self.solves += 1
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                prob.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            return None
        return None if prob.status != "optimal" else np.asarray(self.lam.value, float)


#: cutting planes: the LMI starts on this many of the grid's worst frequencies and adds
#: this many violators a pass, up to MAX_PASSES passes
START_FREQUENCIES, ADD_FREQUENCIES, MAX_PASSES = 48, 32, 6


def _prove(lmi: _Lmi, G: np.ndarray, k: float):
    """Λ with which the test holds at every grid frequency for the sector [0, k], or None."""
    t = 1.0 / k
    idx = np.argsort(-_worst_eig(G, np.ones(G.shape[1])))[:START_FREQUENCIES]
    for _ in range(MAX_PASSES):
        lam = lmi.feasible(G[idx], t)
        if lam is None:
            return None
        bad = np.nonzero(_worst_eig(G, lam) >= t)[0]
        if bad.size == 0:
            return lam
        new = bad[np.argsort(-_worst_eig(G[bad], lam))][:ADD_FREQUENCIES]
        idx = np.union1d(idx, new)
    return None


def multi_circle_certificate(sp: SampledPlant, ctrl: MultiModeController, scenario: str = "empty",
                             bisections: int = 7) -> MultiSectorCertificate:
    """The largest sector proved up to [0, 1], to about 1.6 % (7 bisections of a factor-8
    bracket in log k)."""
    method = ("multivariable circle criterion, diagonal multiplier, LMIs (cvxpy + Clarabel) on a dense frequency "
              "grid with cutting planes")
    w = frequency_grid(sp)
    # k = 0 (no force applied): the plant and the controller each on their own
    rho = max(np.abs(np.linalg.eigvals(sp.Ad)).max(), np.abs(np.linalg.eigvals(ctrl.state_space()[0])).max())
    if rho >= 1:
        return MultiSectorCertificate(0.0, False, method, len(w), (), 0.0, 0, scenario,
                                      "not certified: the loop with the saturations removed (open) is not stable")
    G = loop_frequency_response_multi(sp, ctrl, w)
    k_unit = float(1 / max(_worst_eig(G, np.ones(G.shape[1])).max(), 1e-300))
    lmi = _Lmi(G.shape[1])
    # Λ = I shows a sector on the grid; the multiplier can only widen it: bracket from there,
    # up to the saturations' sector (a wider one is not asked for)
    best_lam, k_cert = np.ones(G.shape[1]), 0.0
    lo, hi = np.log(min(1.0, 0.99 * k_unit)), np.log(min(1.0, 8.0 * k_unit))
    lam = _prove(lmi, G, float(np.exp(lo)))
    if lam is None:
        lo = np.log(1e-4)
    else:
        k_cert, best_lam = float(np.exp(lo)), lam
    for _ in range(bisections if k_cert < 1.0 else 0):
        mid = 0.5 * (lo + hi)
        lam = _prove(lmi, G, float(np.exp(mid)))
        if lam is not None:
            lo, k_cert, best_lam = mid, float(np.exp(mid)), lam
        else:
            hi = mid
    if k_cert < 1.0 and hi >= 0.0 and (lam := _prove(lmi, G, 1.0)) is not None:
        k_cert, best_lam = 1.0, lam
    certified = k_cert >= 1.0
    msg = (f"certified on the grid: every pair's monotone force nonlinearity in [0, {k_cert:.3g}], the saturations "
           "included" if certified else
           f"not certified: the multivariable circle criterion holds for the sector [0, {k_cert:.3g}] only "
           f"({len(w)} frequencies; with Λ = I [0, {k_unit:.3g}]); the saturations need [0, 1]")
    return MultiSectorCertificate(float(k_cert), bool(certified), method, int(len(w)),
                                  tuple(float(x / best_lam.min()) for x in best_lam), k_unit, lmi.solves, scenario, msg)
