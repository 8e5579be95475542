"""Discrete design against the continuous loop with the exact delay (as Ts → 0)."""

from __future__ import annotations

import numpy as np

from ribbonopt.control.loop.continuous import closed_loop_dde, dde_roots
from ribbonopt.control.plant.sampled import ContinuousPlant
from ribbonopt.control.loop.structure import ControllerParams

__all__ = ["continuous_mode1"]


def continuous_mode1(cont: ContinuousPlant, params: ControllerParams, nodes: int = 40, sensor: int = 0) -> dict:
    """Damping of the closed-loop root nearest the open-loop mode 1 (continuous, exact
    delay), with the discrete design's value beside it."""
    A0, A1, tau = closed_loop_dde(cont, params, sensor)
    r = dde_roots(A0, A1, tau, nodes)
    s1 = cont.open_loop_poles[0]
    # continuation in the gain keeps the identification unambiguous: follow mode 1
    s = s1
    for frac in np.linspace(0.1, 1.0, 10):
        A0f, A1f, _ = closed_loop_dde(cont, params.with_(gains_Ns_per_m=(params.gains_Ns_per_m[0] * frac,)), sensor)
        rr = dde_roots(A0f, A1f, tau, nodes)
        s = rr[np.argmin(np.abs(rr - s))]
    return {"zeta1_continuous": float(-s.real / abs(s)), "frequency1_hz": float(abs(s) / (2 * np.pi)),
            "rightmost_real_part": float(np.max(r.real)), "nodes": nodes, "total_delay_s": tau}
