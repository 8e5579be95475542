"""The nonlinear bridge with its muscles, one sample (Ts) at a time, in CasADi.

State x = [q (n), q̇ (n), p_abs (M), spool (M)] with M = 2 muscles per actuator pair;
with ``muscles=False`` the pairs pull a constant pre-tension and x = [q, q̇].

Inputs, held over the sample (zero-order hold): the muscles' spool commands (M), the
generalised load f (n, N; see :mod:`ribbonopt.simulate.loads`) and the pedestrian mass
moments (3 N). ``step`` integrates RK4 with ``substeps`` per sample; ``outputs`` gives
what the controller's sensors read at the start of the sample plus the midspan
acceleration: y = [a_sensors (S), F (M), p_abs (M), κ (M), a_midspan].
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Callable

import casadi as ca
import numpy as np

from ribbonopt.actuator.pneumatics import pressure_rate_Pa_s, valve_mass_flow_kg_s
from ribbonopt.integrate import rk4_step
from ribbonopt.simulate.lift import Lifted, lift_constants

__all__ = ["BridgePlant", "bridge_plant"]


@dataclass(frozen=True)
class BridgePlant:
    outputs: ca.Function  # (x, u, f, m_ped) -> y
    n_dof: int
    n_sensors: int
    n_muscles: int
    muscles: bool
    sample_time_s: float
    substeps: int
    #: (x, u, f, m_ped, qdd0[, ldl0]) -> x_next, reusing the outputs' accelerations and (with
    #: ``refine_mass``) their factor of M(q₀): ``outputs`` then returns (y, qdd, ldl0)
    step_given_qdd: ca.Function
    #: () -> (step, energy, xdot), built on first use: the loops need only the two above, and
    #: a study builds a plant for every vertex and damping matrix
    _others: Callable = field(repr=False, compare=False)

    @functools.cached_property
    def _built(self) -> tuple:
        return self._others()

    @property
    def step(self) -> ca.Function:
        """(x, u, f, m_ped) -> x_next"""
        return self._built[0]

    @property
    def energy(self) -> ca.Function:
        """(x, m_ped) -> mechanical energy T + V (J), constant-tension model"""
        return self._built[1]

    @property
    def xdot(self) -> ca.Function:
        """(x, u, f, m_ped) -> dx/dt, the unsplit continuous model (reference integrators)"""
        return self._built[2]

    @functools.cached_property
    def lifted(self) -> Lifted:
        """``step_given_qdd`` and ``outputs`` with their constants (this bridge's numbers,
        folded in as built) an input ``k`` after ``m_ped`` (:mod:`ribbonopt.simulate.lift`):
        what the compiled loop runs, one library for every bridge of the problem, each
        bridge's arithmetic exactly its own."""
        return lift_constants([self.step_given_qdd, self.outputs], position=4)

    @property
    def n_state(self) -> int:
        return 2 * self.n_dof + (2 * self.n_muscles if self.muscles else 0)

    def y_slices(self) -> dict[str, slice]:
        S, M = self.n_sensors, self.n_muscles
        return {"acc": slice(0, S), "force": slice(S, S + M), "pressure": slice(S + M, S + 2 * M),
                "kappa": slice(S + 2 * M, S + 3 * M), "midspan": slice(S + 3 * M, S + 3 * M + 1)}


def bridge_plant(problem, chain, C_damp: np.ndarray, p_nominal: np.ndarray, q0: np.ndarray, *,
                 muscles: bool = True, substeps: int = 4, structure_substeps: int = 1,
                 damping: bool = True, refine_mass: bool = True) -> BridgePlant:
    """Build the sampled plant. ``q0``: the operating point whose handrail lengths define κ₀.

    ``refine_mass=False``: every Runge–Kutta stage forms and solves its own M(q), as the
    engine did before issue 39 (about 1.8× the operations); the tests' and the
    benchmark's reference for the refined solve.
    """
    n, A = chain.n_dof, chain.n_actuators
    M_ = 2 * A
    Ts = problem.muscle.control.sample_time_s if problem.muscle else problem.tuning.sample_time_s
    ms = problem.muscle
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    f, mp = ca.SX.sym("f", n), ca.SX.sym("m_ped", 3 * chain.layout.n_plates)
    u = ca.SX.sym("u", M_)
    pr = ca.SX.sym("p_abs", M_) if muscles else ca.SX(0, 1)
    sp = ca.SX.sym("spool", M_) if muscles else ca.SX(0, 1)
    x = ca.vertcat(q, qd, pr, sp)
    mass = chain.mass_matrix.expand()
    rhs = chain.rhs.expand() if hasattr(chain.rhs, "expand") else chain.rhs
    ell = chain.handrail_length.expand() if hasattr(chain.handrail_length, "expand") else chain.handrail_length
    jac = chain.handrail_jacobian.expand() if hasattr(chain.handrail_jacobian, "expand") else chain.handrail_jacobian
    ell0 = np.asarray(chain.handrail_length(q0)).ravel()
    pre = np.array([a.pretension_N for a in problem.actuators], float)
    Cd = ca.DM(C_damp if damping else np.zeros((n, n)))

    def forces(qq, qqd, pp):
        """Pair tensions (N), per-muscle contraction (%) and its rate (%/s), per-muscle forces."""
        if not muscles:
            return ca.DM(pre), None, None, None
        L0 = ms.muscle.nominal_length_m
        kap_pair = ms.operating_contraction_pct + 100 * (ell0 - ell(qq)) / L0
        kd_pair = -100 * ca.mtimes(jac(qq), qqd) / L0
        kap = ca.vertcat(*[kap_pair[i // 2] for i in range(M_)])
        kd = ca.vertcat(*[kd_pair[i // 2] for i in range(M_)])
        Fm = ca.vertcat(*[ms.force_map.force((pp[i] - ms.muscle.atmosphere_Pa) * 1e-5, kap[i]) for i in range(M_)])
        pair = ca.vertcat(*[Fm[2 * i] + Fm[2 * i + 1] for i in range(A)])
        return pair, kap, kd, Fm

    def accel(qq, qqd, pair, ff, mm):
        b = rhs(qq, qqd, pair, p_nominal, mm) + ff - ca.mtimes(Cd, qqd)
        return ca.solve(mass(qq, p_nominal, mm), b)

    # In the sampled step, M(q) is factored once per sample, at its start (LDLᵀ; the
    # sensors' accelerations there are that exact solve); a later stage solves with that
    # factor and one refinement by its own M(q) v, which costs O(N) (chain.mass_times)
    # where forming and solving M costs O(N³). Over one 1 ms sample ‖I - M(q₀)⁻¹ M(q)‖ is
    # about 1e-4 at 5 cm/s (the horizontal joint motion is second order in the angles), so
    # the refined stage is exact to about 1e-8 of the acceleration: far inside the step's
    # own error (1e-4 of the peak, docs/simulate.md), the RK4 order unchanged.
    # The outputs hand the factor to the step with the accelerations (the loop passes both).
    mass_times = chain.mass_times
    factor_own = _ldl(_structured_mass(mass_times, x[:n], n, p_nominal, mp))
    ldl_given = ca.SX.sym("ldl0", n * (n + 1) // 2)
    factor_given = _unpack(ldl_given, n)

    def accel_sample(qq, qqd, pair, ff, mm, first: bool, factor=factor_own):
        if not refine_mass:
            return accel(qq, qqd, pair, ff, mm)
        b = rhs(qq, qqd, pair, p_nominal, mm) + ff - ca.mtimes(Cd, qqd)
        a = _ldl_solve(factor, b)
        if not first:
            a = a + _ldl_solve(factor, b - mass_times(qq, a, p_nominal, mm))
        return a

    # Split step: the air (fast, cheap) takes RK4 substeps with the contraction and its rate
    # frozen at the start of the sample; the structure takes RK4 steps in which each
    # muscle's force follows the stage's contraction and a pressure interpolated linearly
    # between the sample's start and end. Coupling error O(Ts²); the bridge sees the air
    # spring's stiffness through F(p, κ(q)) within the step.
    qq0, qqd0 = x[:n], x[n:2 * n]
    if muscles:
        _, kap0, kd0, _ = forces(qq0, qqd0, pr)
        ha = Ts / substeps
        air = ca.vertcat(pr, sp)

        def air_rate(z, _t):
            pp, ss = z[:M_], z[M_:]
            mdot = ca.vertcat(*[valve_mass_flow_kg_s(ms.muscle, ss[i], pp[i]) for i in range(M_)])
            pdot = ca.vertcat(*[pressure_rate_Pa_s(ms.muscle, pp[i], mdot[i], kap0[i], kd0[i]) for i in range(M_)])
            return ca.vertcat(pdot, (u - ss) / ms.muscle.valve_time_constant_s)

        for _ in range(substeps):
            air = rk4_step(air_rate, air, ha)
        air = ca.vertcat(ca.fmax(air[:M_], ms.muscle.atmosphere_Pa), air[M_:])  # vents to atmosphere, not below
        p_end = air[:M_]
    hs = Ts / structure_substeps
    z = ca.vertcat(qq0, qqd0)

    def mech_rate_with(factor):
        def mech_rate(zz, frac):
            qq, qqd = zz[:n], zz[n:]
            pp = pr + frac * (p_end - pr) if muscles else None
            pair, _, _, _ = forces(qq, qqd, pp)
            return ca.vertcat(qqd, accel_sample(qq, qqd, pair, f, mp, first=False, factor=factor))
        return mech_rate

    qdd_given = ca.SX.sym("qdd0", n)

    def mech_steps(first_given: bool):
        zz = z
        mech_rate = mech_rate_with(factor_given if first_given else factor_own)
        for j in range(structure_substeps):
            t0 = j / structure_substeps
            dt = 1.0 / structure_substeps
            # the first stage's acceleration is what the sensors read: the loop passes it in
            k1 = None
            if j == 0:  # at the sample's start: the factored M is M(q) itself
                k1 = ca.vertcat(zz[n:], qdd_given if first_given else accel_sample(
                    zz[:n], zz[n:], forces(zz[:n], zz[n:], pr if muscles else None)[0], f, mp, first=True))
            zz = rk4_step(mech_rate, zz, hs, t0, dt, k1)
        return ca.vertcat(zz, air) if muscles else zz

    xs_given = mech_steps(True)
    # common subexpressions across the RK stages: about a fifth fewer operations
    given_in, given_names = [x, u, f, mp, qdd_given], ["x", "u", "f", "m_ped", "qdd0"]
    if refine_mass:
        given_in, given_names = given_in + [ldl_given], given_names + ["ldl0"]
    step_given = ca.Function("plant_step_qdd", given_in, [ca.cse(xs_given)], given_names, ["x_next"])
    qq, qqd = x[:n], x[n:2 * n]
    pp = x[2 * n:2 * n + M_] if muscles else None
    pair, kap, _, Fm = forces(qq, qqd, pp)
    a = accel_sample(qq, qqd, pair, f, mp, first=True)
    rows = ca.DM(np.asarray(chain.sensor_rows).reshape(len(problem.sensors), n))
    mid = ca.DM(np.asarray(chain.midspan_row).reshape(1, n))
    if muscles:
        y = ca.vertcat(ca.mtimes(rows, a), Fm, pp, kap, ca.mtimes(mid, a))
    else:
        nil = ca.DM.zeros(M_)
        y = ca.vertcat(ca.mtimes(rows, a), ca.DM(np.repeat(pre / 2, 2)), nil, nil, ca.mtimes(mid, a))
    out, out_names = [y, a], ["y", "qdd"]
    if refine_mass:
        out, out_names = out + [_pack(factor_own)], out_names + ["ldl0"]
    outputs = ca.Function("plant_outputs", [x, u, f, mp], ca.cse(out), ["x", "u", "f", "m_ped"], out_names)

    def others():
        step = ca.Function("plant_step", [x, u, f, mp], [ca.cse(mech_steps(False))], ["x", "u", "f", "m_ped"], ["x_next"])
        T = chain.kinetic(qq, qqd, p_nominal, mp)
        V = chain.potential(qq, ca.DM(pre), p_nominal, mp)
        energy = ca.Function("energy", [x, mp], [T + V], ["x", "m_ped"], ["E"])
        parts = [qqd, accel(qq, qqd, pair, f, mp)]
        if muscles:
            _, kapc, kdc, _ = forces(qq, qqd, pp)
            ss = x[2 * n + M_:]
            mdot = ca.vertcat(*[valve_mass_flow_kg_s(ms.muscle, ss[i], pp[i]) for i in range(M_)])
            parts += [ca.vertcat(*[pressure_rate_Pa_s(ms.muscle, pp[i], mdot[i], kapc[i], kdc[i]) for i in range(M_)]),
                      (u - ss) / ms.muscle.valve_time_constant_s]
        xdot = ca.Function("plant_xdot", [x, u, f, mp], [ca.vertcat(*parts)], ["x", "u", "f", "m_ped"], ["xdot"])
        return step, energy, xdot

    return BridgePlant(outputs, n, len(problem.sensors), M_, muscles, Ts, substeps, step_given, others)


def _structured_mass(mass_times, q, n: int, p, mp):
    """M(q) column by column from M(q) eⱼ: about 40 % fewer operations than the product
    of the dense Jacobians (zeros of the unit vectors fold away)."""
    return ca.horzcat(*[mass_times(q, ca.DM(np.eye(n)[:, j]), p, mp) for j in range(n)])


def _ldl(M):
    """LDLᵀ of a symmetric positive definite SX matrix (no pivoting: M is a mass matrix),
    as (L's rows, 1/D)."""
    n = M.size1()
    L = [[None] * n for _ in range(n)]
    d = [None] * n
    for j in range(n):
        d[j] = M[j, j] - sum((L[j][k] ** 2 * d[k] for k in range(j)), ca.SX(0))
        for i in range(j + 1, n):
            L[i][j] = (M[i, j] - sum((L[i][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))) / d[j]
    # the stages multiply by 1/d: a division's latency is on every stage's critical path
    return L, [1 / dj for dj in d]


def _pack(factor):
    """L's strict lower triangle row by row, then 1/D: n (n + 1) / 2 numbers."""
    L, dinv = factor
    return ca.vertcat(*[L[i][k] for i in range(len(dinv)) for k in range(i)], *dinv)


def _unpack(v, n: int):
    L = [[None] * n for _ in range(n)]
    j = 0
    for i in range(n):
        for k in range(i):
            L[i][k] = v[j]
            j += 1
    return L, [v[j + i] for i in range(n)]


def _ldl_solve(factor, b):
    L, dinv = factor
    n = len(dinv)
    y = [None] * n
    for i in range(n):
        y[i] = b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = y[i] * dinv[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
    return ca.vertcat(*x)
