"""Robust tuning as a smooth NLP in CasADi, solved by IPOPT.

    maximise t  over θ = (g, d, f_lp[, filter values]), t
    subject to  J_s(θ) ≥ t (the objective: ζ₁ by default, see control/tuner/objectives.py),
                ζ_{s,j}(θ) ≥ bound_j (j ≥ 2),  for every scenario s,
                g |H(iω₁ₛ)| a_design ≤ F_available,
                stroke_s(θ) ≤ stroke limit (inertial actuators, control/tuner/stroke.py),  bounds on θ.

The damping ratios and their exact gradients come from root continuation plus implicit
differentiation (:mod:`ribbonopt.control.loop.sensitivity`). They enter IPOPT as a CasADi
Callback with its Jacobian; the Hessian is L-BFGS. Because every evaluation re-tracks
the poles from g = 0, a pole cannot be swapped for another root during the iterations.
A structure beyond today's (:mod:`ribbonopt.control.loop.filters`) adds its further
values to θ, each with its bounds (``bounds["filter_values"]``; equal bounds fix one).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ribbonopt import interrupt
from ribbonopt.control.loop.evaluate import PlantBank
from ribbonopt.control.tuner.objectives import OBJECTIVES, BoundObjective
from ribbonopt.control.loop.sensitivity import pole_gradient
from ribbonopt.control.loop.structure import ControllerParams, filter_tf

__all__ = ["NlpSolution", "solve_tuning_nlp", "force_amplitude_N", "log_filter_gradients", "on_bounds"]

#: The objective is −OBJECTIVE_SCALE·t. The constraints' gradients are O(0.1) in the
#: scaled variables; a weight near theirs keeps the multipliers O(1). With 100 the L-BFGS
#: model was so poor that one re-solve took 111 evaluations; with 3 it takes 21.
OBJECTIVE_SCALE = 3.0


@dataclass(frozen=True)
class NlpSolution:
    """What :func:`solve_tuning_nlp` returns: the design (on its bounds), the worst objective value
    t it reached, IPOPT's status and success flag, its iterations and the pole evaluations."""

    params: ControllerParams
    t: float
    status: str
    iterations: int
    evaluations: int
    success: bool


def force_amplitude_N(params: ControllerParams, omega1: np.ndarray, design_acc: float) -> np.ndarray:
    """Force command amplitude at a harmonic response of ``design_acc`` at ω₁ (per scenario)."""
    num, den = filter_tf(params)
    H = np.polyval(num, 1j * omega1) / np.polyval(den, 1j * omega1)
    return params.gains_Ns_per_m[0] * np.abs(H) * design_acc


def log_filter_gradients(p: ControllerParams, omega1: np.ndarray) -> list[np.ndarray]:
    """d ln H(iω₁)/dθ for the further filter values (complex, per scenario), exact from the
    stages' closed forms; the low-pass corner's is left to the callers' difference."""
    if p.default_filter:
        return []
    from ribbonopt.control.loop.filters import stage_response
    from ribbonopt.control.loop.structure import filter_stages

    s = 1j * np.asarray(omega1, float)
    grads = []
    for i, (kind, values) in enumerate(filter_stages(p)):
        _, _, g = stage_response(kind, values, s)
        grads += g[1:] if i == 0 else g
    return grads


def _force_filter_gradient(p: ControllerParams, omega1: np.ndarray, F: np.ndarray) -> list[np.ndarray]:
    """d F/dθ for the further filter values: F ∝ |H(iω₁)| and d|H|/dθ = |H| Re(d ln H/dθ)."""
    return [F * gj.real for gj in log_filter_gradients(p, omega1)]


class _Constraints:
    """c(x) and its Jacobian with a one-point cache (IPOPT asks for both at the same x)."""

    def __init__(self, bank, base: ControllerParams, scale, mode_bounds, omega1, design_acc, f_avail,
                 start_poles: np.ndarray | None = None, objective: BoundObjective | None = None, stroke=None):
        self.bank, self.base, self.scale = bank, base, np.asarray(scale, float)
        self.objective = objective or OBJECTIVES["worst_zeta1"].bind(bank.structural_z[0, 0], base.sample_time_s)
        self.mb, self.w1, self.acc, self.fa = mode_bounds, omega1, design_acc, f_avail
        self.stroke = stroke  # a StrokeDemand (inertial actuators) or None
        # a margin goal's rows hold the floors (mode 1's too), never the objective
        self.obj = bank.objective_rows
        self.mask = bank.floor_modes
        self._key, self._val = None, None
        # the last good design and its poles, to warm-start the next
        self._z, self._p = (None, None) if start_poles is None else (start_poles, base)
        self.count = 0
        self.on_evaluation = None  # called with the count at each new design (progress)

    def params(self, x) -> ControllerParams:
        xs = np.asarray(x[:len(self.scale)], float) * self.scale
        g, d, lp = xs[:3]
        p = self.base.with_(gains_Ns_per_m=(float(g),), delay_s=float(d) * self.base.sample_time_s,
                            lowpass_hz=float(lp))
        return p if len(xs) == 3 else p.with_filter_values(xs[3:])

    def compute(self, x):
        key = np.asarray(x, float).tobytes()
        if key == self._key:
            return self._val
        self.count += 1
        if self.on_evaluation is not None:
            self.on_evaluation(self.count)
        p = self.params(x)
        with np.errstate(all="ignore"):
            ev, dpole, dz = pole_gradient(self.bank, p, z_prev=self._z, params_prev=self._p)
        if ev.converged.all():
            self._z, self._p = ev.z, p
        t = x[len(self.scale)]
        c1 = (self.objective.of(ev) - t)[self.obj]
        J1 = np.hstack([self.objective.gradient(ev, dz, dpole)[self.obj] * self.scale, -np.ones((len(c1), 1))])
        mask = self.mask
        c2 = (ev.zeta - self.mb[None, :])[mask]
        J2 = np.hstack([dz[mask] * self.scale, np.zeros((int(mask.sum()), 1))])
        # force demand, normalised: g |H(iω₁)| a / F_avail - 1 ≤ 0 → written as 1 - (...) ≥ 0
        F = force_amplitude_N(p, self.w1, self.acc) / self.fa
        h = 1e-6
        Fp = force_amplitude_N(p.with_(lowpass_hz=p.lowpass_hz * (1 + h)), self.w1, self.acc) / self.fa
        dF = np.column_stack([F / max(x[0], 1e-12), np.zeros_like(F), (Fp - F) / (p.lowpass_hz * h) * self.scale[2]]
                             + [dFj * sj for dFj, sj in zip(_force_filter_gradient(p, self.w1, F), self.scale[3:])]
                             + [np.zeros_like(F)])
        c = np.concatenate([c1, c2, 1 - F])
        J = np.vstack([J1, J2, -dF])
        if self.stroke is not None:  # the proof mass's stroke, normalised as the force: 1 - S/S_max ≥ 0
            R, dR = self.stroke.ratio_gradient(p, self.w1, log_filter_gradients(p, self.w1))
            JR = np.column_stack([dj * sj for dj, sj in zip(dR, self.scale)] + [np.zeros_like(R)])
            c, J = np.concatenate([c, 1 - R]), np.vstack([J, -JR])
        ok = bool(ev.converged.all()) and np.all(np.isfinite(c)) and np.all(np.isfinite(J))
        if not ok:  # a root that ran away counts as a violated constraint
            c = np.where(np.isfinite(c), np.minimum(c, -1.0), -1.0)
            J = np.where(np.isfinite(J), J, 0.0)
        self._key, self._val = key, (c, J, ev)
        return self._val


def _callbacks(con: _Constraints, nx: int, nc: int, keep: list):
    """CasADi callbacks for c(x) and its Jacobian; ``keep`` holds them alive (SWIG
    proxies handed to CasADi are otherwise collected while IPOPT still calls them)."""
    class Jac(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("tuning_constraints_jac", {})

        def get_n_in(self):
            return 2

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(nx, 1) if i == 0 else ca.Sparsity.dense(nc, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(nc, nx)

        def eval(self, arg):
            if interrupt.stopping():
                return [np.full((nc, nx), np.nan)]
            return [con.compute(np.asarray(arg[0]).ravel())[1]]

    class Cons(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("tuning_constraints", {})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense(nx, 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(nc, 1)

        def eval(self, arg):
            if interrupt.stopping():  # IPOPT cannot be told otherwise: NaN ends its line search
                return [np.full(nc, np.nan)]
            return [con.compute(np.asarray(arg[0]).ravel())[0]]

        def has_jacobian(self):
            return True

        def get_jacobian(self, name, inames, onames, opts):
            jac = Jac()
            keep.append(jac)
            return jac

    cons = Cons()
    keep.append(cons)
    return cons


def solve_tuning_nlp(bank: PlantBank, base: ControllerParams, *, bounds: dict, mode_bounds: np.ndarray,
                     omega1: np.ndarray, force_available_N: float, design_acc: float,
                     max_iter: int = 40, start_poles: np.ndarray | None = None,
                     objective: BoundObjective | None = None, on_evaluation=None, stroke=None) -> NlpSolution:
    """``base`` carries the start point and the fixed parts (variant, sign, high-pass, Ts);
    ``stroke`` (:class:`~ribbonopt.control.tuner.stroke.StrokeDemand`) adds the inertial
    actuators' stroke at the design response as one constraint per scenario;
    ``start_poles``, the continuation's poles at ``base``, spare the first evaluation's;
    ``objective`` is what t bounds (default: ζ₁); ``on_evaluation(k)`` is called as IPOPT
    asks for its k-th design (for progress)."""
    x0g, x0d, x0l = base.gains_Ns_per_m[0], base.delay_s / base.sample_time_s, base.lowpass_hz
    fv = np.asarray(base.filter_values, float)
    fb = np.asarray(bounds.get("filter_values", [(v, v) for v in fv]), float).reshape(len(fv), 2)
    scale = (max(abs(x0g), 100.0), max(x0d, 10.0), max(x0l, 1.0), *np.maximum(np.abs(fb[:, 1]), 1e-6))
    nt = len(scale)  # the index of t
    sc = np.asarray(scale)
    con = _Constraints(bank, base, scale, mode_bounds, omega1, design_acc, force_available_N, start_poles, objective,
                       stroke)
    x_start = np.r_[x0g, x0d, x0l, fv] / sc
    nc = len(con.compute(np.r_[x_start, 0.0])[0])
    keep: list = []
    cb = _callbacks(con, nt + 1, nc, keep)
    x = ca.MX.sym("x", nt + 1)
    solver = ca.nlpsol("robust_tuning", "ipopt", {"x": x, "f": -OBJECTIVE_SCALE * x[nt], "g": cb(x)},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                        "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter,
                        "ipopt.tol": 1e-7, "ipopt.acceptable_tol": 1e-5, "ipopt.acceptable_iter": 3})
    lbx = [bounds["gain"][0] / scale[0], bounds["delay_samples"][0] / scale[1], bounds["lowpass_hz"][0] / scale[2],
           *(fb[:, 0] / sc[3:]), -1.0]
    ubx = [bounds["gain"][1] / scale[0], bounds["delay_samples"][1] / scale[1], bounds["lowpass_hz"][1] / scale[2],
           *(fb[:, 1] / sc[3:]), 1.0]
    c0, _, ev0 = con.compute(np.r_[x_start, 0.0])
    con.on_evaluation = on_evaluation
    t0 = float(con.objective.of(ev0)[con.obj].min()) if con.obj.any() else 0.0
    xinit = np.r_[x_start, t0]
    interrupt.check()
    sol = solver(x0=xinit, lbx=lbx, ubx=ubx, lbg=0.0, ubg=np.inf)
    interrupt.check()  # Ctrl-C inside IPOPT ended it early: the tune ends, nothing is kept
    st = solver.stats()
    # IPOPT relaxes bounds by 1e-8 relative (bound_relax_factor): a design on its bound
    # can come back a hair outside it, which export rightly refuses; put it on the bound
    xv = np.asarray(sol["x"]).ravel()
    return NlpSolution(on_bounds(con.params(xv), bounds), float(xv[nt]), st["return_status"], int(st["iter_count"]),
                       con.count, bool(st["success"]))


def on_bounds(p: ControllerParams, bounds: dict) -> ControllerParams:
    """``p`` with gain, delay (in samples) and low-pass corner clipped to ``bounds``."""
    Ts = p.sample_time_s
    if "filter_values" in bounds and not p.default_filter:
        p = p.with_filter_values([float(np.clip(v, lo, hi)) for v, (lo, hi) in zip(p.filter_values, bounds["filter_values"])])
    return p.with_(gains_Ns_per_m=(float(np.clip(p.gains_Ns_per_m[0], *bounds["gain"])),),
                   delay_s=float(np.clip(p.delay_s / Ts, *bounds["delay_samples"])) * Ts,
                   lowpass_hz=float(np.clip(p.lowpass_hz, *bounds["lowpass_hz"])))
