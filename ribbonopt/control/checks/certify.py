"""Certificates of a tuned design.

(a) Independent verification: the exact sampled closed loop, with the Lagrange delay
    line the controller runs, and all its eigenvalues by LAPACK, on the design scenarios
    and on held-out random ones. Each pole that root continuation tracked must be an
    eigenvalue, and none may lie outside the unit circle.
(b) Absolute stability under the muscle's force saturation: discrete circle criterion
    for the sector [0, k], as a KYP-lemma LMI, each answer proved by a checked Riccati
    solution or a frequency that rules the LMI out (control/checks/kyp.py), else solved by
    Clarabel through cvxpy. The
    saturation sits between the commanded and the applied force change; the linear part
    G (applied → commanded) has a state dimension of several hundred with a long delay
    line. So the LMI is posed on a balanced truncation G_r, and the truncation error
    bound δ (twice the sum of the discarded Hankel singular values) is charged against
    the sector: Re G ≥ Re G_r − δ.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
from scipy.optimize import minimize_scalar

from ribbonopt.control.checks.kyp import KYP_EPS, infeasibility_witness, riccati_certificate, rules_out_every_p
from ribbonopt.control.loop.closed_loop import closed_loop
from ribbonopt.control.loop.evaluate import PlantBank, evaluate
from ribbonopt.control.loop.transfer import residue_plant
from ribbonopt.control.plant.sampled import SampledPlant
from ribbonopt.control.loop.structure import ControllerParams, controller_ss, filter_sections, lagrange_taps
from ribbonopt.threads import thread_map

__all__ = ["Verification", "channel_controller_response", "frequency_grid", "verify_design", "SectorCertificate", "circle_certificate", "loop_realisation",
           "loop_frequency_response", "loop_response", "at_corner"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Verification:
    """All eigenvalues of the exact closed loop, matched to the tracked structural poles."""

    zeta: np.ndarray  # (S, n_modes): damping of the eigenvalue matching each tracked pole
    spectral_radius: np.ndarray  # (S,) over every closed-loop pole
    max_mismatch: float  # largest |λ − z_tracked| / |z_tracked| (continuation vs LAPACK)


def at_corner(params: ControllerParams, shift_samples: int, gain: float) -> ControllerParams:
    """The controller that closes the nominal plant into the loop of an uncertainty corner:
    its delay longer by the corner's samples (its Lagrange weights unchanged), its gain
    times the corner's factor."""
    return params.with_(delay_s=params.delay_s + int(shift_samples) * params.sample_time_s,
                        gains_Ns_per_m=tuple(gain * g for g in params.gains_Ns_per_m))


def verify_design(plants: list[SampledPlant], params: ControllerParams, sensor_of_actuator=(0,),
                  corners=None) -> Verification:
    """Every closed-loop eigenvalue (numpy/LAPACK) of the exact sampled loop with the
    Lagrange delay line; each structural pole found by continuation must be one of them.
    With ``corners`` ((extra delay samples, gain factor) per plant) the continuation runs on
    the shifted plant (:meth:`PlantBank.at_corners`) and LAPACK on the nominal plant closed
    by the shifted controller (:func:`at_corner`): two independent routes to one loop."""
    bank = PlantBank.stack([residue_plant(sp, 0, sensor_of_actuator[0]) for sp in plants])
    if corners is not None:
        c = np.asarray(corners, float).reshape(-1, 2)
        bank = bank.at_corners(np.arange(len(plants)), c[:, 0].astype(int), c[:, 1])
    ev = evaluate(bank, params)

    def eigenvalues(i: int) -> np.ndarray:
        p_i = params if corners is None else at_corner(params, int(c[i, 0]), float(c[i, 1]))
        return np.linalg.eigvals(closed_loop(sp_of[i], p_i, sensor_of_actuator).A)

    sp_of = list(plants)
    # one LAPACK call per plant, on every core: 255 of 181 x 181 for set-up A's design and
    # held-out scenarios
    lams = thread_map(eigenvalues, range(len(sp_of)))
    Z, R, mis = [], [], 0.0
    for i, (sp, lam) in enumerate(zip(sp_of, lams)):
        R.append(float(np.max(np.abs(lam))))
        zt = ev.z[i]
        j = np.argmin(np.abs(lam[None, :] - zt[:, None]), axis=1)
        mis = max(mis, float(np.max(np.abs(lam[j] - zt) / np.abs(zt))))
        s = np.log(lam[j]) / sp.Ts
        Z.append(-s.real / np.abs(s))
    return Verification(np.array(Z), np.array(R), mis)


def loop_realisation(sp: SampledPlant, params: ControllerParams, sensor: int = 0):
    """(A, B, C, D) of G: applied force change w → commanded force change u (SISO)."""
    Ac, Bc, Cc, Dc = controller_ss(params)
    n, nc = sp.Ad.shape[0], Ac.shape[0]
    m = sp.m
    M = m + 1
    N = n + nc + M  # plant, controller, past inputs w_{k-1} … w_{k-M}
    A = np.zeros((N, N))
    B = np.zeros((N, 1))
    iw = lambda j: n + nc + j - 1  # noqa: E731
    Cy = sp.C[sensor:sensor + 1]
    A[:n, :n] = sp.Ad
    # x_{k+1} = Ad x + G0 w_{k-m} + G1 w_{k-m-1}
    for G, j in ((sp.G0, m), (sp.G1, m + 1)):
        if j == 0:
            B[:n] += G
        else:
            A[:n, iw(j)] += G[:, 0]
    A[n:n + nc, :n] = Bc @ Cy
    A[n:n + nc, n:n + nc] = Ac
    B[iw(1), 0] = 1.0
    for j in range(2, M + 1):
        A[iw(j), iw(j - 1)] = 1.0
    C = np.zeros((1, N))
    C[0, :n] = (Dc @ Cy)[0]
    C[0, n:n + nc] = Cc[0]
    return A, B, C, np.zeros((1, 1))


def loop_frequency_response(sp: SampledPlant, params: ControllerParams, w_rad_per_sample: np.ndarray, sensor: int = 0):
    """G(e^{iω}) from transfer functions: the controller (filter, exact Lagrange line,
    gain) times the plant's residue form. Cheap and free of the delay line's Jordan block."""
    return loop_response(sp, params, sensor)(w_rad_per_sample)


def loop_response(sp: SampledPlant, params: ControllerParams, sensor: int = 0):
    """ω (rad/sample) ↦ G(e^{iω}) of :func:`loop_frequency_response`, its pieces (the plant's
    residue form, the Tustin filter, the delay line's taps) formed once: for a search that
    asks for one frequency at a time (the jitter margin's refinement)."""
    controller, plant = _controller_response(params), residue_plant(sp, 0, sensor)

    def G(w_rad_per_sample):
        z = np.exp(1j * np.asarray(w_rad_per_sample))
        return controller(z) * plant.value(z)

    return G


def channel_controller_response(params: ControllerParams, z: np.ndarray) -> np.ndarray:
    """−σ g H(z) D(z): the channel's filter, exact Lagrange delay line and signed gain at z, so
    that the positive-feedback loop is this times the plant's channel response."""
    return _controller_response(params)(z)


def _controller_response(params: ControllerParams):
    """z ↦ :func:`channel_controller_response` (params, z), the filter's sections and the
    taps formed once."""
    (b0, a0), *more = filter_sections(params)  # section by section: the product is ill-conditioned
    n0, wts = lagrange_taps(params.delay_s / params.sample_time_s)

    def response(z):
        zi = 1 / z
        H = np.polyval(b0[::-1], zi) / np.polyval(a0[::-1], zi)
        for bz, az in more:
            H = H * (np.polyval(bz[::-1], zi) / np.polyval(az[::-1], zi))
        D = sum(wj * zi ** (n0 + j) for j, wj in enumerate(wts))
        return -params.signs[0] * params.gains_Ns_per_m[0] * H * D

    return response


def _balanced_truncation(A, B, C, order):
    Wc = sla.solve_discrete_lyapunov(A, B @ B.T)
    Wo = sla.solve_discrete_lyapunov(A.T, C.T @ C)
    Lc = np.linalg.cholesky(Wc + 1e-14 * np.eye(len(A)) * np.trace(Wc))
    Lo = np.linalg.cholesky(Wo + 1e-14 * np.eye(len(A)) * np.trace(Wo))
    U, hsv, Vt = np.linalg.svd(Lo.T @ Lc)
    r = min(order, len(hsv))
    S = np.diag(hsv[:r] ** -0.5)
    T = Lc @ Vt[:r].T @ S
    Ti = S @ U[:, :r].T @ Lo.T
    return Ti @ A @ T, Ti @ B, C @ T, 2 * hsv[r:].sum(), hsv


@dataclass(frozen=True)
class SectorCertificate:
    """The absolute-stability certificate of one loop under the force saturation
    (:func:`circle_certificate`): the sector [0, k] the KYP LMI proves, and how it was reached."""

    certified_sector: float  # k: the LMI proves absolute stability for the sector [0, k]; 0 if none
    certified: bool  # k ≥ 1, the sector of a saturation
    method: str
    multiplier_eta: float  # Tsypkin multiplier 1 + η (1 − z⁻¹); η = 0 is the circle criterion
    reduced_order: int
    truncation_bound: float  # max |M| |G − G_r| on the grid, charged against the sector
    frequency_check_sector: float  # the frequency-domain test on the full loop
    message: str

    def to_json(self) -> dict:
        """Every field as ``tuning.json``'s ``certificate`` table holds it (numpy floats as float)."""
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in self.__dict__.items()}


def frequency_grid(sp: SampledPlant, n: int = 6000) -> np.ndarray:
    """Frequencies (rad/sample): uniform plus dense bands at every structural mode."""
    w = [np.linspace(1e-5, np.pi, n)]
    for s in sp.cont.open_loop_poles:
        wc = abs(s.imag) * sp.Ts
        w.append(wc * (1 + np.linspace(-0.2, 0.2, 801)))
    w = np.concatenate(w)
    return np.unique(w[(w > 0) & (w <= np.pi)])


def _tsypkin_sector(G: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """Best η ≥ 0 and the sector it proves: 1/k = max_ω Re[(1 + η(1 − e^{-iω})) G]."""
    zi = np.exp(-1j * w)
    f = lambda eta: float(np.max(((1 + eta * (1 - zi)) * G).real))  # noqa: E731
    best_eta, best = 0.0, f(0.0)
    etas = np.r_[0.0, np.geomspace(1e-2, 1e3, 41)]
    vals = [f(e) for e in etas]
    i = int(np.argmin(vals))
    lo, hi = etas[max(i - 1, 0)], etas[min(i + 1, len(etas) - 1)]
    r = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-4})
    for eta, val in ((etas[i], vals[i]), (float(r.x), float(r.fun))):
        if val < best:
            best_eta, best = eta, val
    return best_eta, (np.inf if best <= 0 else 1 / best)


def _real_modal(A, B, C):
    """Real block-diagonal (modal) coordinates: makes AᵀPA sparse in P, which keeps the
    interior-point KKT system of the LMI sparse."""
    lam, V = np.linalg.eig(A)
    cols, done = [], np.zeros(len(lam), bool)
    for i in np.argsort(-np.abs(lam)):
        if done[i]:
            continue
        if abs(lam[i].imag) > 1e-12 * max(1.0, abs(lam[i])):
            j = int(np.argmin(np.abs(lam - np.conj(lam[i])) + done * 1e9 + (np.arange(len(lam)) == i) * 1e9))
            cols += [V[:, i].real, V[:, i].imag]
            done[[i, j]] = True
        else:
            cols.append(V[:, i].real)
            done[i] = True
    T = np.column_stack(cols)
    Ti = np.linalg.inv(T)
    Am = Ti @ A @ T
    Am[np.abs(Am) < 1e-12 * np.abs(Am).max()] = 0.0
    return Am, Ti @ B, C @ T


class _KypLmi:
    """KYP LMI of V(x+) − V(x) + 2 w (y − w/k) < 0, y = C x, compiled once; 1/k is a
    parameter so a bisection re-solves without re-canonicalising."""

    def __init__(self, A, B, C, modal: bool = True):
        # imported here: cvxpy costs the command 1–3 s to import, and the LMI is solved only
        # where control/checks/kyp.py neither proves nor rules out a sector
        import cvxpy as cp

        self._cp = cp
        if modal:  # sparse and fast, but only as well conditioned as the eigenvectors
            A, B, C = _real_modal(A, B, C)
            A = sps.csr_matrix(A)
        n = A.shape[0]
        self.P = cp.Variable((n, n), symmetric=True)
        self.inv_k = cp.Parameter(nonneg=True)
        eps = KYP_EPS
        M = cp.bmat([[A.T @ self.P @ A - self.P, A.T @ self.P @ B + C.T],
                     [B.T @ self.P @ A + C, B.T @ self.P @ B - 2 * cp.reshape(self.inv_k, (1, 1), order="C")]])
        self.prob = cp.Problem(cp.Minimize(0), [self.P >> eps * np.eye(n), 0.5 * (M + M.T) << -eps * np.eye(n + 1)])
        self.solves = 0

    def feasible(self, inv_k: float) -> bool:
        if inv_k <= 0:
            return False
        cp = self._cp
        self.inv_k.value = inv_k
        self.solves += 1
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.prob.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            return False
        return self.prob.status == "optimal"


def circle_certificate(sp: SampledPlant, params: ControllerParams, order: int = 30, sensor: int = 0) -> SectorCertificate:
    """Absolute stability with the saturation: Tsypkin (discrete Popov) multiplier, found
    on the frequency grid; proved by the KYP LMI on a balanced truncation of the loop."""
    A, B, C, D = loop_realisation(sp, params, sensor)
    method = ("Tsypkin/circle criterion, KYP LMI on a balanced truncation: a checked Riccati solution, or an unstable "
              "truncation or a frequency that rules it out, else cvxpy + Clarabel")
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1:
        return SectorCertificate(0.0, False, method, 0.0, 0, np.inf, 0.0,
                                 "not certified: the loop with the saturation removed (open) is not stable")
    w = frequency_grid(sp)
    G = loop_frequency_response(sp, params, w, sensor)
    eta, k_freq = _tsypkin_sector(G, w)
    Ar, Br, Cr, _, _ = _balanced_truncation(A, B, C, order)
    z = np.exp(1j * w)
    Gr = np.array([(Cr @ np.linalg.solve(zz * np.eye(len(Ar)) - Ar, Br))[0, 0] for zz in z[:: max(1, len(z) // 3000)]])
    wr = w[:: max(1, len(z) // 3000)]
    Mz = np.abs(1 + eta * (1 - np.exp(-1j * wr)))
    delta = float(np.max(Mz * np.abs(loop_frequency_response(sp, params, wr, sensor) - Gr)))
    # multiplier as an augmented output: ỹ_k = (1 + η) y_k − η y_{k−1}
    n = Ar.shape[0]
    Aa = np.block([[Ar, np.zeros((n, 1))], [Cr, np.zeros((1, 1))]])
    Ba = np.vstack([Br, [[0.0]]])
    Ca = np.hstack([(1 + eta) * Cr, [[-eta]]])
    lmis: list[_KypLmi] = []
    unstable_reduced = rules_out_every_p(Aa)

    def feasible(inv_k: float) -> bool:
        """Each answer proved in milliseconds (control/checks/kyp.py) where it can be; else
        the SDP: the fast modal form first, balanced (dense, well conditioned) when it says no."""
        if inv_k <= 0 or unstable_reduced:
            return False
        if riccati_certificate(Aa, Ba, Ca, inv_k) is not None:
            return True
        if infeasibility_witness(Aa, Ba, Ca, inv_k, w) is not None:
            return False
        log.info("saturation certificate: 1/k = %.6g neither proved nor ruled out directly; solving the LMI", inv_k)
        if not lmis:
            lmis.append(_KypLmi(Aa, Ba, Ca, modal=True))
        if lmis[0].feasible(inv_k):
            return True
        if len(lmis) == 1:
            lmis.append(_KypLmi(Aa, Ba, Ca, modal=False))
        return lmis[1].feasible(inv_k)

    # G_r must satisfy Re[M G_r] < 1/k − δ, while max Re[M G_r] can be max Re[M G] + δ:
    # aim at a sector with room for both
    k_try = min(1.0, 1 / (1 / k_freq + 2.5 * delta) if np.isfinite(k_freq) else 1.0)
    ok = feasible(1 / k_try - delta)
    k_cert = k_try if ok else 0.0
    if not ok:  # a smaller sector, then, by a short bisection
        lo, hi = 0.0, k_try
        for _ in range(3):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if feasible(1 / mid - delta) else (lo, mid)
        k_cert = lo
    certified = k_cert >= 1.0
    msg = (f"certified: absolutely stable for every monotone force nonlinearity in [0, {k_cert:.3g}], the "
           "saturation included" if certified else
           f"not certified: the LMI proves the sector [0, {k_cert:.3g}] only (frequency test on the full loop: "
           f"[0, {k_freq:.3g}]); the saturation needs [0, 1]")
    return SectorCertificate(float(k_cert), bool(certified), method, float(eta), n, delta, float(k_freq), msg)
