"""Young (2001): four walking harmonics with frequency-dependent Fourier coefficients; a
load model only, judged against EN 1990 Annex A2's 0.7 m/s² (docs/simulate.md)."""

from __future__ import annotations

from ribbonopt.codes.base import CodeOption, CodeOptions, DesignCode, PersonLoad
from ribbonopt.errors import ProblemError

__all__ = ["CODE", "YOUNG_PACING_HZ", "YOUNG_COEFFICIENTS", "EN1990_LIMIT_M_PER_S2", "young_alpha"]

#: α_h = a + b f_h (f_h = h × pacing, Hz): mean and design values; α₁ = b (f − 0.95) capped.
_YOUNG = {"mean": ((0.37, 0.5), (0.054, 0.0044), (0.026, 0.0050), (0.010, 0.0051)),
          "design": ((0.41, 0.56), (0.069, 0.0056), (0.033, 0.0064), (0.013, 0.0065))}
YOUNG_PACING_HZ = (1.0, 2.8)

YOUNG_COEFFICIENTS = tuple(_YOUNG)

EN1990_LIMIT_M_PER_S2 = 0.7  # EN 1990 Annex A2, A2.4.3.2: vertical, any part of the deck


def young_alpha(harmonic: int, f_harmonic_hz: float, values: str = "mean") -> float:
    """Young's Fourier coefficient of harmonic h (1–4) at its frequency f_h = h × pacing."""
    a, b = _YOUNG[values][harmonic - 1]
    if harmonic == 1:
        return float(min(a * (f_harmonic_hz - 0.95), b))
    return float(a + b * f_harmonic_hz)


def _person(opts: CodeOptions, kind: str, f_hz: float, weight_N: float, zeta: float,
            effective_span: float) -> PersonLoad:
    lo, hi = YOUNG_PACING_HZ
    if not lo <= f_hz <= hi:
        raise ProblemError(f"value {f_hz:g} Hz is outside Young's walking range {lo:g} to {hi:g} Hz",
                           key="pacing_hz")
    alphas = tuple(young_alpha(h, h * f_hz, opts.young_coefficients) for h in range(1, 5))
    return PersonLoad(tuple((h, a * weight_N, 0.0) for h, a in zip(range(1, 5), alphas)), None, 1,
                      {"design_code": opts.design_code, "coefficients": opts.young_coefficients, "alpha": alphas,
                       "weight_N": weight_N})


def _verdict(opts: CodeOptions, peak_m_per_s2: float) -> dict:
    ok = peak_m_per_s2 <= EN1990_LIMIT_M_PER_S2
    return {"design_code": opts.design_code, "class": "within EN 1990" if ok else "above EN 1990",
            "required": "EN 1990 A2.4.3.2", "limit_m_per_s2": EN1990_LIMIT_M_PER_S2, "passes": bool(ok)}


CODE = DesignCode("young", "Young (2001) walking loads, EN 1990 Annex A2 limit", ("free", "walk"),
                  (CodeOption("young_coefficients", YOUNG_COEFFICIENTS),), _verdict, _person,
                  case_suffix=lambda opts, kind, tc: f"young_{opts.young_coefficients}")
