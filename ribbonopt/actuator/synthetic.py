"""Seeded synthetic multi-pressure static maps from a known force map."""

from __future__ import annotations

import numpy as np

from ribbonopt.actuator.data import StaticMapData

__all__ = ["synthetic_static_map", "to_csv"]


def synthetic_static_map(force_map, *, seed: int, noise_N: float = 10.0,
                         pressures_bar=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0), n_contractions: int = 12,
                         min_force_N: float = 20.0) -> StaticMapData:
    """Points on the map plus Gaussian noise, where the true force exceeds ``min_force_N``."""
    rng = np.random.default_rng(seed)
    P, K, F = [], [], []
    for p in pressures_bar:
        k_max = force_map.max_contraction_pct(p)
        for k in np.linspace(0.0, 0.95 * k_max, n_contractions):
            f = float(force_map.smooth_force(p, k))
            if f > min_force_N:
                P.append(p)
                K.append(k)
                F.append(f)
    F = np.array(F) + noise_N * rng.standard_normal(len(F))
    # keep each pressure's curve monotone and non-negative, as a measured static map is
    P, K = np.array(P), np.array(K)
    for p in np.unique(P):
        sel = np.nonzero(P == p)[0]
        F[sel] = np.minimum.accumulate(np.maximum(F[sel], 0.0))
    return StaticMapData(P, K, F, source=f"synthetic, seed {seed}, noise {noise_N:g} N")


def to_csv(data: StaticMapData) -> str:
    lines = [f"# {data.source}", "pressure_bar,contraction_pct,force_N"]
    lines += [f"{p:.6g},{k:.6f},{f:.6f}" for p, k, f in zip(data.p_bar, data.kappa_pct, data.force_N)]
    return "\n".join(lines) + "\n"
