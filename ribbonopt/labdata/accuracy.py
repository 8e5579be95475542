"""Accuracy of the identification on records with a known truth, as the tables in
docs/identify.md show them: ``python -m ribbonopt.labdata.accuracy`` regenerates them.

Two systems: a small one whose modes are nowhere near the default bridge (11.9, 17 and
31 Hz, three channels: the kind of record a hammer test on another footbridge gives) and
the default bridge's model (seven modes, four channels). Hammer records: 12 s at 7.3 kHz,
two impacts, with mains hum, DC steps and baseline drift; ambient records: white-noise
excitation, 10 min at 200 Hz (small system) or 4 h at 50 Hz (the bridge: the damping of a
record of T seconds scatters by about 1/√(2πζfT), 6 % for its mode 1 in four hours).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ribbonopt.identify.records import clean_record
from ribbonopt.identify.survey import analyse_record
from ribbonopt.labdata.mess import Mess, add_mess
from ribbonopt.labdata.modal import ModalSystem, ambient_record, hammer_record

__all__ = ["small_system", "hammer_case", "ambient_case", "Accuracy", "accuracy", "main"]

SHAPES = np.array([[1.0, 0.6, 0.3], [0.7, -0.8, 0.9], [0.4, 0.5, -1.0]])


def small_system(drift=None) -> ModalSystem:
    """Three modes at 11.9, 17 and 31 Hz (ζ 1.46, 0.8, 1.2 %) seen by three channels."""
    return ModalSystem(np.array([11.9, 17.0, 31.0]), np.array([0.0146, 0.008, 0.012]), SHAPES, SHAPES,
                       ("acc1", "acc2", "acc3"), None if drift is None else np.asarray(drift, float))


def hammer_case(system: ModalSystem, snr_db: float, seed: int, *, impacts_s=(1.5, 6.5), clip=None):
    h = hammer_record(system, fs=7300.0, duration_s=12.0, impacts_s=impacts_s, force_N=500.0)
    y = add_mess(h.t_s, h.data, Mess(snr_db=snr_db, hum_db=6.0, dc_steps=2, drift_m_per_s2=0.3, clip_fraction=clip,
                                     seed=seed))
    return clean_record(f"hammer {snr_db:g} dB #{seed}", h.t_s, y, list(h.channels), ["m/s^2"] * len(h.channels))


def ambient_case(system: ModalSystem, snr_db: float, seed: int, *, fs=200.0, duration_s=600.0):
    a = ambient_record(system, fs=fs, duration_s=duration_s, seed=seed)
    y = add_mess(a.t_s, a.data, Mess(snr_db=snr_db, seed=seed + 1000))
    return clean_record(f"ambient {snr_db:g} dB #{seed}", a.t_s, y, list(a.channels), ["m/s^2"] * len(a.channels))


@dataclass(frozen=True)
class Accuracy:
    kind: str
    snr_db: float
    seeds: int
    max_f_error: float  # relative, over the found modes and seeds
    max_zeta_error: float
    found: int  # true modes found (within 1 %) and estimated, over seeds
    expected: int
    extra: int  # found modes that match no true mode


def accuracy(kind: str, system: ModalSystem, snr_db: float, seeds=range(3), band=(0.5, 40.0), **kw) -> Accuracy:
    fe, ze, found, extra = [], [], 0, 0
    for s in seeds:
        rec = (hammer_case if kind == "hammer" else ambient_case)(system, snr_db, s, **kw)
        an = analyse_record(rec, band_hz=band)
        used = set()
        for f, z in zip(system.frequencies_hz, system.damping_ratios):
            near = [m for m in an.modes if abs(m.frequency_hz / f - 1) < 0.01 and m.estimated]
            if near:
                m = min(near, key=lambda m: abs(m.frequency_hz - f))
                used.add(id(m))
                found += 1
                fe.append(abs(m.frequency_hz / f - 1))
                ze.append(abs(m.zeta / z - 1))
        extra += sum(1 for m in an.modes if id(m) not in used)
    n = len(list(seeds)) if not isinstance(seeds, range) else len(seeds)
    return Accuracy(kind, snr_db, n, max(fe, default=math.nan), max(ze, default=math.nan), found,
                    n * system.n_modes, extra)


def main() -> None:
    print("| record | SNR (dB) | seeds | max frequency error | max damping error | modes found | extra modes |")
    print("|---|---|---|---|---|---|---|")
    sysm = small_system()
    for kind in ("hammer", "ambient"):
        for snr in (40, 20, 10):
            a = accuracy(kind, sysm, snr)
            print(f"| {kind}, 11.9/17/31 Hz | {snr} | {a.seeds} | {100 * a.max_f_error:.3f} % | "
                  f"{100 * a.max_zeta_error:.1f} % | {a.found}/{a.expected} | {a.extra} |")
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.labdata.modal import system_from_problem
    from pathlib import Path

    bridge = system_from_problem(load_problem(Path(__file__).parents[2] / "problems" / "tub_setup_a.toml"),
                                 (2.3, 4.9, 8.1, 10.9))
    for snr in (40, 20, 10):
        a = accuracy("ambient", bridge, snr, seeds=range(1, 3), band=(0.5, 12.0), fs=50.0, duration_s=14400.0)
        print(f"| ambient, default bridge (4 h, 4 ch) | {snr} | {a.seeds} | {100 * a.max_f_error:.3f} % | "
              f"{100 * a.max_zeta_error:.1f} % | {a.found}/{a.expected} | {a.extra} |")


if __name__ == "__main__":
    main()
