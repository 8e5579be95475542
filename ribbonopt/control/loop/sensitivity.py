"""Damping of the tracked poles and its exact gradient with respect to the parameters.

Each pole solves f(z; θ) = 1/P(z) + σ g H(z; ω_l) z^{-d} = 0. The implicit function
theorem gives dz/dθ = −(∂f/∂θ)/(∂f/∂z) exactly (the analytic eigenvalue derivative
of the closed loop). With L = ln z = u + i v and ζ = −u/|L|:
∂ζ/∂u = −v²/|L|³ and ∂ζ/∂v = u v/|L|³. θ = (g, d, f_lp): gain (N s/m), delay (samples),
low-pass corner (Hz), then, for a structure beyond today's, its further filter values
(:attr:`~ribbonopt.control.loop.structure.ControllerParams.filter_values`).
"""

from __future__ import annotations

import numpy as np

from ribbonopt.control.loop.evaluate import Evaluation, PlantBank, evaluate, evaluate_from
from ribbonopt.control.loop.transfer import filter_at, filter_log_gradient, polar, power
from ribbonopt.control.loop.structure import ControllerParams

__all__ = ["damping_gradient", "pole_gradient"]


def damping_gradient(bank: PlantBank, params: ControllerParams, ev: Evaluation | None = None,
                     z_prev: np.ndarray | None = None, params_prev: ControllerParams | None = None):
    """Returns (evaluation, dζ/dθ with shape (S, n_modes, 3)); ``z_prev`` (the poles of
    the design ``params_prev``) warm-starts."""
    ev, _, dzeta = pole_gradient(bank, params, ev, z_prev, params_prev)
    return ev, dzeta


def pole_gradient(bank: PlantBank, params: ControllerParams, ev: Evaluation | None = None,
                  z_prev: np.ndarray | None = None, params_prev: ControllerParams | None = None):
    """Returns (evaluation, dz/dθ, dζ/dθ), the derivatives with shape (S, n_modes, n_θ):
    n_θ = 3 for today's structure, 3 + len(params.filter_values) otherwise."""
    if ev is None:
        ev = evaluate(bank, params) if z_prev is None else evaluate_from(bank, params, z_prev,
                                                                             params_prev=params_prev)
    z = ev.z
    sg = params.signs[0]
    g = params.gains_Ns_per_m[0]
    d = params.delay_s / params.sample_time_s
    pz = polar(z)
    P, dP = bank.value_and_derivative(z, pz)
    H, dH = filter_at(params, z)
    zd = power(z, d, pz)
    K = H * zd
    dK = dH * zd - d * K / z
    df_dz = -dP / P**2 + sg * g * dK
    Ts = params.sample_time_s
    s = 2 / Ts * (z - 1) / (z + 1)
    L = np.log(z)
    if params.default_filter:
        wl = 2 * np.pi * params.lowpass_hz
        dH_dwl = H * (1 / wl - 1 / (s + wl))
        df = np.stack([sg * K, -sg * g * K * L, sg * g * zd * dH_dwl * 2 * np.pi], axis=-1)
    else:
        dfilt = (sg * g * K)[..., None] * filter_log_gradient(params, z)
        df = np.concatenate([np.stack([sg * K, -sg * g * K * L], axis=-1), dfilt], axis=-1)
    dz = -df / df_dz[..., None]
    dz = np.where(bank.coupled[..., None], dz, 0.0)
    u, v = L.real, L.imag
    n3 = np.abs(L) ** 3
    dL = dz / z[..., None]
    dzeta = (-(v**2) / n3)[..., None] * dL.real + (u * v / n3)[..., None] * dL.imag
    return ev, dz, dzeta
