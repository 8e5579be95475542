"""Fit prestress, bearing stiffness (and optionally mass and a railing stiffening) to
measured natural frequencies.

Nonlinear least squares on the relative frequency residuals, with the Jacobian from the
symbolic model: CasADi differentiates the equilibrium condition g(q, p) = 0, the
stiffness K(q, p) and the mass matrix M(q, p); the implicit function theorem gives
dq*/dp = −K⁻¹ ∂g/∂p, and each eigenvalue's derivative is φᵀ(dK/dp − λ dM/dp)φ with
M-normalised φ (Nelson). No finite differences. Bounds are enforced by a trust-region
reflective solver (scipy ``least_squares``, method ``trf``) fed those derivatives.

Modes are paired by type (symmetric/antisymmetric) when the measurement gives types, then
tracked through the iterations by MAC against the starting model's shapes (Hungarian
assignment), never by index: a crossing of two modes does not swap the residuals.

**Priors.** With ``prior_sd`` the problem's values are Gaussian priors: each fitted
parameter adds a residual row (p − p₀)/σ_p to the relative frequency residuals, which are
weighted by 1/σ_f (``frequency_sd``: measurement and model error of a frequency, relative).
The posterior covariance is (JᵀJ)⁻¹ of that stacked, weighted Jacobian; where the
weighted residuals exceed what σ_f and the priors allow (χ²/m > 1, m frequencies), it is
scaled by χ²/m and the intervals take Student's t on m degrees of freedom (Birge ratio),
so a model that misfits more than declared never gets narrower intervals for it. Three
frequencies cannot separate two correlated parameters by themselves; with priors the
fit says what the data add to them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import least_squares, linear_sum_assignment
from scipy.stats import t as student_t

from ribbonopt.errors import DesignGoalError, ProblemError
from ribbonopt.geometry.parameters import PARAMETER_NAMES
from ribbonopt.model.equilibrium import EquilibriumError, operating_point
from ribbonopt.model.linear import mode_type
from ribbonopt.problem.schema import FREQUENCY_SD_DEFAULT, PRIOR_SD_DEFAULT

__all__ = ["FrequencyFit", "fit_frequencies", "model_frequencies", "ParameterSensitivity", "DEFAULT_FIT",
           "DEFAULT_PRIOR_SD", "DEFAULT_FREQUENCY_SD"]

DEFAULT_FIT = ("prestress_N", "bearing_stiffness_N_per_m")
DEFAULT_PRIOR_SD = PRIOR_SD_DEFAULT  # the reasons are beside them
DEFAULT_FREQUENCY_SD = FREQUENCY_SD_DEFAULT
BOUNDS = {"prestress_N": (1e3, 5e7), "bearing_stiffness_N_per_m": (1e4, 1e10), "mass_scale": (0.5, 2.0),
          "railing_stiffness_Nm_per_rad": (0.0, 1e8)}


class ParameterSensitivity:
    """Frequencies and their exact parameter derivatives for one chain."""

    def __init__(self, chain, u0: np.ndarray, m_ped: np.ndarray):
        self.chain, self.u0, self.m_ped = chain, np.asarray(u0, float), np.asarray(m_ped, float)
        n, npar = chain.n_dof, len(PARAMETER_NAMES)
        q, p = ca.SX.sym("q", n), ca.SX.sym("p", npar)
        u, m = ca.DM(self.u0), ca.DM(self.m_ped)
        g = chain.gradient(q, u, p, m)
        K = chain.stiffness(q, u, p, m)
        M = chain.mass_matrix.expand()(q, p, m)
        Kv, Mv = ca.vec(K), ca.vec(M)
        self._fn = ca.Function("sens", [q, p], [K, M, ca.jacobian(g, p), ca.jacobian(Kv, q), ca.jacobian(Kv, p),
                                                ca.jacobian(Mv, q), ca.jacobian(Mv, p)])
        self.fwd, self.back = chain.layout.mirror_rows()

    def evaluate(self, p: np.ndarray):
        """(frequencies Hz, d f/d p (n_modes, n_par), M-normalised shapes, types)."""
        op = operating_point(self.chain, p, self.m_ped, self.u0)
        K, M, gp, Kq, Kp, Mq, Mp = (np.asarray(v) for v in self._fn(op.q, p))
        K, M = 0.5 * (K + K.T), 0.5 * (M + M.T)
        n = K.shape[0]
        dq = -np.linalg.solve(K, gp)  # (n, n_par)
        dK = (Kp + Kq @ dq).reshape(n, n, -1, order="F")
        dM = (Mp + Mq @ dq).reshape(n, n, -1, order="F")
        import scipy.linalg as sla

        lam, V = sla.eigh(K, M)
        if np.any(lam <= 0):
            raise ProblemError("the fitted chain lost stiffness (non-positive eigenvalue)")
        f = np.sqrt(lam) / (2 * np.pi)
        dlam = np.einsum("im,ijk,jm->mk", V, dK, V) - lam[:, None] * np.einsum("im,ijk,jm->mk", V, dM, V)
        df = dlam / (8 * np.pi**2 * f[:, None])
        types = tuple(mode_type(self.fwd, self.back, V[:, j]) for j in range(n))
        return f, df, V, M, types


def model_frequencies(chain, p, u0, m_ped) -> np.ndarray:
    return ParameterSensitivity(chain, u0, m_ped).evaluate(np.asarray(p, float))[0]


@dataclass(frozen=True)
class FrequencyFit:
    configuration: str
    parameters: tuple[str, ...]
    values: np.ndarray
    start: np.ndarray
    ci95: np.ndarray  # (n_fit, 2)
    std: np.ndarray
    correlation: np.ndarray
    condition_number: float
    measured_hz: np.ndarray
    initial_hz: np.ndarray  # model at the start, paired
    fitted_hz: np.ndarray  # model at the optimum, paired
    paired_modes: tuple[int, ...]  # model mode (0-based, start order) for each measured value
    mode_types: tuple[str, ...]
    warnings: tuple[str, ...]
    iterations: int
    converged: bool
    p_full: np.ndarray
    #: prior standard deviation per parameter (SI units), NaN where there is none
    prior_sd: np.ndarray | None = None
    #: relative standard deviation the frequency residuals were weighted with (None: estimated from them)
    frequency_sd: float | None = None
    #: the factor the posterior covariance was scaled by (χ²/m where above 1, else 1)
    covariance_scale: float = 1.0
    used_modes: tuple[int, ...] = ()  # 1-based measured modes the fit used

    @property
    def has_priors(self) -> bool:
        return self.prior_sd is not None and bool(np.any(np.isfinite(self.prior_sd)))

    @property
    def prior_ci95(self) -> np.ndarray:
        """(n_fit, 2): the priors' own 95 % intervals (NaN where there is no prior)."""
        sd = np.full(self.start.shape, np.nan) if self.prior_sd is None else np.asarray(self.prior_sd, float)
        return np.column_stack([self.start - 1.96 * sd, self.start + 1.96 * sd])

    @property
    def residual_percent(self) -> np.ndarray:
        return 100 * (self.fitted_hz - self.measured_hz) / self.measured_hz

    @property
    def initial_residual_percent(self) -> np.ndarray:
        return 100 * (self.initial_hz - self.measured_hz) / self.measured_hz

    def to_json(self) -> dict:
        return {
            "configuration": self.configuration, "parameters": list(self.parameters),
            "values": dict(zip(self.parameters, self.values.tolist())),
            "start": dict(zip(self.parameters, self.start.tolist())),
            "ci95": {k: v for k, v in zip(self.parameters, self.ci95.tolist())},
            "std": dict(zip(self.parameters, self.std.tolist())),
            "correlation": self.correlation.tolist(), "condition_number": self.condition_number,
            "modes": [{"mode": i + 1, "type": self.mode_types[i], "model_mode": self.paired_modes[i] + 1,
                       "measured_hz": float(self.measured_hz[i]), "initial_hz": float(self.initial_hz[i]),
                       "fitted_hz": float(self.fitted_hz[i]), "initial_residual_percent": float(self.initial_residual_percent[i]),
                       "residual_percent": float(self.residual_percent[i])} for i in range(self.measured_hz.size)],
            "warnings": list(self.warnings), "iterations": self.iterations, "converged": self.converged,
            "prior_sd": None if self.prior_sd is None else
            {k: (float(v) if np.isfinite(v) else None) for k, v in zip(self.parameters, self.prior_sd)},
            "frequency_sd": self.frequency_sd, "covariance_scale": self.covariance_scale,
        }


def fit_frequencies(chain, p0: np.ndarray, u0: np.ndarray, m_ped: np.ndarray, measured_hz, *,
                    configuration: str = "", fit: tuple[str, ...] = DEFAULT_FIT, measured_types=None,
                    modes=None, prior_sd: dict | None = None, frequency_sd: float | None = None) -> FrequencyFit:
    """Fit the named entries of the parameter vector to ``measured_hz`` (mode order of
    the measurement).

    Parameters
    ----------
    modes : sequence of int, optional
        1-based measured modes to use (default all).
    prior_sd : dict, optional
        Parameter name → relative standard deviation of a Gaussian prior about ``p0``
        (missing names: :data:`DEFAULT_PRIOR_SD`). A parameter whose ``p0`` is 0 gets no
        prior (a relative spread of 0 is none). Without ``prior_sd`` the data alone
        decide, with the residual variance as the frequencies' spread.
    frequency_sd : float, optional
        Relative standard deviation of a measured frequency (default
        :data:`DEFAULT_FREQUENCY_SD`); used with ``prior_sd``.
    """
    meas = np.asarray(measured_hz, float)
    use = np.arange(meas.size) if modes is None else np.asarray(modes, int) - 1
    if np.any(use < 0) or np.any(use >= meas.size):
        raise ProblemError(f"modes {list(np.asarray(use) + 1)} not in 1..{meas.size}", key="modes")
    unknown = [k for k in fit if k not in PARAMETER_NAMES]
    if unknown:
        raise ProblemError(f"cannot fit {unknown[0]!r}; allowed: {', '.join(PARAMETER_NAMES)}", key="fit")
    idx = [PARAMETER_NAMES.index(k) for k in fit]
    if prior_sd is None and len(idx) > use.size:
        raise ProblemError(f"{len(idx)} parameters cannot be fitted to {use.size} frequencies", key="fit")
    sens = ParameterSensitivity(chain, u0, m_ped)
    p0 = np.asarray(p0, float)
    scale = np.array([max(abs(p0[i]), 1.0) if PARAMETER_NAMES[i] != "railing_stiffness_Nm_per_rad" else 1e4 for i in idx])
    f_init, _, V0, M0, types0 = sens.evaluate(p0)
    n_model = f_init.size
    if meas.size > n_model:
        raise ProblemError(f"{meas.size} measured frequencies but the model has only {n_model} modes", key="values_hz")
    # pair measured modes with starting-model modes: by type where given, else in order
    if measured_types:
        pairing = []
        for ty in ("symmetric", "antisymmetric"):
            mi = [i for i, t in enumerate(measured_types) if t == ty]
            mj = [j for j, t in enumerate(types0) if t == ty]
            if len(mi) > len(mj):
                raise ProblemError(f"{len(mi)} measured {ty} modes but the model has {len(mj)}", key="mode_types")
            pairing += list(zip(mi, mj[: len(mi)]))
        pair0 = np.array([j for _, j in sorted(pairing)])
    else:
        pair0 = np.arange(meas.size)
    warnings: list[str] = []
    state = {"iters": 0}

    def tracked(p):
        f, df, V, M, types = sens.evaluate(p)
        mac = (V0.T @ M0 @ V) ** 2 / np.outer(np.einsum("ij,ik,kj->j", V0, M0, V0), np.einsum("ij,ik,kj->j", V, M0, V))
        row, col = linear_sum_assignment(-mac)
        perm = col[np.argsort(row)]  # start mode j ↦ current mode perm[j]
        sel = perm[pair0]
        return f[sel], df[sel], types, mac[np.arange(mac.shape[0]), perm].min()

    bayes = prior_sd is not None
    sd_f = float(DEFAULT_FREQUENCY_SD if frequency_sd is None else frequency_sd) if bayes else 1.0
    sd_p = np.full(len(idx), np.nan)  # prior sd per fitted parameter, SI units
    if bayes:
        for k, i in enumerate(idx):
            rel = float(prior_sd.get(PARAMETER_NAMES[i], DEFAULT_PRIOR_SD[PARAMETER_NAMES[i]]))
            if p0[i] != 0 and rel > 0:
                sd_p[k] = rel * abs(p0[i])
            else:
                warnings.append(f"{PARAMETER_NAMES[i]} is {p0[i]:g} in the problem: no relative prior about it, "
                                "the data alone decide")
    has_p = np.isfinite(sd_p)
    th_prior = p0[idx] / scale
    w_p = np.where(has_p, scale / np.where(has_p, sd_p, 1.0), 0.0)  # 1/σ in θ units

    def resid(th):
        p = p0.copy()
        p[idx] = th * scale
        state["iters"] += 1
        try:
            f, _, _, _ = tracked(p)
        except EquilibriumError as exc:
            raise DesignGoalError(f"the frequency fit left the model's range: {exc}") from None
        r = ((f - meas) / meas)[use] / sd_f
        return np.concatenate([r, (w_p * (th - th_prior))[has_p]]) if bayes else r

    def jac(th):
        p = p0.copy()
        p[idx] = th * scale
        f, df, _, _ = tracked(p)
        J = (df[:, idx] * scale[None, :] / meas[:, None])[use] / sd_f
        return np.vstack([J, np.diag(w_p)[has_p]]) if bayes else J

    lo = np.array([BOUNDS[PARAMETER_NAMES[i]][0] for i in idx]) / scale
    hi = np.array([BOUNDS[PARAMETER_NAMES[i]][1] for i in idx]) / scale
    th0 = np.clip(p0[idx] / scale, lo, hi)
    sol = least_squares(resid, th0, jac=jac, bounds=(lo, hi), method="trf", xtol=1e-14, ftol=1e-15, gtol=1e-15,
                        max_nfev=200)
    p_fit = p0.copy()
    p_fit[idx] = sol.x * scale
    f_fit, _, types_fit, mac_min = tracked(p_fit)
    if mac_min < 0.8:
        warnings.append(f"a fitted mode shape changed much from the start (MAC {mac_min:.2f}); check the pairing")
    J = sol.jac
    r = sol.fun
    # the conditioning the frequencies alone give (the priors would hide it)
    J_data = J[: use.size]
    s = np.linalg.svd(J_data, compute_uv=False) if J_data.size else np.zeros(1)
    cond = float(s[0] / s[-1]) if s.size >= len(idx) and s[-1] > 0 else math.inf
    birge = 1.0
    if bayes:
        chi2 = float(r @ r)
        birge = max(1.0, chi2 / use.size)
        cov_th = birge * np.linalg.pinv(J.T @ J)
        tq = float(student_t.ppf(0.975, use.size)) if birge > 1 else 1.959963984540054
        if birge > 1:
            warnings.append(f"the frequencies misfit by more than ±{100 * sd_f:g} % and the priors allow "
                            f"(χ²/{use.size} = {birge:.3g}): the intervals are widened by √{birge:.3g} = "
                            f"{math.sqrt(birge):.2f}, Student t on {use.size} degrees of freedom")
    elif (dof := use.size - len(idx)) > 0:
        s2 = float(r @ r) / dof
        cov_th = s2 * np.linalg.pinv(J.T @ J)
        tq = float(student_t.ppf(0.975, dof))
    else:
        cov_th = np.full((len(idx), len(idx)), np.nan)
        tq = math.nan
        warnings.append("as many parameters as frequencies: no residual left to estimate the uncertainty")
    cov = cov_th * np.outer(scale, scale)
    std = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    if cond > 1e3:
        warnings.append(f"poorly identifiable: condition number of the scaled Jacobian {cond:.3g} "
                        "(the frequencies barely separate these parameters)")
    for a in range(len(idx)):
        for b in range(a + 1, len(idx)):
            if np.isfinite(corr[a, b]) and abs(corr[a, b]) > 0.95:
                warnings.append(f"{fit[a]} and {fit[b]} are correlated ({corr[a, b]:+.3f}): "
                                "only a combination of them is well determined")
    for k, i in enumerate(idx):
        b_lo, b_hi = BOUNDS[PARAMETER_NAMES[i]]
        if np.isclose(p_fit[i], b_lo, rtol=1e-6) or np.isclose(p_fit[i], b_hi, rtol=1e-6):
            warnings.append(f"{fit[k]} sits on its bound {p_fit[i]:.4g}")
    vals = p_fit[idx]
    ci = np.column_stack([vals - tq * std, vals + tq * std])
    return FrequencyFit(configuration, tuple(fit), vals, p0[idx], ci, std, corr, cond, meas,
                        f_init[pair0], f_fit, tuple(int(j) for j in pair0),
                        tuple(types0[j] for j in pair0), tuple(warnings), state["iters"], bool(sol.success), p_fit,
                        sd_p if bayes else None, sd_f if bayes else None, birge, tuple(int(i) + 1 for i in use))
