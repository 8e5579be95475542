"""Time simulation of a modal bridge with inertial actuators, their limits included.

The closed loop of :mod:`ribbonopt.model.modal` (retained modes, people standing as mass)
with each proof-mass actuator of :mod:`ribbonopt.actuator.inertial` and the designed
controller (the tuner's own discrete state space, :func:`controller_ss`), sample by
sample. Unlike the tuner's linear plant, the limits act:

* **force**: the command is clipped to ± ``force_limit_N`` before the amplifier (the
  amplifier's current limit);
* **stroke**: beyond ± ``stroke_limit_m`` of relative travel the mass meets an end stop,
  a stiff spring (``END_STOP_HZ`` with the moving mass) between mass and deck, so an
  exceeding run shows the impacts in the deck's response instead of passing unnoticed.

The controller runs with its stroke limiter (:mod:`ribbonopt.codegen.stroke_limiter`, the
C package's own arithmetic in double) between the linear law and the clip, observing the
mass from the command and the loop's sensor as the runtime does. Each run reports the peak
stroke and command, whether either limit was reached, the time spent there and the time
the limiter acted. The structure takes RK4 substeps with the command held over the sample
(zero-order hold, as the tuner's sampled plant); a whole-sample amplifier latency is a
queue (a fraction of a sample is rounded, unlike the tuner's exact treatment).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ribbonopt.codegen.stroke_limiter import StrokeLimiter, stroke_limiter_constants
from ribbonopt.control.loop.structure import ControllerParams, controller_ss
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["ModalRun", "simulate_modal", "END_STOP_HZ"]

#: The end stop's spring with the moving mass, far above the bridge's modes and below what
#: two RK4 substeps of a 1 ms sample resolve (and the 500 Hz amplifier's pole: ω h = 1.6 < 2.8).
END_STOP_HZ = 30.0


@dataclass(frozen=True)
class ModalRun:
    """One run. Arrays are per sample (n,) or (n, k)."""

    t_s: np.ndarray
    modal_m: np.ndarray  # (n, modes) modal amplitudes η
    sensors: np.ndarray  # (n, sensors) what each sensor reads (its kind's unit)
    midspan_acceleration_m_per_s2: np.ndarray  # (n,)
    stroke_m: np.ndarray  # (n, actuators) mass travel relative to the deck
    command_N: np.ndarray  # (n, actuators) the controller's output, before the clip
    coil_force_N: np.ndarray  # (n, actuators)
    stroke_limit_m: float
    force_limit_N: float
    #: (n, actuators) the stroke limiter's predicted peak travel (None: no limiter ran)
    stroke_estimate_m: np.ndarray | None = None
    limiter_start_m: float = math.inf  # the limiter's s₀ (inf: none)
    #: (n, actuators) the observer's travel r̂ (None: no limiter ran), against ``stroke_m``
    stroke_observed_m: np.ndarray | None = None

    @property
    def stroke_limited_s(self) -> float:
        """Time the limiter changed a command (its predicted peak above the start)."""
        return 0.0 if self.stroke_estimate_m is None else self._time(self.stroke_estimate_m > self.limiter_start_m)

    @property
    def peak_stroke_m(self) -> float:
        return float(np.max(np.abs(self.stroke_m))) if self.stroke_m.size else 0.0

    @property
    def peak_command_N(self) -> float:
        return float(np.max(np.abs(self.command_N))) if self.command_N.size else 0.0

    def _time(self, over: np.ndarray) -> float:
        dt = self.t_s[1] - self.t_s[0] if self.t_s.size > 1 else 0.0
        return float(np.any(over, axis=1).sum() * dt) if over.size else 0.0

    @property
    def stroke_saturated_s(self) -> float:
        return self._time(np.abs(self.stroke_m) > self.stroke_limit_m)

    @property
    def force_saturated_s(self) -> float:
        return self._time(np.abs(self.command_N) > self.force_limit_N)

    def summary(self) -> dict:
        return {"peak_stroke_m": self.peak_stroke_m, "stroke_limit_m": self.stroke_limit_m,
                "stroke_exceeded": self.peak_stroke_m > self.stroke_limit_m,
                "stroke_saturated_s": self.stroke_saturated_s,
                "peak_command_N": self.peak_command_N, "force_limit_N": self.force_limit_N,
                "force_saturated": self.peak_command_N > self.force_limit_N,
                "force_saturated_s": self.force_saturated_s, "stroke_limited_s": self.stroke_limited_s,
                "peak_midspan_acceleration_m_per_s2": float(np.max(np.abs(self.midspan_acceleration_m_per_s2)))}


def simulate_modal(problem: Problem, params: ControllerParams | None, duration_s: float, *,
                   force_N=None, force_position_m: float | None = None, load_vector=None, eta0_m=None,
                   scenario: PedestrianScenario | None = None, substeps: int = 2, modal_force_N=None,
                   moving=None, noise=None) -> ModalRun:
    """Simulate ``duration_s`` of the closed loop (``params`` None: actuators installed,
    no feedback).

    Parameters
    ----------
    force_N : callable t → N, or None
        a vertical point load (positive up) at ``force_position_m`` (default midspan), or
        the factor of ``load_vector`` (generalised forces per unit, one per mode: a
        distributed load such as a code's crowd), evaluated within each sample.
    modal_force_N : (samples, modes) array, or None
        generalised forces held over each sample (the design codes' loads as
        :mod:`ribbonopt.simulate.modal_loads` samples them); instead of ``force_N``.
    moving : (mass_kg, positions_m) or None
        one mass moving along the deck, its position per sample (NaN: off the deck), added
        to the mass matrix (and the weight stiffening) at its place each sample.
    noise : (samples, sensors) array added to what the sensors read, or None.
    eta0_m : (modes,) initial modal amplitudes (unit-peak shapes, m), the rest at rest.
    scenario : people standing on the deck (their mass; the damping as the model's).

    While the travel stays inside the stroke the step is the linear system's exact
    zero-order-hold transition over the sample (the load and the command held, as the
    tuner's sampled plant); a sample that starts or ends beyond it, where the end stops
    act, is integrated by ``substeps`` RK4 steps instead, as is every sample of a
    ``force_N`` callable and every sample a moving mass is on the deck.
    """
    if problem.bridge.kind != "modal" or problem.inertial is None:
        raise ValueError("simulate_modal needs a modal bridge with inertial actuators")
    if force_N is not None and modal_force_N is not None:
        raise ValueError("give force_N or modal_force_N, not both")
    sc = scenario or PedestrianScenario("empty")
    res = analyse_model(problem, sc)
    lin, a = res.linear, problem.inertial
    n, na = lin.M.shape[0], lin.B.shape[1]
    K0, Cd, Bp = lin.K, res.C, lin.B  # Bp: (n, na) point-force columns = attachment rows transposed
    W = Bp.T
    layout = res.chain.layout
    k_s, c_s, m_a = a.suspension_stiffness_N_per_m, a.suspension_damping_Ns_per_m, a.moving_mass_kg
    k_stop = m_a * (2 * math.pi * END_STOP_HZ) ** 2
    tau = 1.0 / (2 * math.pi * a.amplifier_bandwidth_hz)
    L = problem.bridge.length_m
    row_load = np.asarray(load_vector, float) if load_vector is not None else \
        layout.interpolation_row(L / 2 if force_position_m is None else force_position_m)
    mid = res.chain.midspan_row
    Ts = problem.tuning.sample_time_s if params is None else params.sample_time_s
    lag = int(round(a.latency_s / Ts))
    steps = int(round(duration_s / Ts))
    h = Ts / substeps
    N = 2 * n + 3 * na

    def matrices(k):
        """M⁻¹ and K at sample k (the moving mass where it stands then)."""
        if moving is None or not np.isfinite(moving[1][k]):
            return Minv0, K0
        phi = layout.interpolation_row(float(moving[1][k]))
        K = K0 if layout.stiffening is None else K0 + moving[0] * layout.stiffening_at([moving[1][k]])[0]
        return np.linalg.inv(lin.M + moving[0] * np.outer(phi, phi)), K

    def rates(x, u, g, Minv, K, stops=True):
        eta, deta = x[:n], x[n:2 * n]
        z, dz, f = x[2 * n:2 * n + na], x[2 * n + na:2 * n + 2 * na], x[2 * n + 2 * na:]
        r, dr = z - W @ eta, dz - W @ deta
        stop = k_stop * (np.sign(r) * np.maximum(np.abs(r) - a.stroke_limit_m, 0.0)) if stops else 0.0
        on_deck = f + k_s * r + c_s * dr + stop  # the actuator's force on the deck (up)
        ddeta = Minv @ (-K @ eta - Cd @ deta + Bp @ on_deck + g)
        return np.concatenate([deta, ddeta, dz, (-(k_s * r + c_s * dr + stop) - f) / m_a, (u - f) / tau]), ddeta

    def transition(Minv, K):  # rates() is affine without the end stops: its columns are A's
        """Exact ZOH step of the linear system (no end stop): x⁺ = Φ x + Γ [u; g]."""
        from scipy.linalg import expm

        cols = [rates(e, np.zeros(na), np.zeros(n), Minv, K, False)[0] for e in np.eye(N)]
        cols += [rates(np.zeros(N), e, np.zeros(n), Minv, K, False)[0] for e in np.eye(na)]
        cols += [rates(np.zeros(N), np.zeros(na), e, Minv, K, False)[0] for e in np.eye(n)]
        big = np.zeros((N + na + n,) * 2)
        big[:N] = np.column_stack(cols)
        E = expm(big * Ts)
        return E[:N, :N], E[:N, N:]

    Minv0 = np.linalg.inv(lin.M)
    exact0 = transition(Minv0, K0) if force_N is None else None
    names_a, names_s = [x.name for x in problem.actuators], [x.name for x in problem.sensors]
    ia = names_a.index(problem.tuning.actuator) if problem.tuning.actuator else 0
    isen = names_s.index(problem.tuning.sensor) if problem.tuning.sensor else 0
    if params is not None:
        if len(params.gains_Ns_per_m) != 1:
            raise ValueError("simulate_modal runs the single loop (one channel)")
        Ac, Bc, Cc, Dc = controller_ss(params)
    xc = np.zeros(Ac.shape[0]) if params is not None else None
    lim_consts = stroke_limiter_constants(problem, Ts) if params is not None else None
    limiter = StrokeLimiter(lim_consts) if lim_consts is not None else None
    zero_off = np.zeros(len(problem.sensors))
    out_est = np.zeros((steps, na)) if limiter is not None else None
    out_obs = np.zeros((steps, na)) if limiter is not None else None
    x = np.zeros(N)
    if eta0_m is not None:
        x[:n] = np.asarray(eta0_m, float)
        x[2 * n:2 * n + na] = W @ x[:n]  # the masses start at rest on their suspensions, relative travel 0
    kinds = [s.kind for s in problem.sensors]
    rows = lin.sensor_rows
    queue = [np.zeros(na)] * lag
    out_eta, out_y, out_mid = np.zeros((steps, n)), np.zeros((steps, len(kinds))), np.zeros(steps)
    out_r, out_u, out_f = np.zeros((steps, na)), np.zeros((steps, na)), np.zeros((steps, na))
    u_held = np.zeros(na)
    zero_g = np.zeros(n)
    travel = lambda x: x[2 * n:2 * n + na] - W @ x[:n]  # noqa: E731
    for k in range(steps):
        t = k * Ts
        Minv, K = matrices(k)
        g = modal_force_N[k] if modal_force_N is not None else (force_N(t) * row_load if force_N is not None
                                                                else zero_g)
        _, ddeta = rates(x, u_held, g, Minv, K)
        y = np.array([r @ (x[:n] if kd == "displacement" else x[n:2 * n] if kd == "velocity" else ddeta)
                      for r, kd in zip(rows, kinds)])
        if noise is not None:
            y = y + noise[k]
        cmd = np.zeros(na)
        if params is not None:  # the tuning's loop: its sensor drives its actuator
            yin = y[isen:isen + 1]
            cmd[ia] = (Cc @ xc + Dc @ yin)[0]
            xc = Ac @ xc + Bc @ yin
        if limiter is not None:  # as the runtime: observe, scale, then the coil's clip
            for i in range(na):
                out_est[k, i], _ = limiter.advance(i, y, zero_off, True)
                out_obs[k, i] = limiter.x[i][1]
                cmd[i] = limiter.scale(i, cmd[i], out_est[k, i])[0]
        queue.append(np.clip(cmd, -a.force_limit_N, a.force_limit_N))
        if limiter is not None:
            for i in range(na):
                limiter.applied(i, float(queue[-1][i]))
            limiter.end_sample()
        u_held = queue.pop(0)
        out_eta[k], out_y[k], out_mid[k] = x[:n], y, mid @ ddeta
        out_r[k], out_u[k], out_f[k] = travel(x), cmd, x[2 * n + 2 * na:]
        if force_N is None and Minv is Minv0:  # a moving mass: RK4, cheaper than a transition per sample
            Phi, Gam = exact0
            x_next = Phi @ x + Gam @ np.concatenate([u_held, g])
            if np.all(np.abs(out_r[k]) <= a.stroke_limit_m) and np.all(np.abs(travel(x_next)) <= a.stroke_limit_m):
                x = x_next
                continue
        for j in range(substeps):  # RK4, the command held; the end stops act
            tj = t + j * h
            gj = (lambda s: force_N(s) * row_load) if force_N is not None else (lambda s: g)
            k1, _ = rates(x, u_held, gj(tj), Minv, K)
            k2, _ = rates(x + 0.5 * h * k1, u_held, gj(tj + 0.5 * h), Minv, K)
            k3, _ = rates(x + 0.5 * h * k2, u_held, gj(tj + 0.5 * h), Minv, K)
            k4, _ = rates(x + h * k3, u_held, gj(tj + h), Minv, K)
            x = x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
    return ModalRun(np.arange(steps) * Ts, out_eta, out_y, out_mid, out_r, out_u, out_f, a.stroke_limit_m,
                    a.force_limit_N, out_est, lim_consts.start_m if lim_consts is not None else math.inf, out_obs)
