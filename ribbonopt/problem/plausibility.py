"""Values that load but are far outside their physical range: a warning naming the key and
the likely slip (a unit, a fraction in a percent field), never a refusal, since an unusual
bridge may be meant.

* ``[bridge] prestress_N`` against the deck's weight: a stress ribbon under its own weight
  w = m g / L sags by s = w L² / (8 H) (the parabola of a cable; the plate chain's sag is
  within a few per cent of it). Built ribbons sag 1–3 % of their span (the TU Berlin deck
  1.3 %, 0.17 m on 13 m); outside 0.2–10 % the prestress is suspect. A value 1000× too
  small is kN typed as N, one 1000× too large N typed as mN or a misplaced exponent.
* ``[damping] ratios_percent``: structural damping of a footbridge is 0.1–5 % of critical
  (the paper's ribbon 0.04–0.81 %); a value under 0.01 is a fraction of critical typed
  into the percent field (0.0022 for 0.22 %).
"""

from __future__ import annotations

import logging

__all__ = ["plausibility_warnings", "warn_implausible", "SAG_RATIO_RANGE", "MIN_DAMPING_PERCENT"]

log = logging.getLogger(__name__)

#: Plausible midspan sag over span of a stress ribbon under its own weight.
SAG_RATIO_RANGE = (0.002, 0.10)
#: A structural damping ratio below this (in %) is taken for a fraction typed as a percentage.
MIN_DAMPING_PERCENT = 0.01


def _sag_ratio(mass_kg: float, g: float, prestress_N: float) -> float:
    return mass_kg * g / (8 * prestress_N)  # s / L with s = w L² / (8 H), w = m g / L


def plausibility_warnings(raw: dict, bridge, source: str) -> list[str]:
    """What looks like a slip in a loaded problem (``raw`` its TOML, ``bridge`` its BridgeSpec)."""
    out = []
    if bridge.kind != "plate_chain":
        return out + _modal_damping(raw, source)
    H, L, m, g = bridge.prestress_N, bridge.length_m, bridge.total_mass_kg, bridge.gravity_m_per_s2
    ratio = _sag_ratio(m, g, H)
    lo, hi = SAG_RATIO_RANGE
    if not lo <= ratio <= hi:
        guess = ""
        for factor, slip in ((1e3, "kN typed as N"), (1e-3, "mN typed as N, or an exponent too many")):
            if lo <= _sag_ratio(m, g, H * factor) <= hi:
                guess = f"; likely {slip}: {H * factor:.6g} N would sag {100 * _sag_ratio(m, g, H * factor):.2g} %"
        out.append(f"{source}: bridge.prestress_N = {H:g} N under the deck's {m * g / 1e3:.4g} kN would sag about "
                   f"{100 * ratio:.3g} % of the {L:.4g} m span (w L²/8H; built stress ribbons sag 1–3 %, this check "
                   f"{100 * lo:g}–{100 * hi:g} %){guess}")
    ratios = (raw.get("damping") or {}).get("ratios_percent") or []
    for i, v in enumerate(ratios):
        if isinstance(v, (int, float)) and 0 < v < MIN_DAMPING_PERCENT:
            out.append(f"{source}: damping.ratios_percent[{i}] = {v:g} % of critical is far below a footbridge's "
                       f"structural damping (0.1–5 %); likely a fraction typed as a percentage: {v:g} as a fraction "
                       f"is {100 * v:.3g} %")
    return out


def _modal_damping(raw: dict, source: str) -> list[str]:
    out = []
    for i, m in enumerate((raw.get("bridge") or {}).get("modes") or []):
        v = m.get("damping_percent") if isinstance(m, dict) else None
        if isinstance(v, (int, float)) and 0 < v < MIN_DAMPING_PERCENT:
            out.append(f"{source}: bridge.modes[{i}].damping_percent = {v:g} % of critical is far below a "
                       f"footbridge's structural damping (0.1–5 %); likely a fraction typed as a percentage")
    return out


def warn_implausible(problem) -> None:
    """Log each of :func:`plausibility_warnings` (the CLI shows them unless ``--quiet``)."""
    for w in plausibility_warnings(problem.raw, problem.bridge, problem.source_file):
        log.warning("%s", w)
