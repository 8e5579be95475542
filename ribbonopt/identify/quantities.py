"""What a channel measures, recognised from its unit, and the factor to SI.

A monitoring export carries strain gauges, load cells, inclinometers and thermometers
beside its accelerometers. Each unit label belongs to one quantity (:data:`QUANTITIES`);
the record is converted to that quantity's SI unit. Acceleration is what the
identification analyses by default; the other kinds are kept only when a channel is
named (``--channel``): a strain or displacement record shows the same modes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers.raw import printable

__all__ = ["Quantity", "UnitMatch", "QUANTITIES", "match_unit", "unit_of", "allowed_units", "G0"]

G0 = 9.80665  # standard gravity (m/s² per g), ISO 80000-3


@dataclass(frozen=True)
class Quantity:
    """A kind of measurement: its SI unit and the labels it is written in, each with
    its factor to SI (and an offset, for temperatures in °C)."""

    name: str
    si_unit: str
    units: dict = field(default_factory=dict)  # label → factor to SI
    offsets: dict = field(default_factory=dict)  # label → offset added after the factor

    @property
    def rate_unit(self) -> str:
        return "m/s³" if self.si_unit == "m/s²" else f"{self.si_unit}/s"


#: Every quantity a record channel may carry, acceleration first (the default analysed).
QUANTITIES = (
    Quantity("acceleration", "m/s²", {"m/s^2": 1.0, "m/s2": 1.0, "m/s²": 1.0, "ms-2": 1.0, "ms^-2": 1.0, "m s-2": 1.0,
                                     "g": G0, "mg": G0 * 1e-3, "ug": G0 * 1e-6, "mm/s^2": 1e-3, "mm/s2": 1e-3,
                                     "mm/s²": 1e-3, "cm/s^2": 1e-2, "cm/s2": 1e-2, "cm/s²": 1e-2, "gal": 1e-2}),
    Quantity("strain", "m/m", {"m/m": 1.0, "mm/m": 1e-3, "um/m": 1e-6, "ue": 1e-6, "ustrain": 1e-6,
                               "microstrain": 1e-6, "nm/m": 1e-9}),
    Quantity("force", "N", {"n": 1.0, "kn": 1e3}),
    Quantity("inclination", "rad", {"rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "deg": math.pi / 180, "°": math.pi / 180,
                                    "degree": math.pi / 180, "degrees": math.pi / 180}),
    Quantity("temperature", "K", {"k": 1.0, "kelvin": 1.0, "degc": 1.0, "°c": 1.0, "c": 1.0, "celsius": 1.0},
             {"degc": 273.15, "°c": 273.15, "c": 273.15, "celsius": 273.15}),
    Quantity("displacement", "m", {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6}),
)
_BY_NAME = {q.name: q for q in QUANTITIES}


@dataclass(frozen=True)
class UnitMatch:
    quantity: Quantity
    factor: float
    offset: float = 0.0


def _key(label: str) -> str:
    # the micro sign (U+00B5) and the Greek mu (U+03BC) are both written for micro; ε for strain
    u = label.strip().lower().replace("**", "^").replace("µ", "u").replace("μ", "u").replace("ε", "e")
    u = u.replace("º", "°").replace("˚", "°")
    return u.replace(" ", "") if u != "m s-2" else u


def match_unit(label: str) -> UnitMatch | None:
    """The quantity and SI factor of a unit label, or None when no quantity has it."""
    u = _key(label)
    for q in QUANTITIES:
        for k, v in q.units.items():
            if u == k.replace(" ", "") or u == k:
                return UnitMatch(q, v, q.offsets.get(k, 0.0))
    return None


def allowed_units() -> str:
    return "; ".join(f"{q.name} " + ", ".join(q.units) for q in QUANTITIES)


def unit_of(label: str, source: str, channel: str) -> UnitMatch:
    """:func:`match_unit`, or a :class:`ProblemError` naming the channel and what is allowed."""
    m = match_unit(label)
    if m is None:
        raise ProblemError(f"unknown unit {printable(label)!r} of channel {printable(channel)!r}; allowed: "
                           f"{allowed_units()}", file=source, key=printable(channel))
    return m


def quantity(name: str) -> Quantity:
    return _BY_NAME[name]
