"""Plain state-space matrices of the bridge, the sampled plant (input delay as states),
the runtime controller (delay line as states) and the loops, with signal names.

python-control has no time delays; here every delay is exact and realised by states,
so the matrices are what the tuner and the exported C code see.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Matrices", "bridge_matrices", "sampled_plant_matrices", "controller_matrices"]


@dataclass(frozen=True)
class Matrices:
    """x' = A x + B u (``dt`` = 0) or x[k+1] = A x[k] + B u[k] (``dt`` > 0, s); y = C x + D u."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    name: str


def bridge_matrices(model) -> Matrices:
    """The linearised bridge of a :class:`~ribbonopt.model.analysis.ModelResult`:
    inputs the pairs' tension changes (N), outputs the sensors (SI units)."""
    ss = model.state_space
    n = ss.A.shape[0] // 2
    pr = model.problem
    return Matrices(ss.A, ss.B, ss.C, ss.D, 0.0, tuple(f"dF_{a.name}" for a in pr.actuators),
                    tuple(s.name for s in pr.sensors), tuple([f"q{i}" for i in range(n)] + [f"qdot{i}" for i in range(n)]),
                    f"bridge ({model.scenario.name})")


def sampled_plant_matrices(plant, inputs, outputs, name: str = "plant") -> Matrices:
    """A :class:`~ribbonopt.control.plant.sampled.SampledPlant` (bridge + force loops, exact ZOH with
    the force loop's delay θ = (m + f) Ts) as one discrete state space; the delayed inputs
    u[k−1] … u[k−m−1] are states."""
    n, na = plant.Ad.shape[0], plant.G0.shape[1]
    m = plant.m
    M = m + 1
    N = n + M * na
    A = np.zeros((N, N))
    B = np.zeros((N, na))

    def past(j):  # columns of u[k−j] in the state, j = 1 … M
        return slice(n + (j - 1) * na, n + j * na)

    A[:n, :n] = plant.Ad
    if m == 0:
        B[:n] = plant.G0
    else:
        A[:n, past(m)] += plant.G0
    A[:n, past(m + 1)] += plant.G1
    B[past(1)] = np.eye(na)
    for j in range(2, M + 1):
        A[past(j), past(j - 1)] = np.eye(na)
    C = np.zeros((plant.C.shape[0], N))
    C[:, :n] = plant.C
    D = np.zeros((plant.C.shape[0], na))
    if m == 0:
        D = plant.D.copy()
    else:
        C[:, past(m)] += plant.D
    states = tuple([f"x{i}" for i in range(n)] + [f"u{a}[k-{j}]" for j in range(1, M + 1) for a in range(na)])
    return Matrices(A, B, C, D, plant.Ts, tuple(inputs), tuple(outputs), states, name)


def controller_matrices(cfg, sensor_names, pair_names) -> Matrices:
    """The runtime controller of a :class:`~ribbonopt.codegen.config.RuntimeConfig`
    (filter, delay line, gain matrix, exactly as exported): inputs the sensors'
    accelerations (m/s²), outputs the pairs' force changes δF = −K v̂ (N)."""
    from ribbonopt.codegen.runtime_loop import runtime_controller_ss

    A, B, C, D = runtime_controller_ss(cfg)
    return Matrices(A, B, C, D, cfg.sample_time_s, tuple(sensor_names), tuple(f"dF_{p}" for p in pair_names),
                    tuple(f"c{i}" for i in range(A.shape[0])), "controller")
