"""The sampled plant of one pedestrian scenario: bridge + force loop, exact ZOH.

Input: change of each pair's tension command δF_ref (N). The reduced force loop
(1 + a s)/(1 + b s + c s²) · e^{-sθ} of :mod:`ribbonopt.actuator.force_control` sits in
front of the bridge. Its delay θ is treated exactly by the modified z-transform
(split ZOH integral), the rest by the matrix exponential. Output: the sensors (sampled).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.plant.actuation import ACTUATION
from ribbonopt.model.analysis import ModelResult

__all__ = ["ContinuousPlant", "SampledPlant", "continuous_plant", "sample_plant"]


@dataclass(frozen=True)
class ContinuousPlant:
    """x' = A x + B u(t − θ), y = C x (+ D u(t − θ)); states: bridge then force loops."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    delay_s: float
    n_bridge: int  # leading states that belong to the bridge
    modal_basis: np.ndarray  # bridge eigenvectors (2n × 2n, complex), for mode tracking
    open_loop_poles: np.ndarray  # continuous, the structural modes (upper half plane), sorted
    mode_types: tuple[str, ...]


def continuous_plant(res: ModelResult, loop: LoopModel | None) -> ContinuousPlant:
    """The bridge of ``res`` with its actuators' loops in front of every pair
    (:data:`~ribbonopt.control.plant.actuation.ACTUATION`, by the problem's actuator kind;
    states: bridge, then the loops) and the loop's delay as input delay; ``loop`` None: the
    bare bridge, point forces or tensions in, no delay. The structural poles are the
    bridge's, sorted by frequency."""
    ss = res.state_space
    Ab = ss.A
    nb = Ab.shape[0]
    if loop is None:
        A, B, C, D, delay = Ab, ss.B, ss.C, ss.D, 0.0
    else:
        A, B, C, D = ACTUATION[res.problem.actuator_kind](res, loop)
        delay = loop.delay_s
    lam, V = np.linalg.eig(Ab)
    up = np.nonzero(lam.imag > 0)[0]
    order = up[np.argsort(np.abs(lam[up]))]
    return ContinuousPlant(A, B, C, D, delay, nb, V[:, order], lam[order], res.modes.types)


@dataclass(frozen=True)
class SampledPlant:
    """x_{k+1} = Ad x_k + G0 u_{k-m} + G1 u_{k-m-1}; y_k = C x_k + D u_{k-m}."""

    Ad: np.ndarray
    G0: np.ndarray
    G1: np.ndarray
    C: np.ndarray
    D: np.ndarray
    m: int
    Ts: float
    cont: ContinuousPlant


def _zoh_integral(A, B, t):
    """(e^{At}, ∫₀ᵗ e^{Aσ} dσ B) by one augmented exponential."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * t, B * t
    E = sla.expm(M)
    return E[:n, :n], E[:n, n:]


def sample_plant(cont: ContinuousPlant, Ts: float) -> SampledPlant:
    """Exact sampling with the input delay θ = (m + f) Ts (modified z-transform)."""
    m = int(np.floor(cont.delay_s / Ts + 1e-12))
    f = cont.delay_s / Ts - m
    Ad, _ = _zoh_integral(cont.A, cont.B, Ts)
    E1, Gam_a = _zoh_integral(cont.A, cont.B, (1 - f) * Ts)  # newest input acts for (1-f) Ts
    _, Gam_b = _zoh_integral(cont.A, cont.B, f * Ts)
    G0 = Gam_a
    G1 = E1 @ Gam_b
    return SampledPlant(Ad, G0, G1, cont.C, cont.D, m, Ts, cont)
