"""A simulation's time series as the bytes of ``timeseries.npz`` (compressed)."""

from __future__ import annotations

import io

import numpy as np

__all__ = ["npz_bytes"]


def npz_bytes(series: dict) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **series)
    return buf.getvalue()
