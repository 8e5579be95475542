"""The joint solve: SLSQP on the epigraph of the worst weighted target damping.

    max t   over θ = (g_j, τ_j, f_lp,j, further filter values) per channel and t
    s.t.    w_j ζ_{j,s}(θ) ≥ t        every target mode j, scenario s
            ζ_{k,s}(θ) ≥ floor_k      every constrained mode k, scenario s
            F_{a,s}(θ) ≤ F_avail,a    every pair a, scenario s

with the exact gradients of :func:`~ribbonopt.control.multimode.evaluate.multi_gradient`.
:func:`restore_floors` is its phase one: at the start's gains, the delays and low-passes
that raise the least floor or force margin to zero.
Each new θ warm-starts its poles from the last design (Newton, rejected and continued
from zero gain where a pole would have jumped). With ``shared_delay`` one delay is tuned
for every channel. ``extra_floors`` (mode → floor) adds floors on target modes (the
Pareto front's ε-constraints).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ribbonopt.control.multimode.design import MultiDesignSet
from ribbonopt.control.multimode.structure import MultiModeController

__all__ = ["JointSolution", "restore_floors", "solve_joint", "channel_bounds"]

#: constraint rows in percent of critical damping, the force in per cent of the range:
#: SLSQP's tolerances are absolute
PCT = 100.0


@dataclass(frozen=True)
class JointSolution:
    """What :func:`solve_joint` returns: the controller, the worst weighted target damping it
    reached (a fraction), SLSQP's success flag, iterations, evaluations and message."""

    controller: MultiModeController
    objective: float
    success: bool
    iterations: int
    evaluations: int
    message: str


def channel_bounds(bounds, ctrl: MultiModeController) -> list[list[tuple[float, float]]]:
    """Per channel, the (lower, upper) bound of each of its parameters in ``ctrl.vector()``'s
    order. ``bounds`` is ((g_lo, g_hi), (τ_lo, τ_hi), (f_lo, f_hi)) for every channel, with
    an optional fourth entry: per channel, the bounds of its further filter values (equal
    bounds: a value the structure fixes)."""
    common = [tuple(map(float, b)) for b in bounds[:3]]
    extra = bounds[3] if len(bounds) > 3 else [()] * len(ctrl.channels)
    out = []
    for ch, fb in zip(ctrl.channels, extra):
        if len(fb) != len(ch.filter_values):
            raise ValueError(f"channel of mode {ch.mode}: {len(fb)} filter bounds for {len(ch.filter_values)} values")
        out.append(common + [tuple(map(float, b)) for b in fb])
    return out


class _Problem:
    def __init__(self, P: MultiDesignSet, start: MultiModeController, bounds, shared_delay: bool, floors: np.ndarray,
                 objective_modes: list[int], objective_weights: np.ndarray, restore: bool = False):
        self.P, self.start, self.shared = P, start, shared_delay
        c = len(start.channels)
        self.c = c
        lo, hi, scale, cols, fixed = [], [], [], [], []
        for j, fb in enumerate(channel_bounds(bounds, start)):
            for k, (a, b) in enumerate(fb):
                lo.append(a), hi.append(b)
                # gains in their upper bound, delays in 0.1 s, corners in 10 Hz, further
                # values in their bounds' size (a notch's Hz, a width or depth of order 1)
                scale.append(max(b, 1.0) if k == 0 else 0.1 if k == 1 else 10.0 if k == 2 else max(abs(a), abs(b), 1e-3))
                cols.append(("delay",) if (k == 1 and shared_delay) else (j, k))
                # in the restoration the gains are fixed (free, they would fall to zero, where
                # the delays and low-passes no longer act and the target modes are open loop);
                # a value the structure fixes (equal bounds) is never a variable
                fixed.append((restore and k == 0) or (k > 2 and a == b))
        self.scale = np.array(scale)
        lo, hi = np.array(lo) / self.scale, np.array(hi) / self.scale
        # θ = M y + θ_fixed: with a shared delay, every channel's τ is one variable
        keys = list(dict.fromkeys(col for col, f in zip(cols, fixed) if not f))
        self.M = np.zeros((len(cols), len(keys)))
        self.theta_fixed = np.where(fixed, start.vector() / self.scale, 0.0)
        for r, key in enumerate(cols):
            if not fixed[r]:
                self.M[r, keys.index(key)] = 1.0
        self.restore = restore
        self.ylo = np.array([lo[cols.index(k)] for k in keys])
        self.yhi = np.array([hi[cols.index(k)] for k in keys])
        self.floors = floors
        self.obj_modes, self.wts = objective_modes, objective_weights
        self.z, self.z_ctrl = None, None  # the last good design's poles, to warm-start the next
        self.key, self.val = None, None
        self.evals = 0

    def ctrl(self, y) -> MultiModeController:
        return self.start.with_vector((self.M @ y[:-1] + self.theta_fixed) * self.scale)

    def y0(self) -> np.ndarray:
        th = self.start.vector() / self.scale - self.theta_fixed
        y = np.linalg.lstsq(self.M, th, rcond=None)[0]
        return np.clip(y, self.ylo, self.yhi)

    def _rows(self, y):
        k = y.tobytes()
        if k == self.key:
            return self.val
        P = self.P
        ctrl = self.ctrl(y)
        ev = P.evaluation(ctrl, self.z, self.z_ctrl)
        self.evals += 1
        t = y[-1]
        if not ev.converged.all():
            n = self._n_rows()
            self.key, self.val = k, (-np.ones(n), np.zeros((n, len(y))))
            return self.val
        self.z, self.z_ctrl = ev.z, ctrl
        _, dzeta = P.gradient(ctrl, ev)  # (S, modes, 3c)
        dzeta = dzeta @ (self.M * self.scale[:, None])  # per y
        tg = self.obj_modes
        obj = PCT * ev.zeta[:, tg] * self.wts[None, :] - t
        dobj = PCT * dzeta[:, tg, :] * self.wts[None, :, None]
        live = np.isfinite(self.floors)
        fl = PCT * (ev.zeta[:, live] - self.floors[None, live])
        dfl = PCT * dzeta[:, live, :]
        F, dF = P.channel_forces(ctrl)
        absB = np.abs(P.B)
        fr = F @ absB.T / P.f_avail_N[None, :]
        dfr = np.einsum("sjp,aj->sap", dF, absB) / P.f_avail_N[None, :, None] @ (self.M * self.scale[:, None])
        S = ev.zeta.shape[0]
        # restoring, t is the least floor and force margin (its rows are margin − t)
        r = -1.0 if self.restore else 0.0
        val = np.concatenate([obj.ravel(), fl.ravel() + r * t, PCT * (1 - fr).ravel() + r * t])
        jac = np.concatenate([np.concatenate([dobj.reshape(-1, dobj.shape[-1]), -np.ones((obj.size, 1))], 1),
                              np.concatenate([dfl.reshape(-1, dfl.shape[-1]), np.full((fl.size, 1), r)], 1),
                              np.concatenate([-PCT * dfr.reshape(-1, dfr.shape[-1]),
                                              np.full((S * absB.shape[0], 1), r)], 1)])
        self.key, self.val = k, (val, jac)
        return self.val

    def _n_rows(self):
        S = len(self.P.bank)
        return S * len(self.obj_modes) + S * int(np.isfinite(self.floors).sum()) + S * self.P.B.shape[0]


def solve_joint(P: MultiDesignSet, start: MultiModeController, bounds, *, shared_delay: bool = False,
                extra_floors: dict[int, float] | None = None, objective_weights=None, max_iter: int = 80,
                ) -> JointSolution:
    """``bounds`` ((g_lo, g_hi), (τ_lo, τ_hi), (f_lo, f_hi)[, per channel its filter values'],
    :func:`channel_bounds`); ``objective_weights`` per
    target (default the set's weights; a zero drops a target from the objective, which
    the Pareto front uses with ``extra_floors``)."""
    floors = P.floors.copy()
    for k, f in (extra_floors or {}).items():
        floors[k] = max(f, floors[k]) if np.isfinite(floors[k]) else f
    wts = P.weights if objective_weights is None else np.asarray(objective_weights, float)
    keep = wts > 0
    modes = [t for t, k in zip(P.targets, keep) if k]
    wts = wts[keep]
    prob = _Problem(P, start, bounds, shared_delay, floors, modes, wts)
    y0 = prob.y0()
    ev0 = P.evaluation(prob.ctrl(np.r_[y0, 0.0]))
    t0 = PCT * float((ev0.zeta[:, modes] * wts).min()) if ev0.converged.all() else 0.0
    return _maximise_t(prob, np.r_[y0, t0 - 0.01], (-PCT, PCT), max_iter, 1e-7)


def _maximise_t(prob: _Problem, x0: np.ndarray, t_bounds, max_iter: int, ftol: float) -> JointSolution:
    """SLSQP on (y, t): max t subject to ``prob``'s rows ≥ 0."""
    bnds = list(zip(prob.ylo, prob.yhi)) + [t_bounds]
    res = minimize(lambda x: (-x[-1], np.r_[np.zeros(len(x) - 1), -1.0]), x0, jac=True, method="SLSQP",
                   bounds=bnds, constraints=[{"type": "ineq", "fun": lambda x: prob._rows(x)[0],
                                              "jac": lambda x: prob._rows(x)[1]}],
                   options={"maxiter": max_iter, "ftol": ftol})
    return JointSolution(prob.ctrl(res.x), float(res.x[-1]) / PCT, bool(res.success), int(res.nit), prob.evals,
                         str(res.message))


def restore_floors(P: MultiDesignSet, start: MultiModeController, bounds, *, shared_delay: bool = False,
                   max_iter: int = 80) -> JointSolution:
    """Phase one of :func:`solve_joint` from a start that breaks a floor or a force range:
    max s over the delays and low-passes at the start's gains, every floor and force
    margin ≥ s, s ≤ 0. Its ``objective`` is the least margin reached (0: feasible), in
    fractions as the floors. The start's joint combination of channels, each admissible
    alone, can break a floor that leaves no slack (a mode whose open-loop damping is its
    floor); scaling every gain down then ends at zero gain, an open loop from which SLSQP
    does not move (the delays and low-passes have no effect there)."""
    prob = _Problem(P, start, bounds, shared_delay, P.floors.copy(), [], np.ones(0), restore=True)
    y0 = prob.y0()
    rows = prob._rows(np.r_[y0, 0.0])[0]
    s0 = float(rows.min()) if rows.size else 0.0
    return _maximise_t(prob, np.r_[y0, max(min(s0, 0.0), -PCT) - 0.01], (-PCT, 0.0), max_iter, 1e-9)
