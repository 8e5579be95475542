"""Fit a static force map to measured points, with physical shape constraints.

For a fixed exponent (Sárosi's c, the physics map's end correction k) both families are
linear in their other parameters, so they are fitted by constrained least squares in
cvxpy, solved by Clarabel, on a scan of the exponent. The best scan point starts IPOPT
(CasADi) on all parameters with the same constraints. The constraints hold on a grid
over the measured operating range: force ≥ 0, non-decreasing in pressure (when several
pressures were measured), non-increasing in contraction.
"""

from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy import stats

from ribbonopt.actuator.data import StaticMapData
from ribbonopt.actuator.families import FAMILIES as _REGISTRY
from ribbonopt.actuator.forcemap import PhysicsMap, SarosiMap
from ribbonopt.errors import ProblemError

__all__ = ["FitResult", "ShapeGrid", "fit_static_map", "shape_grid", "shape_violation"]

log = logging.getLogger(__name__)
FAMILIES = tuple(_REGISTRY)


@dataclass(frozen=True)
class ShapeGrid:
    """Grid points (p, κ) where the shape constraints are enforced and checked."""

    p_bar: np.ndarray
    kappa_pct: np.ndarray
    check_pressure: bool


@dataclass(frozen=True)
class FitResult:
    family: str
    model: SarosiMap | PhysicsMap
    parameter_names: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    ci95: np.ndarray  # half-widths; inf where not identifiable
    correlation: np.ndarray
    residuals_N: np.ndarray  # measured - model (clipped map)
    rms_N: float
    max_abs_N: float
    max_force_N: float
    condition_number: float
    identifiable: bool
    shape_violation: float  # worst violation on the grid (N, N/bar or N/%), 0 when all hold
    grid: ShapeGrid
    warnings: tuple[str, ...] = ()
    solver: dict = field(default_factory=dict)

    @property
    def rms_pct(self) -> float:
        return 100 * self.rms_N / self.max_force_N

    @property
    def max_pct(self) -> float:
        return 100 * self.max_abs_N / self.max_force_N

    def to_json(self) -> dict:
        return {
            "family": self.family,
            "parameters": {n: {"value": float(v), "std": float(s), "ci95": float(c)}
                           for n, v, s, c in zip(self.parameter_names, self.values, self.std, self.ci95)},
            "correlation": self.correlation.tolist(),
            "rms_N": self.rms_N, "max_abs_N": self.max_abs_N,
            "rms_pct_of_max_force": self.rms_pct, "max_pct_of_max_force": self.max_pct,
            "condition_number": self.condition_number, "identifiable": self.identifiable,
            "shape_violation": self.shape_violation, "warnings": list(self.warnings), "solver": self.solver,
        }


def shape_grid(data: StaticMapData, n_p: int = 6, n_k: int = 15) -> ShapeGrid:
    """Operating range of the data: each pressure up to the largest contraction with force."""
    levels = data.pressure_levels_bar
    k_hi = np.array([data.kappa_pct[np.isclose(data.p_bar, p) & (data.force_N > 0)].max(initial=0.0) for p in levels])
    k_lo = float(data.kappa_pct.min())
    ps = levels if len(levels) == 1 else np.linspace(levels[0], levels[-1], n_p)
    P, K = [], []
    for p in ps:
        hi = float(np.interp(p, levels, k_hi))
        for k in np.linspace(k_lo, max(hi, k_lo), n_k):
            P.append(p)
            K.append(k)
    return ShapeGrid(np.array(P), np.array(K), check_pressure=len(levels) > 1)


def _grad_rows(family: str, x: float, p: np.ndarray, k: np.ndarray):
    """Rows giving F, ∂F/∂p, ∂F/∂κ as linear functions of the linear parameters at exponent x."""
    if family == "sarosi":  # θ = (a, b, d, e, f)
        E = np.exp(x * k)
        F = np.column_stack([p * E, E, p * k, p, np.ones_like(p)])
        Fp = np.column_stack([E, 0 * E, k, np.ones_like(p), 0 * p])
        Fk = np.column_stack([x * p * E, x * E, p, 0 * p, 0 * p])
    else:  # θ = (A, B), F = 1e5 p (A (1-kε)² - B)
        s = (1 - x * k / 100) ** 2
        F = np.column_stack([1e5 * p * s, -1e5 * p])
        Fp = np.column_stack([1e5 * s, -1e5 * np.ones_like(p)])
        Fk = np.column_stack([1e5 * p * 2 * (1 - x * k / 100) * (-x / 100), 0 * p])
    return F, Fp, Fk


def _model(family: str, x: float, theta) -> SarosiMap | PhysicsMap:
    if family == "sarosi":
        a, b, d, e, f = theta
        return SarosiMap(float(a), float(b), float(x), float(d), float(e), float(f))
    return PhysicsMap(float(theta[0]), float(theta[1]), float(x))


def _full(family: str, x: float, theta) -> np.ndarray:
    if family == "sarosi":
        a, b, d, e, f = theta
        return np.array([a, b, x, d, e, f], float)
    return np.array([theta[0], theta[1], x], float)


class _ConvexFit:
    """The constrained least-squares problem at a fixed exponent, compiled once (DPP)."""

    def __init__(self, family: str, data: StaticMapData, grid: ShapeGrid):
        import cvxpy as cp  # 1.2 s to import: only where a force map is fitted

        self.family, self.data, self.grid = family, data, grid
        n_lin = 5 if family == "sarosi" else 2
        n, m = len(data), len(grid.p_bar)
        self.Phi = cp.Parameter((n, n_lin))
        self.GF = cp.Parameter((m, n_lin))
        self.Gp = cp.Parameter((m, n_lin))
        self.Gk = cp.Parameter((m, n_lin))
        self.scale = cp.Parameter(n_lin, nonneg=True)
        self.z = cp.Variable(n_lin)  # scaled parameters θ = z * col_scale
        cons = [self.GF @ self.z >= 0, self.Gk @ self.z <= 0]
        if grid.check_pressure:
            cons.append(self.Gp @ self.z >= 0)
        if family == "physics":  # A/B = 3 cos²α₀ ≤ 3: a real braid angle
            self.col = cp.Parameter(2, nonneg=True)
            cons.append(cp.multiply(self.col, self.z) @ np.array([1.0, -3.0]) <= 0)
        fscale = max(1.0, float(np.max(data.force_N)))
        self.prob = cp.Problem(cp.Minimize(cp.sum_squares(self.Phi @ self.z - data.force_N / fscale)), cons)
        self.fscale = fscale

    def solve(self, x: float) -> tuple[float, np.ndarray]:
        import cvxpy as cp

        Phi, _, _ = _grad_rows(self.family, x, self.data.p_bar, self.data.kappa_pct)
        GF, Gp, Gk = _grad_rows(self.family, x, self.grid.p_bar, self.grid.kappa_pct)
        col = np.linalg.norm(Phi, axis=0)
        col[col == 0] = 1.0
        self.Phi.value = Phi / col / self.fscale
        self.GF.value, self.Gp.value, self.Gk.value = GF / col, Gp / col, Gk / col
        if self.family == "physics":
            self.col.value = 1 / col
        try:
            with warnings.catch_warnings():  # poor scan points are expected; IPOPT polishes the best
                warnings.simplefilter("ignore")
                self.prob.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            return np.inf, np.full(len(col), np.nan)
        if self.prob.status not in ("optimal", "optimal_inaccurate"):
            return np.inf, np.full(len(col), np.nan)
        return float(self.prob.value) * self.fscale**2, self.z.value / col


def _casadi_map(family: str, th: ca.SX, p, k):
    if family == "sarosi":
        a, b, c, d, e, f = (th[i] for i in range(6))
        E = ca.exp(c * k)
        return (a * p + b) * E + d * p * k + e * p + f
    A, B, kk = th[0], th[1], th[2]
    return 1e5 * p * (A * (1 - kk * k / 100) ** 2 - B)


def _polish(family: str, data: StaticMapData, grid: ShapeGrid, x0: np.ndarray, bounds: tuple[float, float]):
    """IPOPT on all parameters, scaled by the start point, same shape constraints."""
    n = len(x0)
    sc = np.where(np.abs(x0) > 1e-12, np.abs(x0), 1.0)
    z = ca.SX.sym("z", n)
    th = z * sc
    fscale = max(1.0, float(np.max(data.force_N)))
    r = (_casadi_map(family, th, data.p_bar, data.kappa_pct) - data.force_N) / fscale
    Fg = _casadi_map(family, th, grid.p_bar, grid.kappa_pct)
    pg, kg = ca.SX.sym("pg"), ca.SX.sym("kg")
    Fs = _casadi_map(family, th, pg, kg)
    dFp = ca.Function("dFp", [z, pg, kg], [ca.jacobian(Fs, pg)])
    dFk = ca.Function("dFk", [z, pg, kg], [ca.jacobian(Fs, kg)])
    gp = ca.vertcat(*[dFp(z, p, k) for p, k in zip(grid.p_bar, grid.kappa_pct)])
    gk = ca.vertcat(*[dFk(z, p, k) for p, k in zip(grid.p_bar, grid.kappa_pct)])
    g = [Fg / fscale, -gk / fscale]
    if grid.check_pressure:
        g.append(gp / fscale)
    if family == "physics":
        g.append(3 * th[1] - th[0])
    g = ca.vertcat(*g)
    ix = 2  # the exponent (c, or k) is the third parameter in both families
    lbx = -np.inf * np.ones(n)
    ubx = np.inf * np.ones(n)
    lbx[ix], ubx[ix] = sorted(b / sc[ix] for b in bounds)
    solver = ca.nlpsol("fit", "ipopt", {"x": z, "f": ca.sumsqr(r), "g": g},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-14,
                        "ipopt.acceptable_tol": 1e-12, "ipopt.max_iter": 500, "ipopt.sb": "yes"})
    sol = solver(x0=np.ones(n), lbx=lbx, ubx=ubx, lbg=0, ubg=np.inf)
    stats_ = solver.stats()
    theta = np.asarray(sol["x"]).ravel() * sc
    J = ca.Function("J", [z], [ca.jacobian(r * fscale, z)])(np.asarray(sol["x"]).ravel())
    J = np.asarray(J) / sc  # ∂r/∂θ
    return theta, J, {"ipopt_status": stats_["return_status"], "ipopt_iterations": int(stats_["iter_count"])}


def shape_violation(model, grid: ShapeGrid) -> float:
    """Worst violation of the shape constraints on the grid (0 when all hold)."""
    F = np.asarray(model.smooth_force(grid.p_bar, grid.kappa_pct), float)
    dFk = np.asarray(model.dF_dkappa(grid.p_bar, grid.kappa_pct), float)
    worst = max(0.0, float(-F.min()), float(dFk.max()))
    if grid.check_pressure:
        worst = max(worst, float(-np.asarray(model.dF_dp(grid.kappa_pct), float).min()))
    return worst


def fit_static_map(data: StaticMapData, family: str = "sarosi") -> FitResult:
    """Fit ``family`` ("sarosi" or "physics") to ``data``; see the module docstring."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; allowed: {FAMILIES}")
    k = _REGISTRY[family].fitted_parameters
    if len(data) < k:  # k points fit exactly, without an uncertainty (a note says so)
        raise ProblemError(f"{len(data)} point(s) cannot fit the {k} parameters of the {family} map; measure at least "
                           f"{k} points ({k + 1} or more for an uncertainty), at two pressures or more", file=data.source)
    grid = shape_grid(data)
    bounds = (-1.5, -0.005) if family == "sarosi" else (0.2, 4.0)
    convex = _ConvexFit(family, data, grid)
    scan = np.linspace(*bounds, 40)
    costs = [convex.solve(x)[0] for x in scan]
    i = int(np.argmin(costs))
    lo, hi = scan[max(i - 1, 0)], scan[min(i + 1, len(scan) - 1)]
    for _ in range(30):  # golden section between the scan neighbours
        a = hi - 0.618 * (hi - lo)
        b = lo + 0.618 * (hi - lo)
        if convex.solve(a)[0] < convex.solve(b)[0]:
            hi = b
        else:
            lo = a
    x_best = 0.5 * (lo + hi)
    cost0, lin = convex.solve(x_best)
    if not np.isfinite(cost0):
        raise ProblemError("no map of this family fits these points and keeps its shape (force falling with "
                           "contraction, rising with pressure)", file=data.source)
    theta, J, solver = _polish(family, data, grid, _full(family, x_best, lin), bounds)
    model = _model(family, theta[2], np.delete(theta, 2))
    names = model.parameter_names
    if family == "physics":
        theta = np.array(model.parameters)
        J = J[:, [0, 1, 2]]
    n, k = J.shape
    resid_smooth = data.force_N - np.asarray(model.smooth_force(data.p_bar, data.kappa_pct), float)
    notes = []
    sv = np.linalg.svd(J * np.where(theta != 0, np.abs(theta), 1.0), compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
    dof = n - k
    identifiable = dof > 0 and cond < 1e8
    if dof <= 0:
        notes.append(f"{n} points for {k} parameters: no uncertainty can be estimated")
    if cond >= 1e8:
        notes.append(f"parameters not identifiable from these data (scaled condition number {cond:.3g}); "
                        "measure several pressures")
    if identifiable:
        s2 = float(resid_smooth @ resid_smooth) / dof
        cov = s2 * np.linalg.inv(J.T @ J)
        std = np.sqrt(np.diag(cov))
        ci = stats.t.ppf(0.975, dof) * std
        corr = cov / np.outer(std, std)
    else:
        std = ci = np.full(k, np.inf)
        corr = np.full((k, k), np.nan)
    if family == "physics" and model.A_m2 >= 3 * model.B_m2 * (1 - 1e-6):
        notes.append("the braid-angle bound is active (A = 3 B, α₀ = 0°): the three-parameter physics form "
                     "cannot bend enough; prefer the Sárosi family for these data")
    resid = data.force_N - np.asarray(model.force(data.p_bar, data.kappa_pct), float)
    viol = shape_violation(model, grid)
    if viol > 1e-6 * max(1.0, float(data.force_N.max())):
        notes.append(f"shape constraints violated on the grid by {viol:.3g}")
    solver.update({"exponent_scan_points": len(scan), "convex_cost": cost0})
    log.info("fitted %s map: rms %.3g N", family, float(np.sqrt(np.mean(resid**2))))
    return FitResult(
        family=family, model=model, parameter_names=names, values=np.asarray(theta, float),
        std=std, ci95=ci, correlation=corr, residuals_N=resid,
        rms_N=float(np.sqrt(np.mean(resid**2))), max_abs_N=float(np.max(np.abs(resid))),
        max_force_N=float(np.max(data.force_N)), condition_number=cond, identifiable=identifiable,
        shape_violation=viol, grid=grid, warnings=tuple(notes), solver=solver,
    )
