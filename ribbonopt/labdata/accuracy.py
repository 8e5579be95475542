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

__all__ = ["small_system", "hammer_case", "ambient_case", "Accuracy", "accuracy", "HardRow", "hard_accuracy", "damping_scatter", "main"]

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


@dataclass(frozen=True)
class HardRow:
    """One row of the hard-case table (:mod:`~ribbonopt.labdata.hard`) over seeds.

    kinds_right : records whose kind was told right; needed : true modes that SSI-cov or
    the decay analysis alone finds (within 1 % of the mode's frequency range); found :
    of those, how many ``auto`` reports within 0.5 % in frequency and the case's
    damping tolerance; errors are relative, the frequency's to the nearest point of the
    true range; forced_decays : decay estimates whose window starts before the
    excitation ended (must be 0); auto_worse : modes where auto's damping error exceeds
    the better of the two single methods' by more than 1 % of ζ.
    """

    case: str
    snr_db: float
    seeds: int
    kinds_right: int
    needed: int
    found: int
    max_f_error: float
    max_zeta_error: float
    zeta_tolerance: float
    forced_decays: int
    auto_worse: int


def _nearest(an, lo_hz, hi_hz):
    near = [m for m in an.modes if m.estimated and 0.99 * lo_hz <= m.frequency_hz <= 1.01 * hi_hz]
    mid = 0.5 * (lo_hz + hi_hz)
    return min(near, key=lambda m: abs(m.frequency_hz - mid)) if near else None


def _errors(m, f0, rng_hz, z0):
    lo, hi = rng_hz
    fe = max(0.0, lo - m.frequency_hz, m.frequency_hz - hi) / f0
    return fe, abs(m.zeta / z0 - 1)


def hard_accuracy(name: str, snr_db: float, seeds=range(3)) -> HardRow:
    from ribbonopt.errors import ProblemError
    from ribbonopt.labdata.hard import hard_case

    kinds = needed = found = forced = worse = 0
    fe_all, ze_all, tol, label = [], [], 0.2, name
    for seed in seeds:
        case = hard_case(name, snr_db, seed)
        tol, label = case.zeta_tolerance, case.name
        auto = analyse_record(case.record, band_hz=case.band_hz)
        kinds += auto.kind == case.kind
        single = []
        for how in ("ssi", "decay"):
            try:
                single.append(analyse_record(case.record, band_hz=case.band_hz, method=how))
            except ProblemError:
                pass  # no free decay: the decay analysis refuses the record
        for k, (f0, z0, rng_hz) in enumerate(zip(case.truth_hz, case.truth_zeta, case.truth_range_hz)):
            by = [m for m in (_nearest(a, *rng_hz) for a in single) if m is not None]
            if not by:
                continue
            needed += 1
            m = _nearest(auto, *rng_hz)
            if m is None:
                continue
            fe, ze = _errors(m, f0, rng_hz, z0)
            fe_all.append(fe)
            ze_all.append(ze)
            found += fe <= 0.005 and ze <= case.zeta_tolerance
            best = min(_errors(x, f0, rng_hz, z0)[1] for x in by)
            worse += ze > best + 0.01
        if case.free_from_s > 0:
            forced += sum(1 for m in auto.modes for d in m.decays
                          if d.fit is not None and d.fit.window_s[0] < case.free_from_s)
    n = len(seeds)
    return HardRow(label, snr_db, n, kinds, needed, found, max(fe_all, default=math.nan), max(ze_all, default=math.nan),
                   tol, forced, worse)


def hard_table(names=None, snrs=(40, 20, 10), seeds=range(3)) -> list[HardRow]:
    from ribbonopt.labdata.hard import HARD_CASES

    return [hard_accuracy(n, s, seeds) for n in (names or HARD_CASES) for s in snrs]


def hard_markdown(rows) -> str:
    out = ["| record | SNR (dB) | seeds | kind right | modes found / needed | max f error | max ζ error (allowed) "
           "| decays from a forced stretch | auto worse than the better method |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r.case} | {r.snr_db:g} | {r.seeds} | {r.kinds_right}/{r.seeds} | {r.found}/{r.needed} | "
                   f"{100 * r.max_f_error:.3f} % | {100 * r.max_zeta_error:.1f} % ({100 * r.zeta_tolerance:.0f} %) | "
                   f"{r.forced_decays} | {r.auto_worse} |")
    return "\n".join(out)


def damping_scatter(name: str, snrs=(40, 20, 10), seeds=range(6)) -> list[tuple[float, float, float, float]]:
    """Per true mode of a hard case, ``auto``'s relative damping errors over SNRs and
    seeds: (f Hz, rms, largest, the 1/√(2πζfT) a record of that length allows)."""
    from ribbonopt.labdata.hard import hard_case

    errs: dict[int, list[float]] = {}
    case = None
    for snr in snrs:
        for seed in seeds:
            case = hard_case(name, snr, seed)
            an = analyse_record(case.record, band_hz=case.band_hz)
            for k, (z0, rng_hz) in enumerate(zip(case.truth_zeta, case.truth_range_hz)):
                m = _nearest(an, *rng_hz)
                if m is not None:
                    errs.setdefault(k, []).append(m.zeta / z0 - 1)
    out = []
    for k, e in sorted(errs.items()):
        f, z = case.truth_hz[k], case.truth_zeta[k]
        e = np.asarray(e)
        out.append((f, float(np.sqrt(np.mean(e**2))), float(np.max(np.abs(e))),
                    1 / math.sqrt(2 * math.pi * z * f * case.record.duration_s)))
    return out


def main(argv=None) -> None:
    import sys

    args = sys.argv[1:] if argv is None else argv
    if "--hard" in args:
        print(hard_markdown(hard_table()))
        return
    if "--scatter" in args:  # --scatter NAME: auto's damping errors over 6 seeds x 3 SNR
        name = args[args.index("--scatter") + 1]
        rows = damping_scatter(name)
        print("| mode (Hz) | rms ζ error | largest | 1/√(2πζfT) |\n|---|---|---|---|")
        for f, rms, big, bound in rows:
            print(f"| {f:g} | {100 * rms:.1f} % | {100 * big:.1f} % | {100 * bound:.1f} % |")
        allv = [r[1] for r in rows]
        print(f"\nall modes: rms {100 * math.sqrt(np.mean(np.square(allv))):.1f} %, largest "
              f"{100 * max(r[2] for r in rows):.1f} %")
        return
    _main_simple()


def _main_simple() -> None:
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
