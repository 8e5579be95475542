"""Synthetic free-decay records from the nonlinear model (a release from a small deflection).

The nonlinear plate chain (constant pre-tension, modal damping), released from a small
deflection that mixes the modes, recorded as vertical accelerations at deck positions.
The truth is the linear model's frequencies and damping ratios at the operating point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario

__all__ = ["SyntheticDecay", "synthetic_decay", "add_noise"]


@dataclass(frozen=True)
class SyntheticDecay:
    t_s: np.ndarray
    data: np.ndarray  # (n, channels) m/s², noise free
    channels: tuple[str, ...]
    true_hz: np.ndarray
    true_zeta: np.ndarray


def synthetic_decay(problem, positions_m=(3.26, 6.52, 9.78), duration_s: float = 60.0, amplitude_m: float = 1e-3,
                    weights=None) -> SyntheticDecay:
    from ribbonopt.simulate.plant import bridge_plant

    res = analyse_model(problem, PedestrianScenario("empty"))
    pl = bridge_plant(problem, res.chain, res.C, res.p, res.op.q, muscles=False)
    n = pl.n_dof
    shapes = res.modes.shapes
    w = np.asarray(weights if weights is not None else 1.0 / (1 + np.arange(n)), float)
    q0 = res.op.q + amplitude_m * shapes @ w[:n] / np.abs(shapes @ w[:n]).max()
    ns = int(round(duration_s / pl.sample_time_s))
    step = pl.step.mapaccum(ns)
    X = np.asarray(step(np.concatenate([q0, np.zeros(n)]), np.zeros((pl.n_muscles, ns)), np.zeros((n, ns)),
                        np.zeros((3 * (n + 1), ns))))
    X = np.hstack([np.concatenate([q0, np.zeros(n)])[:, None], X[:, :-1]])
    rows = res.chain.layout.interpolation_matrix(positions_m)
    A = np.asarray(_acceleration_function(res).map(ns)(X))  # the model's q̈ at every sample
    data = (rows @ A).T
    return SyntheticDecay(np.arange(ns) * pl.sample_time_s, data, tuple(f"acc_{x:g}m" for x in positions_m),
                          res.modes.frequencies_hz, res.damping_ratios)


def _acceleration_function(res):
    import casadi as ca

    ch = res.chain
    n = ch.n_dof
    x = ca.SX.sym("x", 2 * n)
    q, qd = x[:n], x[n:]
    pre = np.array([a.pretension_N for a in res.problem.actuators], float)
    m0 = np.zeros(3 * (n + 1))
    b = ch.rhs(q, qd, pre, res.p, m0) - ca.mtimes(ca.DM(res.C), qd)
    qdd = ca.solve(ch.mass_matrix.expand()(q, res.p, m0), b)
    return ca.Function("qdd", [x], [qdd])


def add_noise(data: np.ndarray, snr_db: float, rng) -> np.ndarray:
    """White noise at the given signal-to-noise ratio (rms of each channel over its record)."""
    s = np.std(data, axis=0) / 10 ** (snr_db / 20)
    return data + rng.standard_normal(data.shape) * s[None, :]
