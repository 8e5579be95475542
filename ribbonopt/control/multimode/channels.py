"""Per target mode, a modal-filter row over the sensors and a force distribution over
the pairs, from the empty bridge's model (the multivariable form of
:func:`ribbonopt.control.loop.directions.modal_loop`).

The sensors see the S lowest modes through Φ (sensors × modes); w_j = row j of Φ⁻¹
gives w_j · φ_k = δ_jk, so channel j reads mode j and none of the other S − 1. Its
force distribution is b_j ∝ the pairs' participation in mode j (largest |b| = 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ModalChannels", "modal_channels"]


@dataclass(frozen=True)
class ModalChannels:
    """Per target mode (1-based), its modal-filter row over the sensors and its force distribution
    over the pairs (:func:`modal_channels`)."""

    modes: tuple[int, ...]  # 1-based
    modal_filter: tuple[tuple[float, ...], ...]  # per mode, over the sensors
    force_distribution: tuple[tuple[float, ...], ...]  # per mode, over the pairs


def modal_channels(model, modes) -> ModalChannels:
    """``model`` a :class:`~ribbonopt.model.analysis.ModelResult` of the empty bridge.
    Raises ValueError (with what is allowed) when the sensors cannot separate the modes
    or no pair reaches one of them."""
    modes = tuple(int(m) for m in modes)
    rows = np.asarray(model.linear.sensor_rows)
    S = rows.shape[0]
    bad = [m for m in modes if not 1 <= m <= S]
    if bad:
        raise ValueError(f"target mode(s) {bad}: {S} sensor(s) separate modes 1 … {S} only")
    Phi = rows @ model.modes.shapes[:, :S]
    if np.linalg.matrix_rank(Phi) < S:
        raise ValueError("the sensors cannot tell the lowest modes apart (singular modal matrix); move a sensor")
    Wall = np.linalg.inv(Phi)
    W, B = [], []
    for m in modes:
        gamma = np.asarray(model.modes.participation[m - 1], float)
        if np.max(np.abs(gamma)) == 0:
            raise ValueError(f"no actuator pair reaches mode {m}")
        W.append(tuple(float(x) for x in Wall[m - 1]))
        B.append(tuple(float(x) for x in gamma / np.max(np.abs(gamma))))
    return ModalChannels(modes, tuple(W), tuple(B))
