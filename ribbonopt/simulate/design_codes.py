"""Pedestrian loads and comfort verdicts by named design code.

The problem's ``[simulation] design_code`` names one of :data:`DESIGN_CODES`; the load
of each kind (walk, run, crowd) and the verdict on a peak acceleration then follow that
code. Sources, and the figures taken from each, are in docs/simulate.md:

* ``bachmann_ammann``: Bachmann & Ammann (1987), the Fourier series of one walker,
  runner or jumper with fixed load factors; crowds and verdicts as HiVoSS. The default,
  and the load model of the source paper's time.
* ``hivoss``: HiVoSS (2008), Design of Footbridges Guideline: one harmonic per person,
  P = 280 N times the frequency reduction ψ(f); crowds TC1–TC5 through the equivalent
  number n′; comfort classes CL1–CL4.
* ``setra``: Sétra (2006): crowd cases by footbridge class I–III (case 1, 2 and the
  second-harmonic case 3), ψ over the code's frequency ranges; comfort levels.
* ``uk_na``: the UK National Annex to BS EN 1991-2 (NA.2.44): groups of walkers and
  joggers and crowds by bridge class A–D with the frequency weighting k(f) (Figure NA.8)
  and the reduction γ (Figure NA.9); the limit a_lim = 1.0 k₁k₂k₃k₄ m/s² within
  0.5–2.0 m/s².
* ``young``: Young (2001): four walking harmonics with frequency-dependent Fourier
  coefficients; a load model only, judged against EN 1990 Annex A2's 0.7 m/s².

A code that defines no load of a kind refuses it with the codes that do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.problem.schema import DESIGN_CODES, CodeOptions

__all__ = ["DESIGN_CODES", "hivoss_class", "CodeOptions", "PersonLoad", "CrowdLoad", "person_load", "crowd_load",
           "verdict", "CODE_KINDS", "CODE_TITLES", "hivoss_psi", "setra_psi", "uk_k_factor", "uk_gamma_group", "uk_gamma_crowd", "young_alpha",
           "equivalent_pedestrians", "effective_span_m", "TRAFFIC_CLASSES", "SETRA_CLASSES", "UK_BRIDGE_CLASSES",
           "COMFORT_LIMITS_M_PER_S2", "SETRA_LEVELS_M_PER_S2", "EN1990_LIMIT_M_PER_S2", "BACHMANN_DLF"]

# --- Bachmann & Ammann -------------------------------------------------------------------
#: Vertical load factors of harmonics 1–3, and their phases (rad).
BACHMANN_DLF = {"walk": (0.4, 0.1, 0.1), "run": (1.6, 0.7, 0.2), "jump": (1.8, 1.3, 0.7)}
BACHMANN_PHASES = (0.0, math.pi / 2, math.pi / 2)

# --- HiVoSS ------------------------------------------------------------------------------
HIVOSS_P_N = 280.0
#: Traffic classes: persons on the deck (TC1) or density (P/m²).
TRAFFIC_CLASSES = {"TC1": ("persons", 15.0), "TC2": ("density", 0.2), "TC3": ("density", 0.5),
                   "TC4": ("density", 1.0), "TC5": ("density", 1.5)}
#: Comfort classes by peak vertical acceleration (m/s²): CL1 < 0.5 ≤ CL2 < 1.0 ≤ CL3 < 2.5 ≤ CL4.
COMFORT_LIMITS_M_PER_S2 = (("CL1", 0.5), ("CL2", 1.0), ("CL3", 2.5), ("CL4", float("inf")))
_HIVOSS_PSI = ((1.25, 0.0), (1.7, 1.0), (2.1, 1.0), (2.3, 0.0), (2.5, 0.0), (3.4, 0.25), (4.2, 0.25), (4.6, 0.0))

# --- Sétra -------------------------------------------------------------------------------
#: Footbridge classes: crowd density (P/m²) and whether the very-dense case 2 applies.
SETRA_CLASSES = {"I": 1.0, "II": 0.8, "III": 0.5}
SETRA_P1_N, SETRA_P2_N = 280.0, 70.0  # first harmonic (cases 1, 2); second harmonic (case 3)
_SETRA_PSI1 = ((1.0, 0.0), (1.7, 1.0), (2.1, 1.0), (2.6, 0.0))
_SETRA_PSI2 = ((2.6, 0.0), (3.4, 1.0), (4.2, 1.0), (5.0, 0.0))
#: Comfort levels by peak vertical acceleration (m/s²); above 'minimum': unacceptable.
SETRA_LEVELS_M_PER_S2 = (("maximum", 0.5), ("mean", 1.0), ("minimum", 2.5), ("unacceptable", float("inf")))

# --- UK National Annex to BS EN 1991-2 ------------------------------------------------------
#: Table NA.7: walkers in a group, joggers in a group, crowd density (P/m²).
UK_BRIDGE_CLASSES = {"A": (2, 0, 0.0), "B": (4, 1, 0.4), "C": (8, 2, 0.8), "D": (16, 4, 1.5)}
#: Table NA.8: force amplitude F₀ (N) and speed (m/s).
UK_F0_N = {"walk": 280.0, "run": 910.0}
UK_SPEED_M_PER_S = {"walk": 1.7, "run": 3.0}
#: Figure NA.8, k(f) read off every 0.2 Hz (walkers, joggers); a graph in the standard,
#: so these are a digitisation (docs/simulate.md says whose, and its reading error).
_UK_K_F = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.7, 1.8, 2.0, 2.1, 2.2, 2.4, 2.6, 2.8, 3.0, 3.2, 3.4, 3.6, 3.8,
           4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 8.0, 9.0)
_UK_K = {"walk": (0.0, 0.0, 0.01, 0.03, 0.08, 0.24, 0.44, 0.72, 0.93, 0.98, 1.0, 0.997, 0.97, 0.9, 0.65, 0.4, 0.25, 0.28,
                  0.32, 0.34, 0.36, 0.36, 0.35, 0.28, 0.18, 0.13, 0.115, 0.098, 0.08, 0.02, 0.0),
         "run": (0.0, 0.0, 0.0, 0.0, 0.0, 0.01, 0.04, 0.15, 0.3, 0.45, 0.55, 0.87, 1.01, 1.11, 1.16, 1.12, 0.93, 0.64,
                 0.36, 0.16, 0.1, 0.13, 0.16, 0.21, 0.22, 0.18, 0.11, 0.04, 0.03, 0.02, 0.0)}
#: Figure NA.9, γ for groups over log decrement δ (rows, 0 to 0.2 by 0.02) and effective
#: span S_eff (columns, m); a digitisation as k(f).
_UK_GAMMA_DELTA = tuple(0.02 * i for i in range(11))
_UK_GAMMA_SEFF_M = (10.0, 12.0, 15.0, 20.0, 30.0, 40.0, 60.0, 100.0, 200.0, 300.0)
_UK_GAMMA = (
    (0.680, 0.435, 0.315, 0.245, 0.200, 0.135, 0.100, 0.062, 0.048, 0.030),
    (0.692, 0.462, 0.345, 0.283, 0.240, 0.180, 0.150, 0.117, 0.103, 0.093),
    (0.705, 0.488, 0.380, 0.320, 0.280, 0.225, 0.200, 0.175, 0.163, 0.155),
    (0.716, 0.512, 0.410, 0.350, 0.315, 0.267, 0.248, 0.230, 0.218, 0.215),
    (0.728, 0.535, 0.437, 0.382, 0.352, 0.310, 0.292, 0.277, 0.270, 0.268),
    (0.738, 0.556, 0.465, 0.415, 0.385, 0.350, 0.335, 0.322, 0.320, 0.320),
    (0.746, 0.577, 0.492, 0.445, 0.420, 0.390, 0.375, 0.367, 0.366, 0.366),
    (0.755, 0.597, 0.518, 0.473, 0.451, 0.426, 0.415, 0.408, 0.408, 0.408),
    (0.763, 0.614, 0.540, 0.503, 0.482, 0.460, 0.450, 0.445, 0.445, 0.445),
    (0.774, 0.632, 0.565, 0.530, 0.513, 0.496, 0.485, 0.480, 0.480, 0.480),
    (0.783, 0.645, 0.585, 0.555, 0.540, 0.530, 0.520, 0.513, 0.513, 0.513),
)
UK_CROWD_GAMMA_AT_DELTA_02 = 0.23  # Figure NA.9's crowd line is straight through 0

# --- Young 2001 --------------------------------------------------------------------------
#: α_h = a + b f_h (f_h = h × pacing, Hz): mean and design values; α₁ = b (f − 0.95) capped.
_YOUNG = {"mean": ((0.37, 0.5), (0.054, 0.0044), (0.026, 0.0050), (0.010, 0.0051)),
          "design": ((0.41, 0.56), (0.069, 0.0056), (0.033, 0.0064), (0.013, 0.0065))}
YOUNG_PACING_HZ = (1.0, 2.8)

EN1990_LIMIT_M_PER_S2 = 0.7  # EN 1990 Annex A2, A2.4.3.2: vertical, any part of the deck

#: What each code is, in a report's words: whose loads, whose verdicts.
CODE_TITLES = {"bachmann_ammann": "Bachmann & Ammann (1987) loads, HiVoSS (2008) comfort classes",
               "hivoss": "HiVoSS (2008) loads and comfort classes",
               "setra": "Sétra (2006) crowd cases and comfort levels",
               "uk_na": "UK National Annex to BS EN 1991-2 (NA.2.44) loads and limit a_lim",
               "young": "Young (2001) walking loads, EN 1990 Annex A2 limit"}

#: The load kinds each code defines ('free' is no load and always there).
CODE_KINDS = {"bachmann_ammann": ("free", "walk", "run", "jump", "crowd"), "hivoss": ("free", "walk", "crowd"),
              "setra": ("free", "crowd"), "uk_na": ("free", "walk", "run", "crowd"), "young": ("free", "walk")}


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


def _trapezoid(points, f_hz: float) -> float:
    xs, ys = zip(*points)
    if f_hz <= xs[0] or f_hz >= xs[-1]:
        return 0.0
    return float(np.interp(f_hz, xs, ys))


def hivoss_class(peak_m_per_s2: float) -> str:
    """The HiVoSS comfort class CL1–CL4 of a peak vertical acceleration."""
    return next(n for n, lim in COMFORT_LIMITS_M_PER_S2 if peak_m_per_s2 < lim)


def hivoss_psi(f_hz: float) -> float:
    """HiVoSS reduction coefficient ψ (vertical) at the load frequency f."""
    return _trapezoid(_HIVOSS_PSI, f_hz)


def setra_psi(f_hz: float) -> tuple[float, int]:
    """Sétra's ψ at f and the harmonic it belongs to: 1 (cases 1, 2) up to 2.6 Hz, 2 (case 3) above."""
    return (_trapezoid(_SETRA_PSI1, f_hz), 1) if f_hz <= 2.6 else (_trapezoid(_SETRA_PSI2, f_hz), 2)


def uk_k_factor(f_hz: float, kind: str = "walk") -> float:
    """k(f) of Figure NA.8 for walkers ('walk') or joggers ('run'), linear between the readings."""
    return float(np.interp(f_hz, _UK_K_F, _UK_K[kind], left=0.0, right=0.0))


def uk_gamma_group(log_decrement: float, effective_span_m: float) -> float:
    """γ of Figure NA.9 for groups, bilinear in (δ, S_eff); outside the figure the edge value
    (δ > 0.2 or S_eff > 300 m), and S_eff < 10 m reads at 10 m (the figure's first curve)."""
    d = float(np.clip(log_decrement, 0.0, _UK_GAMMA_DELTA[-1]))
    s = float(np.clip(effective_span_m, _UK_GAMMA_SEFF_M[0], _UK_GAMMA_SEFF_M[-1]))
    by_span = [float(np.interp(s, _UK_GAMMA_SEFF_M, row)) for row in _UK_GAMMA]
    return float(np.interp(d, _UK_GAMMA_DELTA, by_span))


def uk_gamma_crowd(log_decrement: float) -> float:
    """γ of Figure NA.9 for crowds (a straight line, 0.23 at δ = 0.2; held beyond)."""
    return UK_CROWD_GAMMA_AT_DELTA_02 * float(np.clip(log_decrement, 0.0, 0.2)) / 0.2


def young_alpha(harmonic: int, f_harmonic_hz: float, values: str = "mean") -> float:
    """Young's Fourier coefficient of harmonic h (1–4) at its frequency f_h = h × pacing."""
    a, b = _YOUNG[values][harmonic - 1]
    if harmonic == 1:
        return float(min(a * (f_harmonic_hz - 0.95), b))
    return float(a + b * f_harmonic_hz)


def equivalent_pedestrians(traffic_class: str, area_m2: float, zeta: float) -> tuple[float, float]:
    """(persons on the deck n, equivalent number per m² n′) of a HiVoSS traffic class."""
    kind, v = TRAFFIC_CLASSES[traffic_class]
    n = v if kind == "persons" else v * area_m2
    return n, _n_prime(n, area_m2, zeta)


def _n_prime(n: float, area_m2: float, zeta: float) -> float:
    # HiVoSS and Sétra alike: 10.8 √(ζ n)/S below 1 P/m², 1.85 √n/S from 1 P/m²
    return 10.8 * math.sqrt(zeta * n) / area_m2 if n / area_m2 < 1.0 else 1.85 * math.sqrt(n) / area_m2


def effective_span_m(mode_deck_shape: np.ndarray, positions_m: np.ndarray) -> float:
    """The UK NA's S_eff of a mode: the longest stretch of the deck over which it keeps one sign."""
    s = np.sign(mode_deck_shape)
    best, start = 0.0, 0
    for i in range(1, s.size + 1):
        if i == s.size or s[i] != s[start]:
            best = max(best, float(positions_m[i - 1] - positions_m[start]))
            start = i
    dx = float(positions_m[1] - positions_m[0]) if positions_m.size > 1 else 0.0
    return best + dx  # positions are cell centres: each stretch is one cell longer


def _refuse(code: str, kind: str) -> ProblemError:
    which = ", ".join(c for c in DESIGN_CODES if kind in CODE_KINDS[c])
    return ProblemError(f"value {code!r} defines no {kind} load; {kind} loads are defined by {which}",
                        key="design_code")


def person_load(opts: CodeOptions, kind: str, f_hz: float, weight_N: float, *, zeta: float,
                effective_span: float) -> PersonLoad:
    """The load of one walker or runner (or the code's group of them) at pacing f."""
    code = opts.code
    if kind not in CODE_KINDS[code]:
        raise _refuse(code, kind)
    if code == "bachmann_ammann":
        dlf = BACHMANN_DLF[kind]
        return PersonLoad(tuple((i + 1, a * weight_N, BACHMANN_PHASES[i]) for i, a in enumerate(dlf)), None, 1,
                          {"design_code": code, "dlf": dlf, "weight_N": weight_N})
    if code == "hivoss":
        psi = hivoss_psi(f_hz)
        return PersonLoad(((1, HIVOSS_P_N * psi, -math.pi / 2),), None, 1,
                          {"design_code": code, "P_N": HIVOSS_P_N, "psi": psi})
    if code == "uk_na":
        n_walk, n_jog, _ = UK_BRIDGE_CLASSES[opts.uk_bridge_class]
        n = n_walk if kind == "walk" else n_jog
        if n == 0:
            raise ProblemError(f"value {opts.uk_bridge_class!r} has no joggers (Table NA.7); joggers are "
                               "defined for bridge classes B, C and D", key="uk_bridge_class")
        k = uk_k_factor(f_hz, kind)
        delta = 2 * math.pi * zeta
        gamma = uk_gamma_group(delta, effective_span)
        amp = UK_F0_N[kind] * k * math.sqrt(1 + gamma * (n - 1))
        return PersonLoad(((1, amp, 0.0),), UK_SPEED_M_PER_S[kind], n,
                          {"design_code": code, "bridge_class": opts.uk_bridge_class, "group_size": n,
                           "F0_N": UK_F0_N[kind], "k": k, "gamma": gamma, "log_decrement": delta,
                           "effective_span_m": effective_span, "amplitude_N": amp})
    if code == "young":
        lo, hi = YOUNG_PACING_HZ
        if not lo <= f_hz <= hi:
            raise ProblemError(f"value {f_hz:g} Hz is outside Young's walking range {lo:g} to {hi:g} Hz",
                               key="pacing_hz")
        alphas = tuple(young_alpha(h, h * f_hz, opts.young_values) for h in range(1, 5))
        return PersonLoad(tuple((h, a * weight_N, 0.0) for h, a in zip(range(1, 5), alphas)), None, 1,
                          {"design_code": code, "coefficients": opts.young_values, "alpha": alphas,
                           "weight_N": weight_N})
    raise _refuse(code, kind)


def crowd_load(opts: CodeOptions, f_hz: float, *, area_m2: float, zeta: float, span_m: float,
               effective_span: float) -> CrowdLoad:
    """The crowd of the code's class at load frequency f, as a load per m² of deck."""
    code = opts.code
    if code in ("bachmann_ammann", "hivoss"):
        tc = opts.hivoss_traffic_class
        n, n_eq = equivalent_pedestrians(tc, area_m2, zeta)
        psi = hivoss_psi(f_hz)
        return CrowdLoad(HIVOSS_P_N * n_eq * psi, n, {"design_code": code, "traffic_class": tc, "persons": n,
                                                      "equivalent_per_m2": n_eq, "psi": psi, "P_N": HIVOSS_P_N})
    if code == "setra":
        cls = opts.setra_class
        d = SETRA_CLASSES[cls]
        n = d * area_m2
        psi, harmonic = setra_psi(f_hz)
        case = {1: 2 if cls == "I" else 1, 2: 3}[harmonic]
        if harmonic == 2 and cls == "III":
            psi, case = 0.0, None  # Sétra asks no second-harmonic case of a class III footbridge
        n_eq = _n_prime(n, area_m2, zeta)
        p = SETRA_P1_N if harmonic == 1 else SETRA_P2_N
        return CrowdLoad(p * n_eq * psi, n, {"design_code": code, "footbridge_class": cls, "case": case,
                                             "density_per_m2": d, "persons": n, "equivalent_per_m2": n_eq,
                                             "psi": psi, "P_N": p})
    if code == "uk_na":
        cls = opts.uk_bridge_class
        rho = UK_BRIDGE_CLASSES[cls][2]
        if rho == 0:
            raise ProblemError(f"value {cls!r} has no crowd (Table NA.7: density 0); crowds are defined for "
                               "bridge classes B, C and D", key="uk_bridge_class")
        n = rho * area_m2
        k = uk_k_factor(f_hz, "walk")
        delta = 2 * math.pi * zeta
        gamma = uk_gamma_crowd(delta)
        lam = 0.634 * effective_span / span_m
        amp = 1.8 * (UK_F0_N["walk"] / area_m2) * k * math.sqrt(gamma * n / lam)
        return CrowdLoad(amp, n, {"design_code": code, "bridge_class": cls, "density_per_m2": rho, "persons": n,
                                  "k": k, "gamma": gamma, "lambda": lam, "log_decrement": delta,
                                  "effective_span_m": effective_span})
    raise _refuse(code, "crowd")


def verdict(opts: CodeOptions, peak_m_per_s2: float) -> dict:
    """The code's class of a peak vertical acceleration, its limit and whether it is met."""
    code = opts.code
    if code in ("bachmann_ammann", "hivoss"):
        limit = dict(COMFORT_LIMITS_M_PER_S2)[opts.hivoss_required_class]
        return {"design_code": code, "class": hivoss_class(peak_m_per_s2), "required": opts.hivoss_required_class, "limit_m_per_s2": limit,
                "passes": bool(peak_m_per_s2 < limit)}
    if code == "setra":
        cls = next(n for n, lim in SETRA_LEVELS_M_PER_S2 if peak_m_per_s2 < lim)
        limit = dict(SETRA_LEVELS_M_PER_S2)[opts.setra_required_comfort]
        return {"design_code": code, "class": cls, "required": opts.setra_required_comfort, "limit_m_per_s2": limit,
                "passes": bool(peak_m_per_s2 < limit)}
    if code == "uk_na":
        limit = float(np.clip(1.0 * math.prod(opts.uk_site_factors), 0.5, 2.0))
        ok = peak_m_per_s2 <= limit
        return {"design_code": code, "class": "within a_lim" if ok else "above a_lim", "required": "a_lim",
                "limit_m_per_s2": limit, "passes": bool(ok)}
    ok = peak_m_per_s2 <= EN1990_LIMIT_M_PER_S2
    return {"design_code": code, "class": "within EN 1990" if ok else "above EN 1990", "required": "EN 1990 A2.4.3.2",
            "limit_m_per_s2": EN1990_LIMIT_M_PER_S2, "passes": bool(ok)}
