"""Read ``[actuator] kind = "inertial"``: the proof-mass shaker every actuator is."""

from __future__ import annotations

from dataclasses import fields

from ribbonopt.actuator.inertial import InertialActuatorSpec
from ribbonopt.problem.reader import TableReader

__all__ = ["read_inertial", "INERTIAL_LIMITS"]

#: Upper bounds, far beyond any shaker built (the largest hydraulic ones move tonnes), so
#: only a slip meets them; the lower ones keep the model well posed.
INERTIAL_LIMITS = {"moving_mass_kg": 1e5, "suspension_frequency_hz": 100.0, "suspension_damping_ratio": 10.0,
                   "force_constant_N_per_A": 1e5, "amplifier_bandwidth_hz": 1e5, "latency_s": 1.0,
                   "stroke_limit_m": 5.0, "force_limit_N": 1e7}


def read_inertial(r: TableReader) -> InertialActuatorSpec:
    kw = {}
    for f in fields(InertialActuatorSpec):
        if f.name == "source":
            kw["source"] = r.string("source", f.default)
        elif f.name in ("latency_s", "suspension_damping_ratio"):
            kw[f.name] = r.number(f.name, f.default, minimum=0.0, maximum=INERTIAL_LIMITS[f.name])
        else:
            kw[f.name] = r.number(f.name, f.default, positive=True, maximum=INERTIAL_LIMITS[f.name])
    r.finish()
    return InertialActuatorSpec(**kw)
