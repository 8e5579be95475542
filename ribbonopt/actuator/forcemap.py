"""Static force map of a pneumatic muscle, F(p, κ), tension only.

Both families are affine in the gauge pressure p (bar): F = α(κ) p + β(κ), with the
contraction κ in % of the nominal length. That makes the inverse (pressure for a wanted
force) explicit, and the exact linearisation of the force loop simple. Functions accept
floats, numpy arrays, or CasADi symbols (they use only arithmetic and ``exp``).

* ``SarosiMap``: F = (a p + b) e^{c κ} + d p κ + e p + f (Sárosi's empirical form).
* ``PhysicsMap``: F = 10⁵ p (A (1 - k ε)² - B), ε = κ/100, the Chou–Hannaford /
  Tondu–Lopez form with end correction k; A = 3 S / tan²α₀, B = S / sin²α₀ (m²),
  S = π r₀². Valid while k ε < 1 - √(B/A), beyond which the force is zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SarosiMap", "PhysicsMap", "ForceMap", "InverseResult", "clip_tension", "SAROSI_DMSP20"]


def _exp(x):
    import casadi as ca

    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return ca.exp(x)
    return np.exp(x)


def clip_tension(F):
    """Tension only: negative values of the smooth map become 0."""
    if isinstance(F, (float, int, np.ndarray, np.floating)):
        return np.maximum(F, 0.0)
    import casadi as ca

    return ca.fmax(F, 0)


@dataclass(frozen=True)
class InverseResult:
    pressure_bar: float
    reachable: bool
    reason: str = ""


class _AffineInPressure:
    """Shared behaviour of maps of the form F = α(κ) p + β(κ)."""

    def alpha(self, kappa_pct):  # pragma: no cover - abstract
        raise NotImplementedError

    def beta(self, kappa_pct):  # pragma: no cover - abstract
        raise NotImplementedError

    def dalpha(self, kappa_pct):  # pragma: no cover - abstract
        raise NotImplementedError

    def dbeta(self, kappa_pct):  # pragma: no cover - abstract
        raise NotImplementedError

    def smooth_force(self, p_bar, kappa_pct):
        """The map before clipping (N); may be negative."""
        return self.alpha(kappa_pct) * p_bar + self.beta(kappa_pct)

    def force(self, p_bar, kappa_pct):
        """Muscle tension (N) at gauge pressure ``p_bar`` and contraction ``kappa_pct``."""
        return clip_tension(self.smooth_force(p_bar, kappa_pct))

    def dF_dp(self, kappa_pct):
        """∂F/∂p (N/bar) of the smooth map."""
        return self.alpha(kappa_pct)

    def dF_dkappa(self, p_bar, kappa_pct):
        """∂F/∂κ (N per % contraction) of the smooth map."""
        return self.dalpha(kappa_pct) * p_bar + self.dbeta(kappa_pct)

    def max_contraction_pct(self, p_bar: float, hi: float = 60.0) -> float:
        """Contraction at which the force at ``p_bar`` falls to zero (bisection)."""
        f = lambda k: float(self.smooth_force(p_bar, k))
        lo = 0.0
        if f(lo) <= 0:
            return 0.0
        if f(hi) > 0:
            return hi
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if f(mid) > 0 else (lo, mid)
        return 0.5 * (lo + hi)

    def inverse(self, force_N: float, kappa_pct: float, p_max_bar: float) -> InverseResult:
        """Pressure that gives ``force_N`` at ``kappa_pct``, or why it cannot."""
        a, b = float(self.alpha(kappa_pct)), float(self.beta(kappa_pct))
        if force_N < 0:
            return InverseResult(0.0, False, f"a muscle cannot push ({force_N:.4g} N asked)")
        if a <= 0:
            return InverseResult(0.0, False, f"no pressure sensitivity at {kappa_pct:.3g} % contraction")
        p = (force_N - b) / a
        if p < 0:
            return InverseResult(0.0, False, f"{force_N:.4g} N is below the force at zero pressure ({b:.4g} N)")
        if p > p_max_bar:
            f_max = a * p_max_bar + b
            return InverseResult(p_max_bar, False,
                                 f"{force_N:.4g} N needs {p:.3g} bar; at most {f_max:.4g} N at {p_max_bar:g} bar")
        return InverseResult(float(p), True)


@dataclass(frozen=True)
class SarosiMap(_AffineInPressure):
    a: float
    b: float
    c: float
    d: float
    e: float
    f: float

    family = "sarosi"
    parameter_names = ("a", "b", "c", "d", "e", "f")

    def alpha(self, kappa_pct):
        return self.a * _exp(self.c * kappa_pct) + self.d * kappa_pct + self.e

    def beta(self, kappa_pct):
        return self.b * _exp(self.c * kappa_pct) + self.f

    def dalpha(self, kappa_pct):
        return self.a * self.c * _exp(self.c * kappa_pct) + self.d

    def dbeta(self, kappa_pct):
        return self.b * self.c * _exp(self.c * kappa_pct)

    @property
    def parameters(self) -> tuple[float, ...]:
        return (self.a, self.b, self.c, self.d, self.e, self.f)


@dataclass(frozen=True)
class PhysicsMap(_AffineInPressure):
    A_m2: float
    B_m2: float
    k: float

    family = "physics"
    parameter_names = ("A_m2", "B_m2", "k")

    def _shape(self, kappa_pct):
        return (1 - self.k * kappa_pct / 100) ** 2

    def alpha(self, kappa_pct):
        return 1e5 * (self.A_m2 * self._shape(kappa_pct) - self.B_m2)

    def beta(self, kappa_pct):
        return 0.0 * kappa_pct

    def dalpha(self, kappa_pct):
        return 1e5 * self.A_m2 * 2 * (1 - self.k * kappa_pct / 100) * (-self.k / 100)

    def dbeta(self, kappa_pct):
        return 0.0 * kappa_pct

    def force(self, p_bar, kappa_pct):
        # beyond the zero-force contraction (1-kε)² would rise again: keep it at zero
        eps_max = self.max_contraction_pct(1.0)
        F = clip_tension(self.smooth_force(p_bar, kappa_pct))
        if isinstance(F, np.ndarray) or isinstance(F, float):
            return np.where(np.asarray(kappa_pct) >= eps_max, 0.0, F)
        import casadi as ca

        return ca.if_else(kappa_pct >= eps_max, 0, F)

    def max_contraction_pct(self, p_bar: float = 1.0, hi: float = 60.0) -> float:
        return 100 * (1 - math.sqrt(self.B_m2 / self.A_m2)) / self.k

    @property
    def braid_angle_deg(self) -> float:
        """α₀ from A/B = 3 cos²α₀."""
        return math.degrees(math.acos(min(1.0, math.sqrt(self.A_m2 / (3 * self.B_m2)))))

    @property
    def effective_area_m2(self) -> float:
        return self.B_m2 * math.sin(math.radians(self.braid_angle_deg)) ** 2

    @property
    def parameters(self) -> tuple[float, ...]:
        return (self.A_m2, self.B_m2, self.k)


ForceMap = SarosiMap | PhysicsMap

#: Published Sárosi coefficients of the Festo DMSP-20 (p in bar, κ in %).
SAROSI_DMSP20 = SarosiMap(a=-4.0018, b=292.46, c=-0.32931, d=-9.3356, e=294.05, f=-280.50)
