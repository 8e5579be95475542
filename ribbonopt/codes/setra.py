"""Sétra (2006): crowd cases by footbridge class I–III (case 1, 2 and the second-harmonic
case 3), ψ over the code's frequency ranges; comfort levels (docs/simulate.md)."""

from __future__ import annotations

from ribbonopt.codes.base import CodeOption, CodeOptions, CrowdLoad, DesignCode, n_prime, trapezoid

__all__ = ["CODE", "SETRA_CLASSES", "SETRA_LEVELS_M_PER_S2", "SETRA_COMFORT_LEVELS", "setra_psi"]

#: Footbridge classes and their crowd density (P/m²); class IV needs no calculation.
SETRA_CLASSES = {"I": 1.0, "II": 0.8, "III": 0.5}
SETRA_P1_N, SETRA_P2_N = 280.0, 70.0  # first harmonic (cases 1, 2); second harmonic (case 3)
_SETRA_PSI1 = ((1.0, 0.0), (1.7, 1.0), (2.1, 1.0), (2.6, 0.0))
_SETRA_PSI2 = ((2.6, 0.0), (3.4, 1.0), (4.2, 1.0), (5.0, 0.0))
#: Comfort levels by peak vertical acceleration (m/s²); above 'minimum': unacceptable.
SETRA_LEVELS_M_PER_S2 = (("maximum", 0.5), ("mean", 1.0), ("minimum", 2.5), ("unacceptable", float("inf")))
SETRA_COMFORT_LEVELS = tuple(n for n, _ in SETRA_LEVELS_M_PER_S2[:-1])


def setra_psi(f_hz: float) -> tuple[float, int]:
    """Sétra's ψ at f and the harmonic it belongs to: 1 (cases 1, 2) up to 2.6 Hz, 2 (case 3) above."""
    return (trapezoid(_SETRA_PSI1, f_hz), 1) if f_hz <= 2.6 else (trapezoid(_SETRA_PSI2, f_hz), 2)


def _crowd(opts: CodeOptions, f_hz: float, area_m2: float, zeta: float, span_m: float,
           effective_span: float) -> CrowdLoad:
    cls = opts.setra_class
    d = SETRA_CLASSES[cls]
    n = d * area_m2
    psi, harmonic = setra_psi(f_hz)
    case = {1: 2 if cls == "I" else 1, 2: 3}[harmonic]
    if harmonic == 2 and cls == "III":
        psi, case = 0.0, None  # Sétra asks no second-harmonic case of a class III footbridge
    n_eq = n_prime(n, area_m2, zeta)
    p = SETRA_P1_N if harmonic == 1 else SETRA_P2_N
    return CrowdLoad(p * n_eq * psi, n, {"design_code": opts.design_code, "footbridge_class": cls, "case": case,
                                         "density_per_m2": d, "persons": n, "equivalent_per_m2": n_eq,
                                         "psi": psi, "P_N": p})


def _verdict(opts: CodeOptions, peak_m_per_s2: float) -> dict:
    cls = next(n for n, lim in SETRA_LEVELS_M_PER_S2 if peak_m_per_s2 < lim)
    limit = dict(SETRA_LEVELS_M_PER_S2)[opts.setra_required_comfort]
    return {"design_code": opts.design_code, "class": cls, "required": opts.setra_required_comfort,
            "limit_m_per_s2": limit, "passes": bool(peak_m_per_s2 < limit)}


CODE = DesignCode("setra", "Sétra (2006) crowd cases and comfort levels", ("free", "crowd"),
                  (CodeOption("setra_class", tuple(SETRA_CLASSES)),
                   CodeOption("setra_required_comfort", SETRA_COMFORT_LEVELS)),
                  _verdict, None, _crowd, goal_classes=SETRA_LEVELS_M_PER_S2[:-1], goal_source="Sétra",
                  limit_inclusive=False, case_suffix=lambda opts, kind, tc: f"setra_{opts.setra_class}" if kind == "crowd" else "setra")
