"""HiVoSS (2008), Design of Footbridges Guideline: one harmonic per person, P = 280 N times
the frequency reduction ψ(f); crowds TC1–TC5 through the equivalent number n′; comfort
classes CL1–CL4 (figures and sources: docs/simulate.md)."""

from __future__ import annotations

import math

from ribbonopt.codes.base import CodeOption, CodeOptions, CrowdLoad, DesignCode, PersonLoad, n_prime, trapezoid

__all__ = ["CODE", "HIVOSS_P_N", "TRAFFIC_CLASSES", "COMFORT_LIMITS_M_PER_S2", "HIVOSS_COMFORT_CLASSES", "OPTIONS",
           "hivoss_class", "hivoss_psi", "equivalent_pedestrians", "hivoss_crowd", "hivoss_verdict"]

HIVOSS_P_N = 280.0
#: Traffic classes: persons on the deck (TC1) or density (P/m²).
TRAFFIC_CLASSES = {"TC1": ("persons", 15.0), "TC2": ("density", 0.2), "TC3": ("density", 0.5),
                   "TC4": ("density", 1.0), "TC5": ("density", 1.5)}
#: Comfort classes by peak vertical acceleration (m/s²): CL1 < 0.5 ≤ CL2 < 1.0 ≤ CL3 < 2.5 ≤ CL4.
COMFORT_LIMITS_M_PER_S2 = (("CL1", 0.5), ("CL2", 1.0), ("CL3", 2.5), ("CL4", float("inf")))
#: The classes a requirement may name; CL4 is 'unacceptable'.
HIVOSS_COMFORT_CLASSES = tuple(n for n, _ in COMFORT_LIMITS_M_PER_S2[:-1])
_HIVOSS_PSI = ((1.25, 0.0), (1.7, 1.0), (2.1, 1.0), (2.3, 0.0), (2.5, 0.0), (3.4, 0.25), (4.2, 0.25), (4.6, 0.0))

#: What HiVoSS reads from ``[simulation]`` (Bachmann & Ammann's crowds and verdicts too).
OPTIONS = (CodeOption("hivoss_traffic_class", tuple(TRAFFIC_CLASSES)),
           CodeOption("hivoss_required_class", HIVOSS_COMFORT_CLASSES))


def hivoss_class(peak_m_per_s2: float) -> str:
    """The HiVoSS comfort class CL1–CL4 of a peak vertical acceleration."""
    return next(n for n, lim in COMFORT_LIMITS_M_PER_S2 if peak_m_per_s2 < lim)


def hivoss_psi(f_hz: float) -> float:
    """HiVoSS reduction coefficient ψ (vertical) at the load frequency f."""
    return trapezoid(_HIVOSS_PSI, f_hz)


def equivalent_pedestrians(traffic_class: str, area_m2: float, zeta: float) -> tuple[float, float]:
    """(persons on the deck n, equivalent number per m² n′) of a HiVoSS traffic class."""
    kind, v = TRAFFIC_CLASSES[traffic_class]
    n = v if kind == "persons" else v * area_m2
    return n, n_prime(n, area_m2, zeta)


def _person(opts: CodeOptions, kind: str, f_hz: float, weight_N: float, zeta: float,
            effective_span: float) -> PersonLoad:
    psi = hivoss_psi(f_hz)
    return PersonLoad(((1, HIVOSS_P_N * psi, -math.pi / 2),), None, 1,
                      {"design_code": opts.design_code, "P_N": HIVOSS_P_N, "psi": psi})


def hivoss_crowd(opts: CodeOptions, f_hz: float, area_m2: float, zeta: float, span_m: float,
                 effective_span: float) -> CrowdLoad:
    """The crowd of the problem's HiVoSS traffic class at load frequency f, per m² of deck."""
    tc = opts.hivoss_traffic_class
    n, n_eq = equivalent_pedestrians(tc, area_m2, zeta)
    psi = hivoss_psi(f_hz)
    return CrowdLoad(HIVOSS_P_N * n_eq * psi, n, {"design_code": opts.design_code, "traffic_class": tc, "persons": n,
                                                  "equivalent_per_m2": n_eq, "psi": psi, "P_N": HIVOSS_P_N})


def hivoss_verdict(opts: CodeOptions, peak_m_per_s2: float) -> dict:
    """The HiVoSS comfort class of a peak and whether it meets the required class."""
    limit = dict(COMFORT_LIMITS_M_PER_S2)[opts.hivoss_required_class]
    return {"design_code": opts.design_code, "class": hivoss_class(peak_m_per_s2),
            "required": opts.hivoss_required_class, "limit_m_per_s2": limit, "passes": bool(peak_m_per_s2 < limit)}


def _suffix(opts: CodeOptions, kind: str, traffic_class: str | None) -> str:
    """A HiVoSS crowd is named by its traffic class (crowd_TC3), a walker by the code."""
    return traffic_class or opts.hivoss_traffic_class if kind == "crowd" else opts.design_code


CODE = DesignCode("hivoss", "HiVoSS (2008) loads and comfort classes", ("free", "walk", "crowd"), OPTIONS,
                  hivoss_verdict, _person, hivoss_crowd, goal_classes=COMFORT_LIMITS_M_PER_S2[:-1],
                  goal_source="HiVoSS", limit_inclusive=False, case_suffix=_suffix)
