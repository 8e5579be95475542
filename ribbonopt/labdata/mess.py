"""What a laboratory adds to a record: sensor noise, mains hum, DC steps, baseline
drift, clipping. Every addition is seeded and stated, so a test can say what the
toolbox must do with it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Mess", "add_mess"]


@dataclass(frozen=True)
class Mess:
    """How to spoil a clean record.

    snr_db : signal-to-noise ratio per channel (rms of the clean channel over the record
        against white sensor noise); None for no noise.
    hum_db : mains lines (50 Hz and 60 Hz with their third harmonics) this many dB above
        the noise rms; None for none.
    dc_steps : number of sudden offset jumps (a sensor's zero moving), each 3 × the
        noise rms, at random times and channels.
    drift_m_per_s2 : amplitude of a slow baseline wander (0.03–0.1 Hz).
    clip_fraction : clip every channel at this fraction of its peak (None: no clipping).
    """

    snr_db: float | None = 30.0
    hum_db: float | None = None
    dc_steps: int = 0
    drift_m_per_s2: float = 0.0
    clip_fraction: float | None = None
    seed: int = 0


def add_mess(t_s: np.ndarray, data: np.ndarray, mess: Mess) -> np.ndarray:
    rng = np.random.default_rng(mess.seed)
    y = np.array(data, float, copy=True)
    n, m = y.shape
    rms = np.std(data, axis=0)
    noise = rms / 10 ** (mess.snr_db / 20) if mess.snr_db is not None else 1e-3 * rms
    if mess.snr_db is not None:
        y += rng.standard_normal(y.shape) * noise[None, :]
    if mess.hum_db is not None:
        amp = math.sqrt(2) * noise * 10 ** (mess.hum_db / 20)
        for base in (50.0, 60.0):
            for h, rel in ((1, 1.0), (3, 0.3)):
                ph = rng.uniform(0, 2 * np.pi, m)
                y += rel * amp[None, :] * np.sin(2 * np.pi * base * h * t_s[:, None] + ph[None, :])
    for _ in range(mess.dc_steps):
        k, j = int(rng.integers(n // 10, n)), int(rng.integers(0, m))
        y[k:, j] += 3 * noise[j] * rng.choice([-1, 1]) * (1 + rng.uniform())
    if mess.drift_m_per_s2:
        for j in range(m):
            f = rng.uniform(0.03, 0.1)
            y[:, j] += mess.drift_m_per_s2 * np.sin(2 * np.pi * f * t_s + rng.uniform(0, 2 * np.pi))
    if mess.clip_fraction is not None:
        lim = mess.clip_fraction * np.max(np.abs(y), axis=0)
        y = np.clip(y, -lim[None, :], lim[None, :])
    return y
