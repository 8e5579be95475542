"""What a method constant of identify/decay.py moves: each mutant below (a constant of
the window, the decimation, the noise estimate or the Newey–West rule changed a little,
as mutation testing changes them) applied to a copy of the module, and the largest
relative change it makes to the estimates of mode 1 on two seeded release records (two
modes, 1.33 and 3.1 Hz, white noise 0.01 and 0.03, 50 Hz hum, a drifting baseline).

    python tests/tools/decay_mutant_effects.py [--coverage]

prints the table docs/testing.md quotes (and, with --coverage, how often the fit's 95 %
interval for ζ holds the truth over 150 seeds, as shipped and with the decimation mutant)."""

from __future__ import annotations

import math
import sys
import types

import numpy as np

from ribbonopt.identify import decay as D

MUTANTS = {
    "log decrement: n − 3 degrees of freedom": ("dof = max(1, amp.size - 2)", "dof = max(1, amp.size - 3)"),
    "log decrement: peaks 0.7 periods apart": ("distance=max(1, int(0.6 * fs / f0_hz))",
                                               "distance=max(1, int(0.7 * fs / f0_hz))"),
    "Newey–West: threshold 0.06": ("np.abs(ac[1:]) < 0.05", "np.abs(ac[1:]) < 0.06"),
    "Newey–West: one lag more": ("2 * (int(small[0]) + 1", "2 * (int(small[0]) + 2"),
    "Newey–West: weights 1 − l/(L+2)": ("w = 1.0 - lag / (L + 1)", "w = 1.0 - lag / (L + 2)"),
    "window: 5 periods from the edges": ("edge = 4 * cycle", "edge = 5 * cycle"),
    "window: noise floor × 1.26": ("floor_factor * 1.25 * noise_rms", "floor_factor * 1.26 * noise_rms"),
    "window: a third of a period skipped": ("start + cycle // 2", "start + cycle // 3"),
    "decimation: to 9 × f_max": ("q = max(1, int(fs // (8 * f_max)))", "q = max(1, int(fs // (9 * f_max)))"),
    "decimation: cut-off 0.9 × Nyquist": ("cut = min(0.8 * fs / (2 * q)", "cut = min(0.9 * fs / (2 * q)"),
    "decimation: order 9": ("sos = sig.butter(8, cut", "sos = sig.butter(9, cut"),
    "noise: spectrum from 0.4 Hz": ("keep = (f > 0.3) & (f < 0.45 * fs)", "keep = (f > 0.4) & (f < 0.45 * fs)"),
    "noise: 5 s segments": ("nperseg=min(y.size, int(fs * 4))", "nperseg=min(y.size, int(fs * 5))"),
}
FS = 200.0
T = np.arange(0, 40, 1 / FS)


def _mutant(name: str, old: str, new: str):
    src = open(D.__file__, encoding="utf-8").read()
    assert old in src, name
    mod = types.ModuleType(f"decay_mutant_{abs(hash(name))}")
    sys.modules[mod.__name__] = mod
    exec(compile(src.replace(old, new), mod.__name__, "exec"), mod.__dict__)
    return mod


def _record(noise: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y = np.zeros_like(T)
    for f, z, a in ((1.33, 0.004, 1.0), (3.1, 0.01, 0.3)):
        w = 2 * math.pi * f
        tt = np.clip(T - 3, 0, None)
        y += np.where(T >= 3, a * np.exp(-z * w * tt) * np.cos(w * math.sqrt(1 - z * z) * tt), 0)
    return y + noise * rng.standard_normal(T.size) + 0.02 * np.sin(2 * math.pi * 50 * T) + 0.001 * T


def _figures(mod, y):
    ld, fit = mod.log_decrement(T, y, 1.33), mod.damped_sine_fit(T, y, [1.33])[0]
    half = lambda e: (e.zeta_ci95[1] - e.zeta_ci95[0]) / 2  # noqa: E731
    return np.array([ld.zeta, half(ld), ld.frequency_hz, fit.zeta, half(fit), fit.frequency_hz])


def table() -> str:
    records = [_record(0.01, 5), _record(0.03, 6)]
    base = [_figures(D, y) for y in records]
    lines = ["| mutant | log decrement ζ | its interval | its f | fit ζ | its interval | its f |",
             "|---|---|---|---|---|---|---|"]
    for name, (old, new) in MUTANTS.items():
        mod = _mutant(name, old, new)
        worst = np.max([np.abs(_figures(mod, y) / b - 1) for y, b in zip(records, base)], axis=0)
        lines.append(f"| {name} | " + " | ".join("0" if v == 0 else f"{v:.1e}" for v in worst) + " |")
    return "\n".join(lines)


def coverage(seeds: int = 150) -> str:
    mods = {"as shipped": D, "decimation to 9 × f_max": _mutant("q", *MUTANTS["decimation: to 9 × f_max"])}
    lines = ["| noise | decay.py | ζ interval covers | mean half-width of ζ |", "|---|---|---|---|"]
    for noise in (0.01, 0.05):
        for name, mod in mods.items():
            est = [mod.damped_sine_fit(T, _record(noise, 1000 + s), [1.33])[0] for s in range(seeds)]
            hits = np.mean([e.zeta_ci95[0] <= 0.004 <= e.zeta_ci95[1] for e in est])
            half = np.mean([(e.zeta_ci95[1] - e.zeta_ci95[0]) / 2 for e in est])
            lines.append(f"| {noise:g} | {name} | {hits:.3f} | {half:.2e} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())
    if "--coverage" in sys.argv:
        print()
        print(coverage())
