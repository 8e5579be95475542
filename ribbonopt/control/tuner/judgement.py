"""What a design set says of a design (control/tuner/tuning.py's phases ask it): whether
it meets every constraint, whether it is worth writing, how the empty-deck design fares
on the whole set, and, when no design was found, which constraint binds."""

from __future__ import annotations

import numpy as np

from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.tuner.nlp import force_amplitude_N
from ribbonopt.errors import DesignGoalError

__all__ = ["MIN_USEFUL_GAIN_IN_DAMPING", "feasible", "check_useful", "nominal_score", "scaled_to_feasible",
           "infeasible_reason"]

#: A design must add at least this much worst-case damping to mode 1 to count as useful.
MIN_USEFUL_GAIN_IN_DAMPING = 0.002


def feasible(P: DesignSet, q: ControllerParams) -> bool:
    """``q`` keeps every floor and the force range on the whole set (the solver's slack)."""
    _, marg, fr, _ = P.score(q)
    return marg >= -1e-7 and fr <= 1 + 1e-7


def check_useful(P: DesignSet, best: ControllerParams) -> None:
    """Refuse a design that adds less than :data:`MIN_USEFUL_GAIN_IN_DAMPING` to mode 1."""
    _, marg, fr, ev = P.score(best)
    z1 = P.worst_zeta1(ev)
    z_ol = float(P.plants.open_loop_zeta[:, 0].min())
    if z1 - z_ol < MIN_USEFUL_GAIN_IN_DAMPING:
        stroke_binds = P.stroke is not None and float(np.max(P.stroke_ratios(best))) > 0.99
        binding = (f"the proof mass's stroke ({1e3 * P.stroke.stroke_limit_m:g} mm at the design response, "
                   f"{P.stroke.limit_reason})"
                   if stroke_binds else
                   "the force demand (the pair's force range at the design response)" if fr > 0.99 else
                   "spillover: another mode at its damping floor" if marg < 1e-4 else "the parameter bounds")
        raise DesignGoalError(f"no useful design: worst-case ζ1 {100 * z1:.3f} % against {100 * z_ol:.3f} % open loop; "
                              f"the binding constraint is {binding}")


def nominal_score(P: DesignSet, nominal_design: ControllerParams) -> dict:
    """The design tuned on the empty deck alone, judged on the design set."""
    _, nmarg, nfr, nev = P.score(nominal_design)
    out = {"worst_case_zeta1": P.worst_zeta1(nev), "min_margin_other_modes": nmarg, "force_ratio": nfr,
           "meets_constraints": bool(nmarg >= -1e-7 and nfr <= 1 + 1e-7)}
    out.update(scaled_to_feasible(P, nominal_design))
    return out


def scaled_to_feasible(P: DesignSet, design: ControllerParams) -> dict:
    """The largest fraction of a design's gain that meets every constraint on the set."""
    def at(f):  # meets every constraint at fraction f of the gain, and its worst-case ζ1
        _, marg, fr, ev = P.score(design.with_(gains_Ns_per_m=(design.gains_Ns_per_m[0] * f,)))
        return marg >= -1e-7 and fr <= 1 + 1e-7, P.worst_zeta1(ev)

    ok, z1 = at(1.0)
    z_open = float(P.plants.open_loop_zeta[:, 0].min())  # zero gain: the open loop
    lo, z_lo = (1.0, z1) if ok else (0.0, z_open)
    hi = 1.0
    if not ok:
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            okm, zm = at(mid)
            lo, hi, z_lo = (mid, hi, zm) if okm else (lo, mid, z_lo)
    return {"feasible_gain_fraction": lo, "feasible_worst_case_zeta1": z_lo}


def infeasible_reason(P: DesignSet, variants) -> str:
    """Why no design on ``P`` was found: the binding constraint named (the stroke, the
    force range, spillover), in words a designer acts on."""
    sp = P.spec
    base = P.structure.apply(ControllerParams((1.0,), 0.0, sp.highpass_hz, sp.lowpass_bounds_hz[1],
                                              variant=variants[0], sample_time_s=sp.sample_time_s))
    per_gain = float(np.max(force_amplitude_N(base, P.omega1, sp.design_acceleration_m_per_s2)))
    g_force = P.f_avail / per_gain if per_gain > 0 else np.inf
    if P.stroke is not None:
        lim, why = P.stroke.stroke_limit_m, P.stroke.limit_reason
        free = float(np.max(P.stroke.strokes_m(base.with_(gains_Ns_per_m=(0.0,)), P.omega1)))
        if free >= lim:
            return (f"the binding constraint is the proof mass's stroke: at the design response "
                    f"({sp.design_acceleration_m_per_s2:g} m/s², tuning.design_acceleration_m_per_s2) the deck's motion "
                    f"alone would move the mass {1e3 * free:.1f} mm on its suspension, beyond the {1e3 * lim:g} mm "
                    f"held ({why}), and no design found holds it within while keeping every mode above its floor: a lower "
                    "design response, or an actuator with more stroke or a stiffer suspension")
        return (f"no design in the bounds keeps the proof mass within {1e3 * lim:g} mm ({why}) at the design "
                f"response ({sp.design_acceleration_m_per_s2:g} m/s²) and every other mode above its floor; the "
                "binding constraint is the stroke or spillover into the other modes")
    if P.f_avail <= 1.0:
        return (f"the muscle pair has no force range left around its pre-tension (available {P.f_avail:.4g} N): "
                "the binding constraint is the actuator force limit")
    if g_force < 0.02 * max(sp.gain_bounds_Ns_per_m[1], 1.0):
        return (f"the binding constraint is the force demand: at {sp.design_acceleration_m_per_s2:g} m/s² the pair "
                f"can give {P.f_avail:.4g} N, which allows gains up to {g_force:.3g} N s/m only")
    return ("no design in the bounds keeps every other mode above its floor "
            f"({100 * sp.min_other_damping:g} %); the binding constraint is spillover into the other modes")
