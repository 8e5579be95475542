"""The linear part of the controller exactly as it will be written, as a state space.

Built from :class:`~ribbonopt.codegen.config.RuntimeConfig` alone (the filter
coefficients, delay taps and gain matrix that go into ``ribbonopt_ctrl.c``), not from the
tuner's parameters, so a defect between the design and the runtime numbers (a shifted
tap, a sign, a filter coefficient) changes the poles of this loop. Per sensor, in the
order the twin and the C code run them (steps 3–5 of :mod:`ribbonopt.codegen.twin`):

* the filter in direct form II transposed: y = b0 x + z0; z0' = b1 x − a1 y + z1;
  z1' = b2 x − a2 y + z2; z2' = b3 x − a3 y;
* the delay line v̂ = Σ_j w_j y_{k−n0−j}, j = 0 … 3;
* δF_pair = −K v̂ (pairs × sensors).

Offsets, rate and force limits and the force loop are outside: near the operating
point they are inactive or modelled by the sampled plant's force-loop model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ribbonopt.codegen.config import RuntimeConfig
from ribbonopt.control.loop.closed_loop import close_loop, damping_of, z_to_s
from ribbonopt.control.plant.sampled import SampledPlant

__all__ = ["runtime_controller_ss", "runtime_loop_poles", "RuntimeLoopPoles", "runtime_mode_damping"]


def runtime_controller_ss(cfg: RuntimeConfig):
    """(A, B, C, D): sensor accelerations (m/s²) in, pair force changes δF (N) out.

    Every sensor runs the same filter and delay line F, so −K F(y) = −U Σ F(Vᵀ y) with
    K = U Σ Vᵀ: only rank(K) channels are built (one for the single and the modal
    loop), which is exact and keeps the loop small. The delay line is as long as the
    taps reach (n0 + 3), not the ring's length: the unread part only adds poles at 0.
    """
    if cfg.mixed:
        return _mixed_controller_ss(cfg)
    S, P = cfg.n_sensors, cfg.n_pairs
    K = np.asarray(cfg.gain_Ns_per_m, float).reshape(P, S)
    U, sv, Vt = np.linalg.svd(K)
    r = int(np.sum(sv > 1e-12 * max(sv.max(initial=0.0), 1e-300)))
    if r == 0:  # no feedback: no channel
        return np.zeros((0, 0)), np.zeros((0, S)), np.zeros((P, 0)), np.zeros((P, S))
    parts = [_channel_ss(cfg.filter_b, cfg.filter_a, cfg.delay_n0, cfg.delay_weights, cfg.filter_sos)] * r
    mix_out = U[:, :r] * sv[:r]  # P × r
    Cv = sla.block_diag(*[p[2] for p in parts])  # delayed filter output per channel
    Dv = sla.block_diag(*[p[3] for p in parts])
    return (sla.block_diag(*[p[0] for p in parts]), sla.block_diag(*[p[1] for p in parts]) @ Vt[:r],
            -mix_out @ Cv, -mix_out @ Dv @ Vt[:r])


def _channel_ss(b, a, n0: int, w, sos=()):
    """One channel's filter (direct form II transposed, then its biquad sections ``sos``,
    each (b0, b1, b2, 1, a1, a2)) and delay line: (A, B, C, D), one in, one out."""
    b, a, w = np.asarray(b, float), np.asarray(a, float), np.asarray(w, float)
    Af = np.array([[-a[1], 1.0, 0.0], [-a[2], 0.0, 1.0], [-a[3], 0.0, 0.0]])
    Bf = np.array([b[1] - a[1] * b[0], b[2] - a[2] * b[0], b[3] - a[3] * b[0]])
    Cf, Df = np.array([1.0, 0.0, 0.0]), float(b[0])  # y = z0 + b0 x
    for q in sos:  # in series: the section reads y = Cf s + Df x
        qb, qa = np.asarray(q[:3], float), np.asarray(q[3:], float)
        nf = len(Af)
        Aq = np.array([[-qa[1], 1.0], [-qa[2], 0.0]])
        Bq = np.array([qb[1] - qa[1] * qb[0], qb[2] - qa[2] * qb[0]])
        Af = np.block([[Af, np.zeros((nf, 2))], [np.outer(Bq, Cf), Aq]])
        Bf = np.concatenate([Bf, Bq * Df])
        Cf, Df = np.concatenate([qb[0] * Cf, [1.0, 0.0]]), qb[0] * Df
    nf = len(Af)
    L = n0 + len(w) - 1
    n = nf + L
    A, B, C, D = np.zeros((n, n)), np.zeros((n, 1)), np.zeros((1, n)), np.zeros((1, 1))
    A[:nf, :nf] = Af
    B[:nf, 0] = Bf
    if L > 0:
        A[nf, :nf], B[nf, 0] = Cf, Df
        for i in range(1, L):
            A[nf + i, nf + i - 1] = 1.0
    for j, wj in enumerate(w):
        lag = n0 + j
        if lag == 0:
            C[0, :nf] += wj * Cf
            D[0, 0] += wj * Df
        else:
            C[0, nf + lag - 1] += wj
    return A, B, C, D


def _mixed_controller_ss(cfg: RuntimeConfig):
    """Channels that mix the sensors (several target modes): channel c reads
    channel_input[c] · a through its own filter and delay line; δF = −K v̂ (pairs × channels)."""
    parts = [_channel_ss(*cfg.channel(c), cfg.sections(c)) for c in range(cfg.n_channels)]
    W = np.asarray(cfg.channel_input, float)
    K = np.asarray(cfg.gain_Ns_per_m, float)
    A = sla.block_diag(*[p[0] for p in parts])
    B = sla.block_diag(*[p[1] for p in parts]) @ W
    C = -K @ sla.block_diag(*[p[2] for p in parts])
    D = -K @ sla.block_diag(*[p[3] for p in parts]) @ W
    return A, B, C, D


@dataclass(frozen=True)
class RuntimeLoopPoles:
    spectral_radius: float  # of the whole closed loop; < 1 is stable
    zeta1: float
    mode1_hz: float
    mode1_mac: float  # of the pole taken as mode 1 with the open-loop mode-1 shape


def runtime_loop_poles(plant: SampledPlant, cfg: RuntimeConfig) -> RuntimeLoopPoles:
    """Poles of one sampled plant closed by the runtime controller, and mode 1 among them.

    Mode 1 is the closed-loop pole whose eigenvector, over the bridge states, has the
    largest MAC with the open-loop mode-1 shape (one eigen-decomposition, no tracking:
    design gains of a few per cent of damping leave the shape nearly unchanged).
    """
    cl = close_loop(plant, runtime_controller_ss(cfg), np.eye(cfg.n_sensors))
    lam, V = np.linalg.eig(cl.A)
    nb = plant.cont.n_bridge
    phi = plant.cont.modal_basis[:, 0]
    Vb = V[:nb]
    with np.errstate(all="ignore"):  # delay-line eigenvectors have no bridge part
        mac = np.abs(phi.conj() @ Vb) ** 2 / (np.vdot(phi, phi).real * np.sum(np.abs(Vb) ** 2, axis=0))
    mac = np.nan_to_num(mac)
    mac[lam.imag <= 0] = -1.0
    i = int(np.argmax(mac))
    s = complex(z_to_s(lam[i], plant.Ts))
    return RuntimeLoopPoles(float(np.max(np.abs(lam))), float(damping_of(s)), abs(s) / (2 * np.pi), float(mac[i]))


def runtime_mode_damping(plant: SampledPlant, cfg: RuntimeConfig) -> tuple[np.ndarray, np.ndarray]:
    """(ζ, MAC) of every structural mode of the loop closed by the runtime controller.

    Each open-loop mode takes the closed-loop pole whose eigenvector (bridge states)
    has the largest MAC with its shape, one-to-one (Hungarian): the eigenvalue check of
    all modes at once, where :func:`runtime_loop_poles` looks at mode 1 only.
    """
    from scipy.optimize import linear_sum_assignment

    cl = close_loop(plant, runtime_controller_ss(cfg), np.eye(cfg.n_sensors))
    lam, V = np.linalg.eig(cl.A)
    nb = plant.cont.n_bridge
    Phi = plant.cont.modal_basis  # (nb, modes)
    Vb = V[:nb]
    with np.errstate(all="ignore"):
        mac = np.abs(Phi.conj().T @ Vb) ** 2 / np.outer(np.sum(np.abs(Phi) ** 2, axis=0), np.sum(np.abs(Vb) ** 2, axis=0))
    mac = np.nan_to_num(mac)
    mac[:, lam.imag <= 0] = -1.0
    rows, cols = linear_sum_assignment(-mac)
    cols = cols[np.argsort(rows)]
    s = z_to_s(lam[cols], plant.Ts)
    return damping_of(s), mac[np.arange(len(cols)), cols]
