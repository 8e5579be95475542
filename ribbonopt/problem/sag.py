"""The ribbon's sag under its own weight, from the parabola of a string: what bounds the
prestress a problem may declare, and where the equilibrium's Newton starts.

A string of span L and weight W under horizontal force H hangs as a parabola of sag
f = W L / (8 H); its arc is longer than the span by Δ = 8 f² / (3 L). The chain's
bearings are springs: they pull H = P + k Δ / 2 (prestress P, bearing stiffness k), so
H solves H = P + k W² L / (48 H²). A near-zero prestress is therefore not meaningless by
itself (the bearings carry the deck as it sags), but the sag it leads to must stay within
what the model describes.
"""

from __future__ import annotations

import math

__all__ = ["MAX_SAG_RATIO", "parabolic_tension_N", "minimum_prestress_N"]

#: The largest sag-to-span ratio a problem may lead to under the deck's own weight. At
#: f / L = 1/8 the ends of the parabola slope by 4 f / L = 0.5 rad (27 degrees), where the
#: small-angle geometry's cos θ = 1 - θ²/2 is 2 % off in 1 - cos θ; built stress ribbons hang
#: at 1/50 to 1/60 (the TU Berlin bridge at 1/62: 0.210 m on 13.04 m).
MAX_SAG_RATIO = 1.0 / 8.0


def parabolic_tension_N(weight_N: float, span_m: float, prestress_N: float, bearing_stiffness_N_per_m: float) -> float:
    """The horizontal force H of the sagged parabola: the root of
    H³ - P H² - k W² L / 48 = 0 (one positive root; Newton from above converges)."""
    c = bearing_stiffness_N_per_m * weight_N**2 * span_m / 48.0
    h = max(prestress_N, 0.0) + c ** (1.0 / 3.0)  # above the root: H ≤ P + c^(1/3)
    for _ in range(100):
        f = h**3 - prestress_N * h**2 - c
        step = f / (3 * h**2 - 2 * prestress_N * h)
        h -= step
        if abs(step) <= 1e-14 * h:
            break
    return h


def minimum_prestress_N(weight_N: float, span_m: float, bearing_stiffness_N_per_m: float,
                        max_sag_ratio: float = MAX_SAG_RATIO) -> float:
    """The least prestress for which the parabola's sag ratio W / (8 H) stays within
    ``max_sag_ratio`` (0 when the bearings alone hold it there)."""
    h = weight_N / (8.0 * max_sag_ratio)
    return max(0.0, h - bearing_stiffness_N_per_m * weight_N**2 * span_m / (48.0 * h**2))

