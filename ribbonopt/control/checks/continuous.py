"""Discrete design against the continuous loop with the exact delay (as Ts → 0)."""

from __future__ import annotations

import numpy as np

from ribbonopt.control.loop.continuous import closed_loop_dde, dde_roots
from ribbonopt.control.plant.sampled import ContinuousPlant
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.threads import thread_map

__all__ = ["continuous_mode1"]


def continuous_mode1(cont: ContinuousPlant, params: ControllerParams, nodes: int = 40, sensor: int = 0) -> dict:
    """Damping of the closed-loop root nearest the open-loop mode 1 (continuous, exact
    delay), with the discrete design's value beside it."""
    A0, A1, tau = closed_loop_dde(cont, params, sensor)
    s1 = cont.open_loop_poles[0]

    def roots(frac):
        g = params if frac is None else params.with_(gains_Ns_per_m=(params.gains_Ns_per_m[0] * frac,))
        A0f, A1f, _ = closed_loop_dde(cont, g, sensor)
        return dde_roots(A0f, A1f, tau, nodes)

    # eleven eigenvalue problems of order (nodes + 1) × states, independent of each other:
    # on every core (LAPACK releases the GIL), the same roots as one after the other
    r, *steps = thread_map(roots, [None, *np.linspace(0.1, 1.0, 10)])
    # continuation in the gain keeps the identification unambiguous: follow mode 1
    s = s1
    for rr in steps:
        s = rr[np.argmin(np.abs(rr - s))]
    return {"zeta1_continuous": float(-s.real / abs(s)), "frequency1_hz": float(abs(s) / (2 * np.pi)),
            "rightmost_real_part": float(np.max(r.real)), "nodes": nodes, "total_delay_s": tau}
