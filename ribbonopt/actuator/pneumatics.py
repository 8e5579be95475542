"""Air in a muscle: proportional valve, muscle volume, polytropic pressure dynamics.

Every function takes numpy arrays (broadcasting) or CasADi symbols, so the same code
serves the batched Python controller and the compiled plant.
Pressures here are absolute (Pa); the force map takes gauge bar.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MuscleSpec", "volume_m3", "dvolume_dkappa_m3_per_pct", "valve_mass_flow_kg_s",
           "max_mass_flow_kg_s", "pressure_rate_Pa_s", "LoopModel", "first_order_dead_time"]

def _is_symbolic(*xs) -> bool:
    import casadi as ca

    return any(isinstance(x, (ca.SX, ca.MX)) for x in xs)


def _clip(x, lo, hi):
    if _is_symbolic(x):
        import casadi as ca

        return ca.fmin(ca.fmax(x, lo), hi)
    return np.clip(x, lo, hi)


def _where(c, a, b):
    if _is_symbolic(c, a, b):
        import casadi as ca

        return ca.if_else(c, a, b)
    return np.where(c, a, b)


def _sqrt(x):
    if _is_symbolic(x):
        import casadi as ca

        return ca.sqrt(x)
    return np.sqrt(x)


def _fmax(a, b):
    if _is_symbolic(a, b):
        import casadi as ca

        return ca.fmax(a, b)
    return np.maximum(a, b)


R_AIR = 287.05  # J/(kg K)
RHO_ANR = 1.185  # kg/m³, ISO 8778 reference air (20 °C, 1 bar)


@dataclass(frozen=True)
class MuscleSpec:
    """One muscle with its valve. Defaults: Festo DMSP-20-300 with a 5/3 proportional valve.

    Sources: nominal length, inner radius and braid angle (28.6°) of the DMSP-20-300 from
    Martens & Boblan 2017; valve sonic conductance and critical ratio are typical ISO 6358
    values of a 700 l/min proportional valve (**assumed**); spool time constant 3 ms
    (≈ 50 Hz valve bandwidth, **assumed**).
    """

    nominal_length_m: float = 0.300
    radius_m: float = 0.010
    braid_angle_deg: float = 28.6
    dead_volume_m3: float = 2.0e-5  # tubing and fittings
    max_pressure_bar: float = 6.0  # gauge
    supply_pressure_bar: float = 7.0  # gauge
    atmosphere_Pa: float = 101325.0
    temperature_K: float = 293.15
    polytropic_index: float = 1.2
    valve_conductance_m3_per_s_Pa: float = 2.0e-8
    valve_critical_ratio: float = 0.3
    valve_time_constant_s: float = 0.003


def volume_m3(spec: MuscleSpec, kappa_pct):
    """Braided-muscle volume V(κ) = π r₀² L₀ (1-ε)(1 - (1-ε)² cos²α₀)/sin²α₀ + dead volume."""
    eps = kappa_pct / 100
    c2 = math.cos(math.radians(spec.braid_angle_deg)) ** 2
    s2 = 1 - c2
    v0 = math.pi * spec.radius_m**2 * spec.nominal_length_m
    return v0 * (1 - eps) * (1 - (1 - eps) ** 2 * c2) / s2 + spec.dead_volume_m3


def dvolume_dkappa_m3_per_pct(spec: MuscleSpec, kappa_pct):
    eps = kappa_pct / 100
    c2 = math.cos(math.radians(spec.braid_angle_deg)) ** 2
    v0 = math.pi * spec.radius_m**2 * spec.nominal_length_m
    return v0 * (-1 + 3 * (1 - eps) ** 2 * c2) / (1 - c2) / 100


def _flow_function(pr, b):
    """ISO 6358: 1 when choked (pr ≤ b), elliptic in the subsonic range."""
    pr = _clip(pr, 0.0, 1.0)
    sub = _sqrt(_clip(1 - ((pr - b) / (1 - b)) ** 2, 0.0, 1.0))
    return _where(pr <= b, 1.0, sub)


def max_mass_flow_kg_s(spec: MuscleSpec, p_abs, charging: bool):
    """Mass flow at a fully open valve: into the muscle from supply, or out to atmosphere."""
    ps = spec.supply_pressure_bar * 1e5 + spec.atmosphere_Pa
    pa = spec.atmosphere_Pa
    C, b, T = spec.valve_conductance_m3_per_s_Pa, spec.valve_critical_ratio, spec.temperature_K
    if charging:
        return C * ps * RHO_ANR * math.sqrt(293.15 / T) * _flow_function(p_abs / ps, b)
    return C * p_abs * RHO_ANR * math.sqrt(293.15 / T) * _flow_function(pa / _fmax(p_abs, pa), b)


def valve_mass_flow_kg_s(spec: MuscleSpec, spool, p_abs):
    """Mass flow into the muscle (kg/s) for spool opening in [-1, 1] (+: to supply)."""
    spool = _clip(spool, -1.0, 1.0)
    fill = max_mass_flow_kg_s(spec, p_abs, True)
    vent = max_mass_flow_kg_s(spec, p_abs, False)
    return _where(spool >= 0, spool * fill, spool * vent)


def pressure_rate_Pa_s(spec: MuscleSpec, p_abs, mdot_kg_s, kappa_pct, kappa_rate_pct_s):
    """ṗ = (n R T / V) ṁ - (n p / V) V̇."""
    V = volume_m3(spec, kappa_pct)
    Vd = dvolume_dkappa_m3_per_pct(spec, kappa_pct) * kappa_rate_pct_s
    n = spec.polytropic_index
    return n * R_AIR * spec.temperature_K / V * mdot_kg_s - n * p_abs / V * Vd


@dataclass(frozen=True)
class LoopModel:
    """Reduced closed-loop model F/F_ref = (1 + a s) / (1 + b s + c s²) · e^{-sθ}.

    First order plus dead time is the case a = c = 0 (b = time constant). The zero and
    the second-order pole are what feedforward of Ḟ_ref and the valve spool lag give an
    exactly linearised muscle loop: a = 1/k_p, b = 1/k_p, c = τ_valve/k_p.
    """

    a_s: float
    b_s: float
    c_s2: float
    delay_s: float

    def response(self, f_hz):
        s = 2j * np.pi * np.asarray(f_hz)
        return (1 + self.a_s * s) / (1 + self.b_s * s + self.c_s2 * s**2) * np.exp(-s * self.delay_s)

    def phase_lag_deg(self, f_hz):
        return -np.degrees(np.unwrap(np.angle(self.response(f_hz))))


def first_order_dead_time(time_constant_s: float, delay_s: float) -> LoopModel:
    return LoopModel(0.0, time_constant_s, 0.0, delay_s)
