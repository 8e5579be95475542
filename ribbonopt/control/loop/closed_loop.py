"""The exact discrete-time closed loop, its eigenvalues, and mode tracking by eigenvector.

Mode tracking follows each structural mode along the gain path g = 0 → design. At
g = 0 the loop is open: a structural eigenvalue's eigenvector is the open-loop bridge
mode (MAC = 1). From one gain step to the next, each tracked mode takes the
eigenvalue whose full-state eigenvector has the largest MAC with its previous one
(one-to-one, Hungarian). A filter or delay-line pole near a mode's frequency has an
unrelated eigenvector, so it cannot take the mode's place. The MAC uses the plant's
states (bridge and force loop): in the delay line every eigenvector has the same
z^-j pattern. Nearest-frequency matching
would confuse them (see the tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ribbonopt.control.plant.sampled import SampledPlant
from ribbonopt.control.loop.structure import ControllerParams, controller_ss

__all__ = ["ClosedLoop", "closed_loop", "close_loop", "ModeDamping", "track_modes", "z_to_s", "damping_of"]


def z_to_s(z, Ts):
    """s = ln(z)/Ts; poles at z = 0 (pure delay-line states) map to a very fast real pole."""
    z = np.asarray(z, complex)
    return np.log(np.where(np.abs(z) < 1e-300, 1e-300, z)) / Ts


def damping_of(s):
    """Damping ratio ζ = −Re s / |s| of continuous poles ``s`` (any shape); negative when unstable."""
    return -s.real / np.abs(s)


@dataclass(frozen=True)
class ClosedLoop:
    """The exact sampled closed loop x_{k+1} = A x_k. The state is the plant's (``n_bridge``
    bridge states, then the force loops: ``n_plant`` in all), the controller's, then the
    stored past inputs, so the eigenvalues of A are every pole of the loop."""

    A: np.ndarray
    n_plant: int  # plant states (bridge first, then force loops)
    n_bridge: int
    Ts: float


def closed_loop(plant: SampledPlant, params: ControllerParams, sensor_of_actuator: tuple[int, ...],
                n_taps: int | None = None) -> ClosedLoop:
    """The loop of one controller per actuator, each reading its own sensor."""
    S = np.zeros((plant.G0.shape[1], plant.C.shape[0]))
    for a, s in enumerate(sensor_of_actuator):
        S[a, s] = 1.0
    return close_loop(plant, controller_ss(params, n_taps), S)


def close_loop(plant: SampledPlant, controller, S: np.ndarray) -> ClosedLoop:
    """The plant closed by a discrete controller ``(Ac, Bc, Cc, Dc)`` whose inputs are
    ``S @ y`` (the selected sensor readings) and whose outputs are the pairs' δF_ref."""
    Ac, Bc, Cc, Dc = controller
    n, na = plant.Ad.shape[0], plant.G0.shape[1]
    nc = Ac.shape[0]
    m = plant.m
    frac = plant.cont.delay_s / plant.Ts - m > 1e-12
    M = m + 1  # stored past inputs u_{k-1} … u_{k-M}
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
    """Every structural mode's closed-loop pole at the design gain, tracked by eigenvector
    (:func:`track_modes`): continuous-equivalent pole, ζ, frequency (Hz); every pole of the
    loop, its spectral radius, and per mode the weakest step-to-step MAC of the path."""

    s: np.ndarray  # continuous-equivalent pole of each structural mode (tracked)
    zeta: np.ndarray
    frequency_hz: np.ndarray
    all_s: np.ndarray  # every closed-loop pole at the design gain
    spectral_radius: float
    mac: np.ndarray  # smallest step-to-step MAC along the path, per mode


def _mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    num = np.abs(a.conj().T @ b) ** 2
    return num / np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))


def track_modes(plant: SampledPlant, params: ControllerParams, sensor_of_actuator: tuple[int, ...] = (0,),
                steps: int = 40, min_step_mac: float = 0.95) -> ModeDamping:
    """Structural poles of the exact closed loop at ``params``, tracked by eigenvector
    along the gain path (see the module docstring). A step whose matches fall below
    ``min_step_mac`` is halved, down to 1/4096 of the gain."""
    g = params.gains_Ns_per_m
    nb = plant.cont.n_bridge
    phi = plant.cont.modal_basis

    def eig_at(frac):
        cl = closed_loop(plant, params.with_(gains_Ns_per_m=tuple(x * frac for x in g)), sensor_of_actuator)
        lam, V = np.linalg.eig(cl.A)
        return cl, lam, V

    cl, lam, V = eig_at(0.0)
    with np.errstate(all="ignore"):  # the delay line's eigenvectors have no bridge part
        m = np.nan_to_num(_mac(phi, V[:nb]))
    m[:, lam.imag <= 0] = -1.0
    rows, cols = linear_sum_assignment(-m)
    cols = cols[np.argsort(rows)]
    prev_v, tracked = V[:, cols], lam[cols]
    min_mac = m[np.arange(len(cols)), cols]
    frac, h = 0.0, 1.0 / steps
    while frac < 1.0 - 1e-12:
        h = min(h, 1.0 - frac)
        cl, lam, V = eig_at(frac + h)
        # plant states only: the delay line's z^-j pattern says nothing about the mode
        with np.errstate(all="ignore"):
            m = np.nan_to_num(_mac(prev_v[: cl.n_plant], V[: cl.n_plant]))
        rows, cols = linear_sum_assignment(-m)
        cols = cols[np.argsort(rows)]
        step_mac = m[np.arange(len(cols)), cols]
        if step_mac.min() < min_step_mac and h > 1.0 / 4096:
            h /= 2
            continue
        frac += h
        prev_v, tracked = V[:, cols], lam[cols]
        min_mac = np.minimum(min_mac, step_mac)
        h = min(2 * h, 1.0 / steps)
    s_all = z_to_s(lam, cl.Ts)
    s = z_to_s(tracked, cl.Ts)
    return ModeDamping(s=s, zeta=damping_of(s), frequency_hz=np.abs(s) / (2 * np.pi), all_s=s_all,
                       spectral_radius=float(np.max(np.abs(lam))), mac=min_mac)
