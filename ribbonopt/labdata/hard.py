"""The records real footbridges give and simple analyses get wrong, with their truth.

Each case is a row of the accuracy table in docs/identify.md
(``python -m ribbonopt.labdata.accuracy --hard`` regenerates it):

* ``short_hammer`` — 9 s at 6.4 kHz, three accelerometers, three impacts 2.8 s apart; a
  first mode near 12 Hz with ζ drawn from 1.3–2.5 % whose frequency softens by 2.5 % at
  the impacts' amplitude, channel 3 near its node (shape 0.03), DC offsets of about
  0.3 m/s² and two DC steps, and the last decay reaching the noise before the record ends.
* ``shaker`` — 10 min at 1024 Hz: a shaker's broadband random drive with the harmonics of
  its motor (1.6 Hz and five multiples) until one second before the end, then the free
  decay of that last second. A random drive is, for SSI-cov, an ambient excitation: its
  damping scatters as an ambient record's, about 1/√(2πζfT) (4.5 % for the first mode in
  ten minutes; measured 4.3 % rms over 6 seeds × 3 SNR), so the table allows 20 %; 50 %
  for shorter versions (±25 % over seeds at four minutes).
* ``ambient_one_channel`` — 10 min at 512 Hz from one accelerometer; the strongest mode is
  at 33 Hz; the excitation's level varies as traffic does (by about 2× over a minute),
  and three sensor glitches (single-sample spikes) stand out of it.
* ``strain_monitoring`` — 12 min at 100 Hz from two strain gauges (µm/m) of a monitored
  bridge, with the slow thermal drift strain channels carry; a strain mode is a mode.

The truth of a drifting mode is a range: its frequency at zero amplitude and at the
impacts' amplitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ribbonopt.identify.records import Record, clean_record
from ribbonopt.labdata.mess import Mess, add_mess
from ribbonopt.labdata.modal import ModalSystem, forced_response, hammer_record

__all__ = ["HardCase", "HARD_CASES", "hard_case", "short_hammer", "shaker", "ambient_one_channel", "strain_monitoring"]


@dataclass(frozen=True)
class HardCase:
    """A record and what a correct analysis finds in it.

    truth_range_hz : per mode, (lowest, highest) frequency over the record's amplitudes
        (equal for a linear mode); free_from_s : decay estimates may only come from after
        this time (the end of the sustained excitation; 0 when the record has none);
        zeta_tolerance : the relative damping error the table allows (statistical for the
        ambient records: their damping scatters by about 1/√(2πζfT)).
    """

    name: str
    kind: str
    record: Record
    truth_hz: tuple[float, ...]
    truth_zeta: tuple[float, ...]
    truth_range_hz: tuple[tuple[float, float], ...]
    free_from_s: float
    zeta_tolerance: float
    band_hz: tuple[float, float] = (0.5, 40.0)


def short_hammer(snr_db: float, seed: int) -> HardCase:
    rng = np.random.default_rng(10_000 + seed)
    z1 = float(rng.uniform(0.013, 0.025))
    f = np.array([12.1, 19.6, 33.0])
    z = np.array([z1, 0.009, 0.011])
    shapes = np.array([[1.0, 0.7, 0.5], [0.6, -0.9, 1.0], [0.03, 0.8, -0.7]])
    drift = -0.025
    s = ModalSystem(f, z, shapes, shapes, ("acc_1", "acc_2", "acc_3"), np.array([drift, 0.0, 0.0]))
    h = hammer_record(s, fs=6400.0, duration_s=9.0, impacts_s=(0.6, 3.4, 6.2), force_N=400.0)
    y = add_mess(h.t_s, h.data, Mess(snr_db=snr_db, dc_steps=2, seed=seed))
    y += rng.uniform(-0.4, 0.4, 3)[None, :]  # the sensors' zero offsets
    rec = clean_record(f"short hammer {snr_db:g} dB #{seed}", h.t_s, y, list(h.channels), ["m/s^2"] * 3)
    rng_hz = ((f[0] * (1 + drift), f[0]), (f[1], f[1]), (f[2], f[2]))
    return HardCase("short hammer (9 s, 6.4 kHz, 3 ch, drift, node)", "hammer", rec, tuple(f), tuple(z), rng_hz, 0.0,
                    0.20)


def _shaker_force(t: np.ndarray, fs: float, on_s: float, off_s: float, rng) -> np.ndarray:
    """A shaker's force between on_s and off_s: a broadband random drive and the harmonics of
    its motor's 1.6 Hz imbalance (1/h² amplitudes, to 9.6 Hz: clear of the modes)."""
    harm = sum(np.sin(2 * np.pi * 1.6 * h * t + rng.uniform(0, 2 * np.pi)) / h**2 for h in range(1, 7))
    g = np.where((t >= on_s) & (t < off_s), 1.0, 0.0)
    ramp = int(0.02 * fs)  # the drive stops in 20 ms, not in one sample
    g = np.convolve(g, np.ones(ramp) / ramp, mode="same")
    return (g * (60.0 * harm + 100.0 * rng.standard_normal(t.size)))[:, None]


def shaker(snr_db: float, seed: int, *, duration_s: float = 600.0) -> HardCase:
    rng = np.random.default_rng(20_000 + seed)
    fs, T = 1024.0, duration_s
    f = np.array([11.7, 20.3, 34.5])
    z = np.array([0.011, 0.010, 0.014])
    shapes = np.array([[1.0, 0.8, 0.6], [0.7, -0.6, 1.0], [0.4, -1.0, -0.5]])
    s = ModalSystem(f, z, shapes, np.array([[0.9, 0.7, 0.8]]), ("acc_1", "acc_2", "acc_3"))
    t = np.arange(int(T * fs)) / fs
    off = T - 1.0
    y = forced_response(s, _shaker_force(t, fs, 0.5, off, rng), fs)
    y = add_mess(t, y, Mess(snr_db=snr_db, seed=seed))
    rec = clean_record(f"shaker {snr_db:g} dB #{seed}", t, y, list(s.channels), ["m/s^2"] * 3)
    return HardCase(f"shaker ({T / 60:.3g} min, harmonics), free decay in the last 1 s", "forced", rec, tuple(f),
                    tuple(z), tuple((x, x) for x in f), off, 0.20 if T >= 600 else 0.5)


def ambient_one_channel(snr_db: float, seed: int, *, duration_s: float = 600.0) -> HardCase:
    rng = np.random.default_rng(30_000 + seed)
    fs = 512.0
    f = np.array([12.4, 21.0, 33.0])
    z = np.array([0.015, 0.012, 0.009])
    s = ModalSystem(f, z, np.array([[0.5, 0.6, 1.0]]), np.array([[0.5, 0.6, 1.4]]), ("acc",))
    n = int(duration_s * fs)
    t = np.arange(n) / fs
    settle = int(5 / (2 * math.pi * 12.4 * 0.015) * fs)
    level = np.exp(0.35 * np.sin(2 * np.pi * t / 60.0 + rng.uniform(0, 2 * np.pi)))  # traffic, about 2x over a minute
    F = rng.standard_normal(n + settle)
    F[settle:] *= level
    y = forced_response(s, F[:, None], fs)[settle:]
    y = add_mess(t, y, Mess(snr_db=snr_db, seed=seed))
    for k in rng.integers(n // 10, n - n // 10, 3):
        y[k, 0] += 20 * np.std(y[:, 0]) * rng.choice([-1, 1])  # a glitch of the sensor's converter
    rec = clean_record(f"one-channel ambient {snr_db:g} dB #{seed}", t, y, ["acc"], ["m/s^2"])
    tol = 0.30 if duration_s <= 900 else 0.20
    return HardCase("one-channel ambient (10 min), strongest mode 33 Hz", "ambient", rec, tuple(f), tuple(z),
                    tuple((x, x) for x in f), 0.0, tol)


def strain_monitoring(snr_db: float, seed: int) -> HardCase:
    rng = np.random.default_rng(40_000 + seed)
    fs, T = 100.0, 720.0
    f = np.array([2.1, 4.7, 10.8])
    z = np.array([0.012, 0.009, 0.015])
    # strain per unit modal displacement: curvature, so the higher modes strain more
    shapes = np.array([[1.0, -0.8, 1.0], [0.6, 1.0, -0.9]])
    s = ModalSystem(f, z, shapes, np.array([[1.0, 0.7, 0.5], [0.6, -0.8, 0.7]]), ("strain_1", "strain_2"))
    n = int(T * fs)
    t = np.arange(n) / fs
    settle = int(5 / (2 * math.pi * 2.1 * 0.012) * fs)
    F = rng.standard_normal((n + settle, 2))
    y = forced_response(s, F, fs)[settle:]
    y *= 5.0 / np.std(y)  # a few µm/m of dynamic strain
    y = add_mess(t, y, Mess(snr_db=snr_db, seed=seed))
    # the thermal drift of a strain gauge: tens of µm/m over the hours, a slow ramp over twelve minutes
    y += (30.0 * t / T)[:, None] * np.array([1.0, 0.7])[None, :]
    rec = clean_record(f"strain monitoring {snr_db:g} dB #{seed}", t, y, list(s.channels), ["m/s^2"] * 2)
    rec = replace(rec, units_in=("µm/m", "µm/m"))  # the numbers are strain; the analysis does not care
    return HardCase("strain gauges (12 min, 100 Hz, 2 ch)", "ambient", rec, tuple(f), tuple(z),
                    tuple((x, x) for x in f), 0.0, 0.30, (0.5, 20.0))


HARD_CASES = {"short_hammer": short_hammer, "shaker": shaker, "ambient_one_channel": ambient_one_channel,
              "strain_monitoring": strain_monitoring}


def hard_case(name: str, snr_db: float, seed: int) -> HardCase:
    if name not in HARD_CASES:
        raise ValueError(f"hard case {name!r}; one of {', '.join(HARD_CASES)}")
    return HARD_CASES[name](snr_db, seed)
