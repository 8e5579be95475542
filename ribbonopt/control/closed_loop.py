"""The exact discrete-time closed loop, its eigenvalues, and mode tracking by eigenvector.

Mode tracking: an open-loop structural mode j is matched to the closed-loop eigenvalue i
maximising MAC(φ_j, v_i,bridge) · P_i, where P_i = Σ_{k ∈ bridge} |w_ki v_ki| is the
bridge states' participation in eigenvalue i (left/right eigenvectors, so independent
of state scaling). A filter or delay-line pole near a mode's frequency has a
bridge-like eigenvector but little bridge participation. Nearest-frequency matching
confuses the two; this does not. Assignment is one-to-one (Hungarian).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

from ribbonopt.control.plant import SampledPlant
from ribbonopt.control.structure import ControllerParams, controller_ss

__all__ = ["ClosedLoop", "closed_loop", "ModeDamping", "track_modes", "z_to_s", "damping_of"]


def z_to_s(z, Ts):
    """s = ln(z)/Ts; poles at z = 0 (pure delay-line states) map to a very fast real pole."""
    z = np.asarray(z, complex)
    return np.log(np.where(np.abs(z) < 1e-300, 1e-300, z)) / Ts


def damping_of(s):
    return -s.real / np.abs(s)


@dataclass(frozen=True)
class ClosedLoop:
    A: np.ndarray
    n_plant: int  # plant states (bridge first, then force loops)
    n_bridge: int
    Ts: float


def closed_loop(plant: SampledPlant, params: ControllerParams, sensor_of_actuator: tuple[int, ...],
                n_taps: int | None = None) -> ClosedLoop:
    Ac, Bc, Cc, Dc = controller_ss(params, n_taps)
    n, na = plant.Ad.shape[0], plant.G0.shape[1]
    nc = Ac.shape[0]
    m = plant.m
    frac = plant.cont.delay_s / plant.Ts - m > 1e-12
    M = m + 1  # stored past inputs u_{k-1} … u_{k-M}
    S = np.zeros((na, plant.C.shape[0]))
    for a, s in enumerate(sensor_of_actuator):
        S[a, s] = 1.0
    Cy, Dy = S @ plant.C, S @ plant.D  # the controller's inputs
    N = n + nc + M * na
    ix, ic = slice(0, n), slice(n, n + nc)

    def iu(j):  # past input u_{k-j}, j = 1 … M
        return slice(n + nc + (j - 1) * na, n + nc + j * na)

    # u_k as rows over the full state: u = Kx x + Kc xc + (Dc Dy) u_d
    K = np.zeros((na, N))
    K[:, ix] = Dc @ Cy
    K[:, ic] = Cc
    j_d = (m + 1) if frac else m  # which past input feeds the output's D term (0 = current)
    if j_d == 0:  # algebraic loop through D: solve it
        K = np.linalg.solve(np.eye(na) - Dc @ Dy, K)
    else:
        K[:, iu(j_d)] += Dc @ Dy

    def row_u(j):  # rows giving u_{k-j}
        if j == 0:
            return K
        R = np.zeros((na, N))
        R[:, iu(j)] = np.eye(na)
        return R

    Y = np.zeros((Cy.shape[0], N))
    Y[:, ix] = Cy
    Y += Dy @ row_u(j_d)
    A = np.zeros((N, N))
    A[ix] = plant.Ad @ np.eye(N)[ix] + plant.G0 @ row_u(m) + plant.G1 @ row_u(m + 1)
    A[ic] = Ac @ np.eye(N)[ic] + Bc @ Y
    A[iu(1)] = K
    for j in range(2, M + 1):
        A[iu(j)] = row_u(j - 1)
    return ClosedLoop(A, n, plant.cont.n_bridge, plant.Ts)


@dataclass(frozen=True)
class ModeDamping:
    s: np.ndarray  # continuous-equivalent pole of each structural mode (tracked)
    zeta: np.ndarray
    frequency_hz: np.ndarray
    all_s: np.ndarray  # every closed-loop pole
    spectral_radius: float
    mac: np.ndarray
    participation: np.ndarray


def track_modes(cl: ClosedLoop, plant: SampledPlant) -> ModeDamping:
    lam, W, V = sla.eig(cl.A, left=True, right=True)
    nb = cl.n_bridge
    scale = np.sum(np.conj(W) * V, axis=0)
    ok = np.abs(scale) > 1e-12  # defective eigenvalues (the delay line's z = 0) have none
    P = np.where(ok, np.abs(np.conj(W[:nb]) * V[:nb] / np.where(ok, scale, 1.0)).sum(axis=0), 0.0)
    phi = plant.cont.modal_basis  # (nb, n_modes) continuous-time bridge eigenvectors
    vb = V[:nb]
    num = np.abs(phi.conj().T @ vb) ** 2
    den = np.outer(np.sum(np.abs(phi) ** 2, axis=0), np.sum(np.abs(vb) ** 2, axis=0))
    mac = num / np.maximum(den, 1e-300)
    upper = lam.imag > 0
    score = np.where(upper[None, :], mac * P[None, :], -1.0)
    rows, cols = linear_sum_assignment(-score)
    order = np.argsort(rows)
    cols = cols[order]
    s_all = z_to_s(lam, cl.Ts)
    s = s_all[cols]
    return ModeDamping(s=s, zeta=damping_of(s), frequency_hz=np.abs(s) / (2 * np.pi), all_s=s_all,
                       spectral_radius=float(np.max(np.abs(lam))), mac=mac[np.arange(len(cols)), cols],
                       participation=P[cols])
