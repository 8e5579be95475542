"""Pedestrians as point masses on the deck, reduced to per-plate mass moments."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ribbonopt.geometry.layout import ChainLayout

__all__ = ["pedestrian_moments", "no_pedestrians"]


def no_pedestrians(layout: ChainLayout) -> np.ndarray:
    return np.zeros(3 * layout.n_plates)


def pedestrian_moments(
    layout: ChainLayout, masses_kg: Sequence[float], positions_m: Sequence[float]
) -> np.ndarray:
    """Per-plate moments (Σm, Σmξ, Σmξ²) of point masses, flattened plate by plate.

    A point at fraction ξ of a rigid plate moves as (1-ξ) times the left joint plus ξ
    times the right joint, so these three moments carry its whole kinetic energy and
    weight. Returns shape (3 N,).
    """
    if len(masses_kg) != len(positions_m):
        raise ValueError(
            f"{len(masses_kg)} pedestrian masses but {len(positions_m)} positions"
        )
    out = np.zeros((layout.n_plates, 3))
    for m, s in zip(masses_kg, positions_m):
        pt = layout.locate(float(s))
        out[pt.plate] += m * np.array([1.0, pt.xi, pt.xi**2])
    return out.reshape(-1)
