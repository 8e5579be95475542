"""The UK National Annex to BS EN 1991-2 (NA.2.44): groups of walkers and joggers and
crowds by bridge class A–D with the frequency weighting k(f) (Figure NA.8) and the
reduction γ (Figure NA.9); the limit a_lim = 1.0 k₁k₂k₃k₄ m/s² within 0.5–2.0 m/s²
(docs/simulate.md says whose digitisation of the figures, and its reading error)."""

from __future__ import annotations

import math

import numpy as np

from ribbonopt.codes.base import CodeOption, CodeOptions, CrowdLoad, DesignCode, PersonLoad
from ribbonopt.errors import ProblemError

__all__ = ["CODE", "UK_BRIDGE_CLASSES", "UK_F0_N", "UK_SPEED_M_PER_S", "uk_k_factor", "uk_gamma_group",
           "uk_gamma_crowd", "effective_span_m"]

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


def _person(opts: CodeOptions, kind: str, f_hz: float, weight_N: float, zeta: float,
            effective_span: float) -> PersonLoad:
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
                      {"design_code": opts.design_code, "bridge_class": opts.uk_bridge_class, "group_size": n,
                       "F0_N": UK_F0_N[kind], "k": k, "gamma": gamma, "log_decrement": delta,
                       "effective_span_m": effective_span, "amplitude_N": amp})


def _crowd(opts: CodeOptions, f_hz: float, area_m2: float, zeta: float, span_m: float,
           effective_span: float) -> CrowdLoad:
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
    return CrowdLoad(amp, n, {"design_code": opts.design_code, "bridge_class": cls, "density_per_m2": rho,
                              "persons": n, "k": k, "gamma": gamma, "lambda": lam, "log_decrement": delta,
                              "effective_span_m": effective_span})


def _verdict(opts: CodeOptions, peak_m_per_s2: float) -> dict:
    limit = float(np.clip(1.0 * math.prod(opts.uk_site_factors), 0.5, 2.0))
    ok = peak_m_per_s2 <= limit
    return {"design_code": opts.design_code, "class": "within a_lim" if ok else "above a_lim", "required": "a_lim",
            "limit_m_per_s2": limit, "passes": bool(ok)}


CODE = DesignCode("uk_na", "UK National Annex to BS EN 1991-2 (NA.2.44) loads and limit a_lim",
                  ("free", "walk", "run", "crowd"),
                  # Table NA.9 ranges k1 0.6–1.6, k2 0.7–1.6, k3 0.7–1.1; k4 (exposure) is the designer's
                  (CodeOption("uk_bridge_class", tuple(UK_BRIDGE_CLASSES)),
                   CodeOption("uk_site_factors", length=4, maximum=2.0)),
                  _verdict, _person, _crowd, goal_source="UK NA",
                  case_suffix=lambda opts, kind, tc: f"uk_na_{opts.uk_bridge_class}")
