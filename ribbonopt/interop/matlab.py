"""The same matrices as a MATLAB ``.mat`` file: one struct per system with A, B, C, D,
Ts and the signal names (``ss(s.A, s.B, s.C, s.D, s.Ts)`` rebuilds it in MATLAB)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ribbonopt.interop.matrices import Matrices

__all__ = ["mat_bytes", "write_mat"]


def mat_bytes(systems: dict[str, Matrices]) -> bytes:
    from scipy.io import savemat

    data = {}
    for key, m in systems.items():
        data[key] = {"A": m.A, "B": m.B, "C": m.C, "D": m.D, "Ts": float(m.dt),
                     "InputName": np.array(m.inputs, dtype=object), "OutputName": np.array(m.outputs, dtype=object),
                     "StateName": np.array(m.states, dtype=object), "Name": m.name}
    buf = io.BytesIO()
    savemat(buf, data, do_compression=True)
    return buf.getvalue()


def write_mat(path: str | Path, systems: dict[str, Matrices]) -> Path:
    from ribbonopt.io.atomic import write_bytes

    return write_bytes(path, mat_bytes(systems))
