"""The sagged operating point: minimum of the total potential, by damped Newton."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.model.chain import PlateChain

__all__ = ["OperatingPoint", "operating_point", "EquilibriumError"]


class EquilibriumError(RuntimeError):
    """Newton did not find the static equilibrium."""


@dataclass(frozen=True)
class OperatingPoint:
    """Static equilibrium under dead load, pedestrians and actuator pre-tension.

    Attributes
    ----------
    q : joint heights (m), shape (N-1,); negative = sag.
    u : actuator tensions held there (N).
    p, m_ped : the parameters and pedestrian moments it was solved for.
    midspan_sag_m : downward deflection at midspan (m, positive down).
    horizontal_force_N : bearing force P + k Δ/2 in the sagged state.
    shortening_m : horizontal shortening Δ of the chain.
    iterations, residual_N : Newton statistics.
    """

    q: np.ndarray
    u: np.ndarray
    p: np.ndarray
    m_ped: np.ndarray
    midspan_sag_m: float
    horizontal_force_N: float
    shortening_m: float
    iterations: int
    residual_N: float


def _initial_guess(chain: PlateChain, p: np.ndarray, m_ped: np.ndarray) -> np.ndarray:
    """Parabolic sag of a string under its weight (m), at the horizontal force the prestress
    and the stretched bearings give together: from the prestress alone, a small prestress
    started Newton metres (at 1 mN, 10⁷ m) from the equilibrium."""
    from ribbonopt.problem.sag import parabolic_tension_N

    x = chain.layout.joint_positions_m[1:-1]
    Lt = chain.layout.length_m
    weight = (sum(chain.bridge.plate_masses_kg) * p[2] + m_ped[0::3].sum()) * chain.bridge.gravity_m_per_s2
    h = parabolic_tension_N(float(weight), Lt, float(p[0]), float(p[1]))
    return -weight / Lt * x * (Lt - x) / (2 * h)


def operating_point(
    chain: PlateChain,
    p: np.ndarray,
    m_ped: np.ndarray,
    u: np.ndarray | None = None,
    *,
    tol_N: float = 1e-12,
    max_iter: int = 50,
) -> OperatingPoint:
    """Solve ∂V/∂q = 0 (V includes gravity, bearings and constant tensions ``u``).

    Newton with a backtracking line search on the residual norm; the potential is
    convex for the bare chain, so this converges from the parabolic guess. Stops when
    the residual is below ``tol_N`` times the total weight or the step is at round-off.
    """
    u = np.zeros(chain.n_actuators) if u is None else np.asarray(u, float)
    q = _initial_guess(chain, p, m_ped)
    scale = max(1.0, chain.bridge.total_mass_kg * chain.bridge.gravity_m_per_s2)

    st = chain.statics  # closed form: no symbolic build, a few microseconds per iterate

    def residual_and_stiffness(qv):
        return st.gradient_and_stiffness(qv, u, p, m_ped)

    r, K = residual_and_stiffness(q)
    it = 0
    for it in range(1, max_iter + 1):
        step = np.linalg.solve(K, -r)
        t, rn = 1.0, np.linalg.norm(r)
        while t > 1e-6:
            q_try = q + t * step
            r_try, K_try = residual_and_stiffness(q_try)
            rn_try = np.linalg.norm(r_try)
            if rn_try < rn or rn_try <= tol_N * scale:
                break
            t *= 0.5
        q, r, K = q_try, r_try, K_try
        if np.linalg.norm(r) <= tol_N * scale or np.linalg.norm(t * step) <= 1e-14 * (1 + np.linalg.norm(q)):
            break
    else:
        raise EquilibriumError(
            f"no static equilibrium after {max_iter} Newton steps (residual {np.linalg.norm(r):.3g} N)"
        )
    mid = float(chain.midspan_row @ q)
    return OperatingPoint(
        q=q,
        u=u,
        p=np.asarray(p, float),
        m_ped=np.asarray(m_ped, float),
        midspan_sag_m=-mid,
        horizontal_force_N=st.horizontal_force_N(q, p),
        shortening_m=st.shortening_m(q),
        iterations=it,
        residual_N=float(np.linalg.norm(r)),
    )
