"""A muscle pair on the bridge: one muscle per handrail side, pulling together."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.actuator.forcemap import PhysicsMap, SarosiMap
from ribbonopt.actuator.pneumatics import MuscleSpec

__all__ = ["MusclePair"]


@dataclass(frozen=True)
class MusclePair:
    """Pair tension = 2 × muscle tension (the plane model sees their sum).

    The muscles replace one handrail member, so a change of the handrail path length is
    a change of the muscle length: κ = κ₀ + 100 (ℓ(q₀) − ℓ(q)) / L₀.
    """

    force_map: SarosiMap | PhysicsMap
    muscle: MuscleSpec
    pretension_N: float  # pair, at the operating point
    operating_contraction_pct: float
    min_force_N: float  # per muscle

    def contraction_pct(self, handrail_length_m, handrail_length0_m):
        return self.operating_contraction_pct + 100 * (handrail_length0_m - handrail_length_m) / self.muscle.nominal_length_m

    def max_pair_force_N(self, kappa_pct=None) -> float:
        k = self.operating_contraction_pct if kappa_pct is None else kappa_pct
        return 2 * float(self.force_map.force(self.muscle.max_pressure_bar, k))

    def control_range_N(self) -> tuple[float, float]:
        """Available change of pair tension about the pre-tension: [2 F_min − F₀, 2 F_max − F₀]."""
        return 2 * self.min_force_N - self.pretension_N, self.max_pair_force_N() - self.pretension_N

    def check(self) -> list[str]:
        """Reasons this pair cannot work as configured (empty when it can)."""
        lo, hi = self.control_range_N()
        out = []
        if self.pretension_N < 2 * self.min_force_N:
            out.append(f"pre-tension {self.pretension_N:g} N is below twice the minimum muscle force "
                       f"({2 * self.min_force_N:g} N): the muscles would go slack")
        if hi <= 0:
            out.append(f"pre-tension {self.pretension_N:g} N exceeds what the pair can pull at "
                       f"{self.operating_contraction_pct:g} % contraction ({self.max_pair_force_N():.4g} N)")
        return out

    def pressure_bar(self, pair_force_N: float, kappa_pct: float | None = None) -> float:
        k = self.operating_contraction_pct if kappa_pct is None else kappa_pct
        return self.force_map.inverse(pair_force_N / 2, k, self.muscle.max_pressure_bar).pressure_bar

    def saturate(self, pair_force_N):
        lo, hi = 2 * self.min_force_N, self.max_pair_force_N()
        return np.clip(pair_force_N, lo, hi)
