"""Continuous-time check with the exact delay: the characteristic roots of
x'(t) = A0 x(t) + A1 x(t − τ) by Chebyshev spectral discretisation of the solution
operator's generator (Breda, Maset & Vermiglio). The rightmost roots converge
spectrally in the number of nodes; no Padé approximation is involved.
"""

from __future__ import annotations

import numpy as np

from ribbonopt.control.plant.sampled import ContinuousPlant
from ribbonopt.control.loop.structure import ControllerParams, filter_ss_continuous

__all__ = ["dde_roots", "dde_generator", "closed_loop_dde", "cheb"]


def cheb(N: int):
    """Chebyshev points x_j = cos(jπ/N) and the differentiation matrix (Trefethen)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.r_[2.0, np.ones(N - 1), 2.0] * (-1.0) ** np.arange(N + 1)
    X = np.tile(x, (N + 1, 1)).T
    dX = X - X.T
    D = np.outer(c, 1 / c) / (dX + np.eye(N + 1))
    D -= np.diag(D.sum(axis=1))
    return x, D


def dde_roots(A0: np.ndarray, A1: np.ndarray, tau: float, N: int = 30) -> np.ndarray:
    """Approximate characteristic roots of det(sI − A0 − A1 e^{-sτ}) = 0."""
    if tau <= 0:
        return np.linalg.eigvals(A0 + A1)
    return np.linalg.eigvals(dde_generator(A0, A1, tau, N))


def dde_generator(A0: np.ndarray, A1: np.ndarray, tau: float, N: int = 30) -> np.ndarray:
    """The (N + 1) n × (N + 1) n matrix whose eigenvalues :func:`dde_roots` returns (τ > 0)."""
    n = A0.shape[0]
    x, D = cheb(N)
    Dt = D * (2 / tau)  # nodes θ_j = τ (x_j − 1)/2 on [−τ, 0], θ_0 = 0
    G = np.kron(Dt, np.eye(n))
    G[:n, :] = 0.0
    G[:n, :n] = A0
    G[:n, N * n:] = A1  # x(−τ) is the last node
    return G


def closed_loop_dde(cont: ContinuousPlant, params: ControllerParams, sensor: int = 0):
    """(A0, A1, τ_total) of the continuous loop: plant, continuous filter H(s), gain, and
    the controller's delay in series with the force loop's delay θ."""
    Af, Bf, Cf, Df = filter_ss_continuous(params)
    n, nf = cont.A.shape[0], Af.shape[0]
    Cy = cont.C[sensor:sensor + 1]
    if np.any(cont.D):
        raise ValueError("continuous check needs a strictly proper plant (use the force-loop model)")
    k = -params.signs[0] * params.gains_Ns_per_m[0]
    A0 = np.zeros((n + nf, n + nf))
    A0[:n, :n] = cont.A
    A0[n:, :n] = Bf @ Cy
    A0[n:, n:] = Af
    A1 = np.zeros_like(A0)
    A1[:n, :n] = k * cont.B[:, :1] @ Df @ Cy
    A1[:n, n:] = k * cont.B[:, :1] @ Cf
    return A0, A1, params.delay_s + cont.delay_s
