"""The muscle's nonlinear terms the force controller needs, as one CasADi Function.

One graph serves three back ends: the Python twin evaluates it (through
:mod:`ribbonopt.codegen.sx_emit`), the C controller embeds the same instructions, and
the tests compare both against the numpy implementation in :mod:`ribbonopt.actuator`.
"""

from __future__ import annotations

import casadi as ca

from ribbonopt.actuator.pneumatics import (
    dvolume_dkappa_m3_per_pct,
    max_mass_flow_kg_s,
    volume_m3,
)

__all__ = ["MUSCLE_TERM_NAMES", "muscle_terms_function"]

#: Outputs, in order. Pressures absolute (Pa), contraction in %.
MUSCLE_TERM_NAMES = (
    "force_N",             # F(p, κ), tension only
    "max_force_N",         # F(p_max, κ): what the muscle can pull here
    "dF_dp_N_per_Pa",      # ∂F/∂p of the smooth map
    "dF_dkappa_N_per_pct",  # ∂F/∂κ of the smooth map
    "volume_m3",
    "dvolume_dkappa_m3_per_pct",
    "fill_flow_kg_s",      # full-open mass flow from supply
    "vent_flow_kg_s",      # full-open mass flow to atmosphere
)


def muscle_terms_function(setup) -> ca.Function:
    """``(p_abs_Pa, kappa_pct) -> the eight terms of MUSCLE_TERM_NAMES`` for a MuscleSetup."""
    fm, m = setup.force_map, setup.muscle
    p = ca.SX.sym("p_abs_Pa")
    k = ca.SX.sym("kappa_pct")
    p_bar = (p - m.atmosphere_Pa) * 1e-5
    outs = [
        fm.force(p_bar, k),
        fm.force(m.max_pressure_bar, k),
        fm.dF_dp(k) * 1e-5,
        fm.dF_dkappa(p_bar, k),
        volume_m3(m, k),
        dvolume_dkappa_m3_per_pct(m, k),
        max_mass_flow_kg_s(m, p, True),
        max_mass_flow_kg_s(m, p, False),
    ]
    outs = ca.cse([ca.SX(o) if not isinstance(o, ca.SX) else o for o in outs])  # exp(cκ) once, not four times
    return ca.Function("muscle_terms", [p, k], outs, ["p_abs_Pa", "kappa_pct"], list(MUSCLE_TERM_NAMES))
