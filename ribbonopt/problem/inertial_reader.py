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

#: the stroke limiter's keys, read after the mechanics (their checks relate them)
_LIMITER_KEYS = ("stroke_limiter", "stroke_limiter_start_fraction", "stroke_limiter_end_fraction",
                 "stroke_limiter_brake_fraction")


def read_inertial(r: TableReader) -> InertialActuatorSpec:
    kw = {}
    for f in fields(InertialActuatorSpec):
        if f.name in _LIMITER_KEYS:
            continue
        if f.name == "source":
            kw["source"] = r.string("source", f.default)
        elif f.name in ("latency_s", "suspension_damping_ratio"):
            kw[f.name] = r.number(f.name, f.default, minimum=0.0, maximum=INERTIAL_LIMITS[f.name])
        else:
            kw[f.name] = r.number(f.name, f.default, positive=True, maximum=INERTIAL_LIMITS[f.name])
    kw.update(_read_limiter(r))
    r.finish()
    return InertialActuatorSpec(**kw)


def _read_limiter(r: TableReader) -> dict:
    """The stroke limiter's keys: 0 < start < end <= 1 of the stroke, 0 < brake <= 1 of the coil's limit."""
    d = InertialActuatorSpec()
    on = r.raw("stroke_limiter", d.stroke_limiter)
    if not isinstance(on, bool):
        raise r.error("stroke_limiter", f"expected true or false, got {on!r}")
    start = r.number("stroke_limiter_start_fraction", d.stroke_limiter_start_fraction, positive=True, maximum=1.0)
    end = r.number("stroke_limiter_end_fraction", d.stroke_limiter_end_fraction, positive=True, maximum=1.0)
    if not start < end:
        raise r.error("stroke_limiter_end_fraction",
                      f"value {end:g} must be above stroke_limiter_start_fraction ({start:g}): the command "
                      "blends from the linear law at the start fraction of the stroke into the brake alone "
                      "at the end fraction")
    brake = r.number("stroke_limiter_brake_fraction", d.stroke_limiter_brake_fraction, positive=True, maximum=1.0)
    return {"stroke_limiter": on, "stroke_limiter_start_fraction": start, "stroke_limiter_end_fraction": end,
            "stroke_limiter_brake_fraction": brake}
