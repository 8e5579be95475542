"""The multivariable design against the continuous loop with its exact delays (as Ts → 0):
one delay per channel (the channel's own plus the force loop's), so the characteristic
roots of x'(t) = A₀ x(t) + Σ_j A_j x(t − τ_j) by the Chebyshev spectral discretisation of
:mod:`ribbonopt.control.loop.continuous`, with each delayed state read off the collocation
polynomial at −τ_j (barycentric interpolation). No Padé approximation is involved.
"""

from __future__ import annotations

import numpy as np
import scipy.signal as sig

from ribbonopt.control.loop.continuous import cheb
from ribbonopt.control.multimode.structure import MultiModeController
from ribbonopt.control.plant.sampled import ContinuousPlant
from ribbonopt.control.loop.structure import filter_tf

__all__ = ["multi_dde", "multi_dde_roots", "continuous_check_multi"]


def multi_dde(cont: ContinuousPlant, ctrl: MultiModeController):
    """(A₀, [A_j], [τ_j]): the plant, every channel's continuous filter H_j(s) driven by
    its modal-filter row of the sensors, and its force δF = −σ_j g_j b_j v_j applied
    τ_j + θ later."""
    if np.any(cont.D):
        raise ValueError("the continuous check needs a strictly proper plant (the force-loop model)")
    n = cont.A.shape[0]
    parts = []
    for j in range(len(ctrl.channels)):
        num, den = filter_tf(ctrl.channel_params(j))
        parts.append(sig.tf2ss(num, den))
    sizes = [p[0].shape[0] for p in parts]
    N = n + sum(sizes)
    A0 = np.zeros((N, N))
    A0[:n, :n] = cont.A
    As, taus = [], []
    o = n
    W, B = ctrl.W, ctrl.B
    for j, ((Af, Bf, Cf, Df), nf) in enumerate(zip(parts, sizes)):
        c = ctrl.channels[j]
        y = W[j] @ cont.C  # the channel's input over the plant's states
        A0[o:o + nf, :n] = Bf @ y[None, :]
        A0[o:o + nf, o:o + nf] = Af
        Aj = np.zeros((N, N))
        k = -c.sign * c.gain_Ns_per_m
        force = cont.B @ B[:, j:j + 1] * k  # (n, 1)
        Aj[:n, :n] = force @ (Df @ y[None, :])
        Aj[:n, o:o + nf] = force @ Cf
        As.append(Aj)
        taus.append(c.delay_s + cont.delay_s)
        o += nf
    return A0, As, taus


def _barycentric_row(x_nodes: np.ndarray, x: float) -> np.ndarray:
    """Weights ℓ with p(x) = ℓ · p(x_nodes) for the polynomial through the Chebyshev nodes."""
    N = len(x_nodes) - 1
    w = (-1.0) ** np.arange(N + 1)
    w[0] *= 0.5
    w[-1] *= 0.5
    d = x - x_nodes
    hit = np.nonzero(np.abs(d) < 1e-14)[0]
    if hit.size:
        row = np.zeros(N + 1)
        row[hit[0]] = 1.0
        return row
    t = w / d
    return t / t.sum()


def multi_dde_roots(A0, As, taus, N: int = 40) -> np.ndarray:
    """Approximate characteristic roots of det(sI − A₀ − Σ A_j e^{−s τ_j}) = 0."""
    n = A0.shape[0]
    tau_max = max(taus) if taus else 0.0
    if tau_max <= 0:
        return np.linalg.eigvals(A0 + sum(As))
    x, D = cheb(N)  # θ = τ_max (x − 1)/2 on [−τ_max, 0]
    G = np.kron(D * (2 / tau_max), np.eye(n))
    G[:n, :] = 0.0
    G[:n, :n] = A0
    for Aj, tj in zip(As, taus):
        row = _barycentric_row(x, 1 - 2 * tj / tau_max)
        G[:n, :] += np.kron(row[None, :], Aj)
    return np.linalg.eigvals(G)


def continuous_check_multi(cont: ContinuousPlant, ctrl: MultiModeController, discrete_s: np.ndarray,
                           nodes: int = 40) -> dict:
    """ζ of the continuous root nearest each discrete design pole ``discrete_s`` (rad/s,
    one per target mode, on the scenario of ``cont``), and the rightmost real part."""
    A0, As, taus = multi_dde(cont, ctrl)
    r = multi_dde_roots(A0, As, taus, nodes)
    out = []
    for s in discrete_s:
        c = r[np.argmin(np.abs(r - s))]
        out.append({"zeta_continuous": float(-c.real / abs(c)), "zeta_discrete": float(-s.real / abs(s)),
                    "frequency_hz": float(abs(c) / (2 * np.pi)), "distance_rad_s": float(abs(c - s))})
    return {"modes": out, "rightmost_real_part": float(np.max(r.real)), "nodes": nodes,
            "total_delays_s": [float(t) for t in taus]}
