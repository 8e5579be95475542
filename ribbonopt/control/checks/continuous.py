"""Discrete design against the continuous loop with the exact delay (as Ts → 0)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ribbonopt.control.loop.continuous import closed_loop_dde, dde_generator, dde_roots
from ribbonopt.control.plant.sampled import ContinuousPlant
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.threads import Background

__all__ = ["continuous_mode1", "nearest_dde_root"]

#: eigenvalues the shift-and-invert step asks ARPACK for around the previous root
NEAREST_K = 3


def nearest_dde_root(A0: np.ndarray, A1: np.ndarray, tau: float, nodes: int, s: complex) -> complex:
    """The root of :func:`dde_roots` (A0, A1, τ, nodes) nearest ``s``, by shift and invert
    (a sparse LU of the generator less s I; ARPACK finds the largest 1/(λ − s)); the full
    spectrum's nearest root if ARPACK does not converge. Where the full eigenvalue problem
    of order (nodes + 1) n costs about 0.4 s, this costs about 40 ms."""
    G = sps.csc_matrix(dde_generator(A0, A1, tau, nodes))
    try:
        lu = spla.splu((G - s * sps.identity(G.shape[0], dtype=complex, format="csc")).tocsc())
        op = spla.LinearOperator(G.shape, matvec=lu.solve, dtype=complex)
        mu = spla.eigs(op, k=NEAREST_K, which="LM", return_eigenvectors=False, tol=1e-14)
        lam = s + 1 / mu
    except (RuntimeError, spla.ArpackError, spla.ArpackNoConvergence):  # singular at s, or no convergence
        lam = dde_roots(A0, A1, tau, nodes)
    return complex(lam[np.argmin(np.abs(lam - s))])


def continuous_mode1(cont: ContinuousPlant, params: ControllerParams, nodes: int = 40, sensor: int = 0) -> dict:
    """Damping of the closed-loop root nearest the open-loop mode 1 (continuous, exact
    delay), with the discrete design's value beside it."""
    A0, A1, tau = closed_loop_dde(cont, params, sensor)
    # the whole spectrum once, for the rightmost root and the last step of the continuation,
    # on a thread beside the continuation (LAPACK releases the GIL)
    whole = Background(dde_roots, A0, A1, tau, nodes)
    # continuation in the gain keeps the identification unambiguous: follow mode 1 from
    # the open loop, each step needing only the root nearest the last one
    s = cont.open_loop_poles[0]
    for frac in np.linspace(0.1, 1.0, 10)[:-1]:
        A0f, A1f, _ = closed_loop_dde(cont, params.with_(gains_Ns_per_m=(params.gains_Ns_per_m[0] * frac,)), sensor)
        s = nearest_dde_root(A0f, A1f, tau, nodes, s)
    r = whole.result()
    s = r[np.argmin(np.abs(r - s))]  # the full gain: the design's own loop, from the whole spectrum
    return {"zeta1_continuous": float(-s.real / abs(s)), "frequency1_hz": float(abs(s) / (2 * np.pi)),
            "rightmost_real_part": float(np.max(r.real)), "nodes": nodes, "total_delay_s": tau}
