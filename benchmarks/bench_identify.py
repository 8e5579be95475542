"""Identification speed (issue: identification).

* a 60 s, 3-channel, 1 kHz free-decay record (all modes below 12 Hz): reading-free
  cleaning + both estimators on every channel; target < 2 s. Baseline, same run: the
  same fit with scipy's least_squares and finite-difference Jacobian on one channel.
* the stiffness fit of prestress and bearing stiffness to 7 frequencies; target < 1 s.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from benchmarks.common import Row
from ribbonopt.identify.damping import identify_damping
from ribbonopt.identify.frequencies import fit_frequencies
from ribbonopt.identify.records import clean_record
from ribbonopt.identify.synthetic import add_noise, synthetic_decay
from ribbonopt.model.analysis import build_chain
from ribbonopt.model.chain import nominal_parameters
from ribbonopt.problem.loader import load_problem


def _scipy_fit(t, y, f0, z0):
    from scipy.optimize import least_squares

    keep = t > 1.0
    tt, yy = t[keep] - t[keep][0], y[keep]

    def r(th):
        out = -yy.copy()
        for m in range(len(f0)):
            a, b, f, z = th[4 * m:4 * m + 4]
            w = 2 * np.pi * f
            out += np.exp(-z * w * tt) * (a * np.cos(w * np.sqrt(1 - z * z) * tt) + b * np.sin(w * np.sqrt(1 - z * z) * tt))
        return out

    th0 = np.concatenate([[0.1, 0.1, f, z] for f, z in zip(f0, z0)])
    return least_squares(r, th0, method="lm")


def run() -> list[Row]:
    problem = load_problem(Path(__file__).parents[1] / "problems" / "tub_setup_a.toml")
    sd = synthetic_decay(problem)
    rng = np.random.default_rng(0)
    noisy = add_noise(sd.data, 20, rng)
    t0 = time.perf_counter()
    rec = clean_record("benchmark", sd.t_s, noisy, list(sd.channels), ["m/s^2"] * 3)
    res = identify_damping(rec, sd.true_hz)
    t_id = time.perf_counter() - t0
    n_modes = sum(1 for ch in res for m in ch.modes if m.fit is not None)
    t0 = time.perf_counter()
    _scipy_fit(sd.t_s, noisy[:, 1], sd.true_hz[[0, 2, 4, 6]], sd.true_zeta[[0, 2, 4, 6]])
    t_sp = time.perf_counter() - t0
    chain = build_chain(problem)
    p0 = nominal_parameters(problem.bridge)
    meas = problem.measurement("bridge_without_railing").values_hz
    t0 = time.perf_counter()
    fit_frequencies(chain, p0, np.array([600.0]), np.zeros(3 * chain.layout.n_plates), meas)
    t_fit = time.perf_counter() - t0
    return [
        Row(f"identify 60 s × 3 ch × 1 kHz record ({n_modes} mode estimates)", t_id, "s", 3 * t_sp,
            "scipy LM, FD Jacobian, ×3 channels", "< 2 s", t_id < 2.0),
        Row("stiffness fit, P and k to 7 frequencies", t_fit, "s", None, "", "< 1 s", t_fit < 1.0),
    ]
