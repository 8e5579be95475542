"""Linearisation at the operating point, modes, modal damping and a state-space model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla

from ribbonopt.model.chain import PlateChain
from ribbonopt.model.equilibrium import OperatingPoint

__all__ = [
    "mode_type",
    "LinearModel",
    "Modes",
    "StateSpace",
    "linearise",
    "modal_analysis",
    "damping_matrix",
    "state_space",
]


@dataclass(frozen=True)
class LinearModel:
    """``M δq̈ + C δq̇ + K δq = B δu`` about an operating point (damping added later).

    M (kg), K (N/m): shape (n, n); B: generalised force per newton of actuator tension,
    shape (n, n_actuators), = -∂l/∂q; sensor_rows: shape (n_sensors, n).
    """

    M: np.ndarray
    K: np.ndarray
    B: np.ndarray
    sensor_rows: np.ndarray
    midspan_row: np.ndarray
    mirror_rows: tuple[np.ndarray, np.ndarray]
    op: OperatingPoint


@dataclass(frozen=True)
class Modes:
    """Undamped modes, sorted by frequency.

    shapes: columns scaled to unit peak vertical deck displacement, largest entry
    positive, shape (n, n). modal_masses_kg = φᵀ M φ of those shapes.
    participation: φᵀ B, modal force per newton of actuator tension, shape (n, n_act).
    """

    omega_rad_s: np.ndarray
    shapes: np.ndarray
    modal_masses_kg: np.ndarray
    types: tuple[str, ...]
    participation: np.ndarray

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega_rad_s / (2 * np.pi)

    @property
    def mass_normalised(self) -> np.ndarray:
        return self.shapes / np.sqrt(self.modal_masses_kg)


def linearise(chain: PlateChain, op: OperatingPoint) -> LinearModel:
    st = chain.statics  # the closed-form static model: the same matrices as the symbolic ones, built in microseconds
    M = st.mass_matrix(op.q, op.p, op.m_ped)
    _, K = st.gradient_and_stiffness(op.q, op.u, op.p, op.m_ped)
    K = 0.5 * (K + K.T)
    B = -st.handrail_jacobian(op.q).reshape(chain.n_actuators, chain.n_dof).T
    return LinearModel(
        M=0.5 * (M + M.T),
        K=K,
        B=B,
        sensor_rows=chain.sensor_rows,
        midspan_row=chain.midspan_row,
        mirror_rows=chain.layout.mirror_rows(),
        op=op,
    )


def mode_type(fwd: np.ndarray, back: np.ndarray, phi: np.ndarray) -> str:
    a, b = fwd @ phi, back @ phi
    return "symmetric" if float(a @ b) >= 0 else "antisymmetric"


def modal_analysis(lin: LinearModel) -> Modes:
    w2, V = sla.eigh(lin.K, lin.M)
    if np.any(w2 <= 0):
        raise ValueError("the linearised chain is not stable (non-positive eigenvalue of K)")
    fwd, back = lin.mirror_rows
    shapes = np.empty_like(V)
    for j in range(V.shape[1]):
        phi = V[:, j]
        # unit peak, positive: the first joint within 1e-9 of the largest |φ|, as an
        # antisymmetric mode has two mirrored peaks of one size, and argmax's pick between
        # them would follow the matrices' last bits (a sign flip from a 1e-13 change)
        mag = np.abs(phi)
        k = int(np.flatnonzero(mag >= (1.0 - 1e-9) * mag.max())[0])
        shapes[:, j] = phi / phi[k]
    mm = np.einsum("ij,ik,kj->j", shapes, lin.M, shapes)
    types = tuple(mode_type(fwd, back, shapes[:, j]) for j in range(V.shape[1]))
    return Modes(
        omega_rad_s=np.sqrt(w2),
        shapes=shapes,
        modal_masses_kg=mm,
        types=types,
        participation=shapes.T @ lin.B,
    )


def _ratios(zetas: tuple[float, ...] | np.ndarray, n: int) -> np.ndarray:
    z = np.asarray(zetas, float)
    if z.size == 0:
        return np.zeros(n)
    return np.concatenate([z[:n], np.full(max(0, n - z.size), z[-1])])


def damping_matrix(
    lin: LinearModel,
    modes: Modes,
    zetas: tuple[float, ...] | np.ndarray,
    model: Literal["modal", "rayleigh"] = "modal",
    rayleigh_modes: tuple[int, int] = (1, 3),
) -> np.ndarray:
    """Viscous damping matrix (N s/m).

    ``modal``: C = M Φ diag(2 ζ_i ω_i) Φᵀ M with mass-normalised Φ, i.e. the paper's
    C_i = 2 ζ_i M_i ω_i per mode (ζ beyond the list repeat the last value).
    ``rayleigh``: C = α M + β K matching ζ at the two given (1-based) modes.
    """
    n = lin.M.shape[0]
    z = _ratios(zetas, n)
    w = modes.omega_rad_s
    if model == "rayleigh":
        i, j = (m - 1 for m in rayleigh_modes)
        A = np.array([[1 / (2 * w[i]), w[i] / 2], [1 / (2 * w[j]), w[j] / 2]])
        alpha, beta = np.linalg.solve(A, [z[i], z[j]])
        return alpha * lin.M + beta * lin.K
    Phi = modes.mass_normalised
    MP = lin.M @ Phi
    return MP @ np.diag(2 * z * w) @ MP.T


@dataclass(frozen=True)
class StateSpace:
    """x' = A x + B u, y = C x + D u with x = [δq, δq̇]; names label inputs/outputs."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]


def state_space(
    lin: LinearModel,
    C_damp: np.ndarray,
    *,
    sensor_names: tuple[str, ...],
    sensor_kinds: tuple[str, ...],
    actuator_names: tuple[str, ...],
    force_rows: np.ndarray | None = None,
    force_names: tuple[str, ...] = (),
) -> StateSpace:
    """State-space model with actuator tensions (N) and optional vertical point forces
    (N, positive up, at deck positions given by ``force_rows``) as inputs."""
    n = lin.M.shape[0]
    Minv = np.linalg.inv(lin.M)
    Bq = lin.B if force_rows is None else np.hstack([lin.B, force_rows.T])
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ lin.K, -Minv @ C_damp]])
    B = np.vstack([np.zeros((n, Bq.shape[1])), Minv @ Bq])
    rows_C, rows_D = [], []
    for r, kind in zip(lin.sensor_rows, sensor_kinds):
        if kind == "displacement":
            rows_C.append(np.concatenate([r, np.zeros(n)]))
            rows_D.append(np.zeros(Bq.shape[1]))
        elif kind == "velocity":
            rows_C.append(np.concatenate([np.zeros(n), r]))
            rows_D.append(np.zeros(Bq.shape[1]))
        else:
            rows_C.append(r @ A[n:, :])
            rows_D.append(r @ B[n:, :])
    return StateSpace(
        A=A,
        B=B,
        C=np.array(rows_C).reshape(len(rows_C), 2 * n),
        D=np.array(rows_D).reshape(len(rows_D), Bq.shape[1]),
        state_names=tuple(f"dq{i+1}" for i in range(n)) + tuple(f"dqd{i+1}" for i in range(n)),
        input_names=tuple(f"tension_{a}_N" for a in actuator_names) + tuple(force_names),
        output_names=tuple(sensor_names),
    )
