"""What every design code is made of: its options, its loads, its classes and limits.

A :class:`DesignCode` is one entry of :data:`ribbonopt.codes.DESIGN_CODES`; the problem
loader reads its options (and their choices) from it, the CLI its name, the JSON Schema of
problem files the loader's reads, and the simulation its loads and verdict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ribbonopt.errors import ProblemError

__all__ = ["CodeOptions", "CodeOption", "DesignCode", "PersonLoad", "CrowdLoad", "trapezoid", "n_prime", "refuse_kind"]


@dataclass(frozen=True)
class CodeOptions:
    """The design code and what the codes need to know about the bridge's use: the keys of
    ``[simulation]`` that :data:`ribbonopt.codes.DESIGN_CODES` declare as their options
    (``SimulationSpec`` holds them by inheriting this class, so each is written once)."""

    design_code: str = "bachmann_ammann"  # loads and verdicts: one of ribbonopt.codes.DESIGN_CODES
    hivoss_traffic_class: str = "TC3"
    hivoss_required_class: str = "CL2"
    setra_class: str = "II"
    setra_required_comfort: str = "mean"
    uk_bridge_class: str = "B"
    uk_site_factors: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)  # k1 (usage), k2 (route), k3 (height), k4 (exposure)
    young_coefficients: str = "mean"


@dataclass(frozen=True)
class CodeOption:
    """One ``[simulation]`` key a code reads: a name among ``choices``, or (``choices``
    empty) a list of ``length`` positive numbers up to ``maximum``. The key is a field of
    :class:`CodeOptions`, whose default it takes."""

    key: str
    choices: tuple[str, ...] = ()
    length: int | None = None
    maximum: float | None = None


@dataclass(frozen=True)
class PersonLoad:
    """A pulsating point load moving with one person or a group: F(t) = Σ A_h sin(2π h f t − φ_h)."""

    harmonics: tuple[tuple[int, float, float], ...]  # (h, amplitude N, phase rad)
    speed_m_per_s: float | None  # None: the step length × pacing
    persons: int  # whose mass moves with the load
    description: dict


@dataclass(frozen=True)
class CrowdLoad:
    """A load per m² over the deck, signed with the mode: p(t) = amplitude × cos(2π f t)."""

    amplitude_N_per_m2: float
    persons: float  # on the deck, for their mass
    description: dict


#: person(opts, kind, f_hz, weight_N, zeta, effective_span_m) -> PersonLoad
PersonModel = Callable[[CodeOptions, str, float, float, float, float], PersonLoad]
#: crowd(opts, f_hz, area_m2, zeta, span_m, effective_span_m) -> CrowdLoad
CrowdModel = Callable[[CodeOptions, float, float, float, float, float], CrowdLoad]


@dataclass(frozen=True)
class DesignCode:
    """A named design code: whose loads, which classes, what limit.

    Parameters
    ----------
    name : str
        What ``[simulation] design_code`` and ``simulate --code`` say.
    title : str
        Whose loads and whose verdicts, in a report's words.
    kinds : tuple of str
        The load kinds the code defines (``free``, no load, is always among them).
    options : tuple of CodeOption
        The ``[simulation]`` keys it reads (the loader reads and checks each).
    verdict : callable
        ``verdict(opts, peak_m_per_s2)`` → {design_code, class, required, limit_m_per_s2, passes}.
    person, crowd : callable or None
        The walker/runner/jumper (or the code's group of them) and the crowd load models.
    goal_classes : tuple of (str, float)
        The classes a ``[study] comfort_goal`` may name and the peak (m/s²) each ends
        below; empty where the code gives a limit, not classes (a goal is then a number).
    goal_source : str
        How a goal's name starts ("HiVoSS" → "HiVoSS CL2").
    limit_inclusive : bool
        A peak equal to the code's own limit meets it (a limit), or not (a class's upper end).
    case_suffix : callable
        ``case_suffix(opts, kind, traffic_class)`` → what a case's name says after the
        kind (``""``: the bare kind): cases of two codes never share a folder.
    """

    name: str
    title: str
    kinds: tuple[str, ...]
    options: tuple[CodeOption, ...]
    verdict: Callable[[CodeOptions, float], dict]
    person: PersonModel | None = None
    crowd: CrowdModel | None = None
    goal_classes: tuple[tuple[str, float], ...] = ()
    goal_source: str = ""
    limit_inclusive: bool = True
    case_suffix: Callable[[CodeOptions, str, str | None], str] = field(default=lambda opts, kind, tc: opts.design_code)

    def __post_init__(self):
        if "free" not in self.kinds:
            raise ValueError(f"design code {self.name!r}: the kinds must include 'free'")
        if ("crowd" in self.kinds) != (self.crowd is not None):
            raise ValueError(f"design code {self.name!r}: a crowd kind needs a crowd model, and only then")
        if any(k not in ("free", "crowd") for k in self.kinds) and self.person is None:
            raise ValueError(f"design code {self.name!r}: person loads need a person model")
        names = {f for f in CodeOptions.__dataclass_fields__}
        unknown = [o.key for o in self.options if o.key not in names]
        if unknown:
            raise ValueError(f"design code {self.name!r}: options {unknown} are not CodeOptions fields")


def trapezoid(points, f_hz: float) -> float:
    """A piecewise-linear reduction over frequency, zero at and beyond its ends."""
    xs, ys = zip(*points)
    if f_hz <= xs[0] or f_hz >= xs[-1]:
        return 0.0
    return float(np.interp(f_hz, xs, ys))


def n_prime(n: float, area_m2: float, zeta: float) -> float:
    """The equivalent number of pedestrians per m² of n on the deck (HiVoSS and Sétra alike):
    10.8 √(ζ n)/S below 1 P/m², 1.85 √n/S from 1 P/m²."""
    return 10.8 * math.sqrt(zeta * n) / area_m2 if n / area_m2 < 1.0 else 1.85 * math.sqrt(n) / area_m2


def refuse_kind(code: str, kind: str, defined_by: tuple[str, ...]) -> ProblemError:
    return ProblemError(f"value {code!r} defines no {kind} load; {kind} loads are defined by {', '.join(defined_by)}",
                        key="design_code")
