"""Subsidiary force control of one muscle by exact (input–output) linearisation.

Force F(p, κ) is affine in pressure, so Ḟ = F_p ṗ + F_κ κ̇ with ṗ from the polytropic air
model. The controller asks for Ḟ = ν, ν = Ḟ_ref + k_p e + k_i ∫e (e = F_ref − F), solves
for the mass flow that gives it, and inverts the valve's flow map for the spool command.
The spool's own lag, the sampling and the flow limits are what it does not cancel; they
set the bandwidth of the loop.

``ForceController`` is sampled (Ts) and batched over leading array dimensions. The
plant (`MusclePlant`) integrates pressure and spool with RK4 between samples, compiled
in CasADi.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ribbonopt.actuator.forcemap import PhysicsMap, SarosiMap
from ribbonopt.actuator.inertial import amplifier_loop
from ribbonopt.actuator.pneumatics import (
    R_AIR,
    LoopModel,
    MuscleSpec,
    dvolume_dkappa_m3_per_pct,
    max_mass_flow_kg_s,
    pressure_rate_Pa_s,
    valve_mass_flow_kg_s,
    volume_m3,
)
from ribbonopt.integrate import rk4_step

__all__ = ["equilibrium_pressure", "ForceControlSpec", "ForceController", "ControllerState", "MusclePlant", "simulate_force_loop",
           "ForceLoopResponse", "force_loop_response", "equivalent_loop",
           "operating_force_N"]


@dataclass(frozen=True)
class ForceControlSpec:
    sample_time_s: float = 1e-3
    bandwidth_hz: float = 20.0  # k_p = 2π · bandwidth
    integral_time_s: float = 0.05  # k_i = k_p / T_i
    feedforward: bool = True  # use the backward difference of F_ref as Ḟ_ref
    min_force_N: float = 30.0  # per muscle, keeps it taut

    @property
    def k_p(self) -> float:
        return 2 * math.pi * self.bandwidth_hz

    @property
    def k_i(self) -> float:
        return self.k_p / self.integral_time_s


@dataclass
class ControllerState:
    integral_Ns: np.ndarray
    previous_ref_N: np.ndarray
    saturated: np.ndarray


@dataclass(frozen=True)
class ForceController:
    force_map: SarosiMap | PhysicsMap
    muscle: MuscleSpec
    spec: ForceControlSpec = field(default_factory=ForceControlSpec)

    def initial_state(self, shape=(), F_ref0=0.0) -> ControllerState:
        return ControllerState(np.zeros(shape), np.full(shape, float(F_ref0)), np.zeros(shape, bool))

    def reference_limits(self, kappa_pct):
        """Forces the muscle can hold at this contraction: [F_min, F(p_max, κ)] (N)."""
        f_max = np.asarray(self.force_map.force(self.muscle.max_pressure_bar, kappa_pct), float)
        return self.spec.min_force_N, np.maximum(f_max, self.spec.min_force_N)

    def step(self, st: ControllerState, F_ref, F_meas, p_abs, kappa_pct, kappa_rate_pct_s):
        """One sample: returns (spool command in [-1, 1], new state). Pure, batched."""
        m, s, fm = self.muscle, self.spec, self.force_map
        lo, hi = self.reference_limits(kappa_pct)
        F_ref = np.clip(F_ref, lo, hi)  # tension only, and never slack
        e = F_ref - F_meas
        dref = (F_ref - st.previous_ref_N) / s.sample_time_s if s.feedforward else 0.0
        nu = dref + s.k_p * e + s.k_i * st.integral_Ns
        Fp = np.asarray(fm.dF_dp(kappa_pct), float) * 1e-5  # N/Pa
        Fk = np.asarray(fm.dF_dkappa((p_abs - m.atmosphere_Pa) * 1e-5, kappa_pct), float)
        Fp = np.maximum(Fp, 1e-9)  # the map is increasing in pressure on its range
        pdot = (nu - Fk * kappa_rate_pct_s) / Fp
        V = volume_m3(m, kappa_pct)
        Vd = dvolume_dkappa_m3_per_pct(m, kappa_pct) * kappa_rate_pct_s
        n = m.polytropic_index
        mdot = V / (n * R_AIR * m.temperature_K) * (pdot + n * p_abs * Vd / V)
        fill = max_mass_flow_kg_s(m, p_abs, True)
        vent = np.maximum(max_mass_flow_kg_s(m, p_abs, False), 1e-12)
        spool = np.where(mdot >= 0, mdot / np.maximum(fill, 1e-12), mdot / vent)
        p_max_abs = m.max_pressure_bar * 1e5 + m.atmosphere_Pa
        spool = np.where((p_abs >= p_max_abs) & (spool > 0), 0.0, spool)  # relief: never above p_max
        sat = np.abs(spool) >= 1.0
        spool = np.clip(spool, -1.0, 1.0)
        # conditional integration: freeze the integral while saturated in the direction of e
        grow = ~(sat & (np.sign(spool) == np.sign(e)))
        integral = st.integral_Ns + np.where(grow, e * s.sample_time_s, 0.0)
        return spool, ControllerState(integral, np.asarray(F_ref, float), sat)


class MusclePlant:
    """Pressure and spool of one muscle, RK4 over one sample, compiled once per spec."""

    def __init__(self, muscle: MuscleSpec, sample_time_s: float, substeps: int = 5):
        self.muscle, self.Ts = muscle, sample_time_s
        x = ca.SX.sym("x", 2)  # p_abs (Pa), spool (-)
        u = ca.SX.sym("u")
        k, kd = ca.SX.sym("kappa"), ca.SX.sym("kappa_rate")

        def f(xx, _t):
            mdot = valve_mass_flow_kg_s(muscle, xx[1], xx[0])
            return ca.vertcat(pressure_rate_Pa_s(muscle, xx[0], mdot, k, kd),
                              (u - xx[1]) / muscle.valve_time_constant_s)

        h = sample_time_s / substeps
        xs = x
        for _ in range(substeps):
            xs = rk4_step(f, xs, h)
        pa = muscle.atmosphere_Pa
        xs = ca.vertcat(ca.fmax(xs[0], pa), xs[1])  # a muscle vents to atmosphere, not below
        self.step_fn = ca.Function("muscle_step", [x, u, k, kd], [xs], ["x", "u", "kappa", "kappa_rate"], ["xf"])
        self._mapped: dict[int, ca.Function] = {}

    def step(self, x: np.ndarray, u, kappa, kappa_rate) -> np.ndarray:
        """x shape (2, B); inputs shape (B,) or scalars."""
        B = x.shape[1]
        fn = self._mapped.get(B)
        if fn is None:
            fn = self._mapped[B] = self.step_fn.map(B)
        bc = lambda v: np.broadcast_to(np.asarray(v, float), (B,)).reshape(1, B)
        return np.asarray(fn(x, bc(u), bc(kappa), bc(kappa_rate)))


def equilibrium_pressure(fm, muscle: MuscleSpec, F: np.ndarray, kappa) -> np.ndarray:
    a = np.asarray(fm.alpha(kappa), float)
    b = np.asarray(fm.beta(kappa), float)
    return (F - b) / a * 1e5 + muscle.atmosphere_Pa


def simulate_force_loop(ctrl: ForceController, t_s: np.ndarray, F_ref: np.ndarray, kappa_pct: np.ndarray,
                        kappa_rate_pct_s: np.ndarray | None = None, plant: MusclePlant | None = None) -> dict:
    """Closed force loop against the nonlinear muscle; batched over the last axis.

    ``F_ref`` and ``kappa_pct`` have shape (n_samples, B) (or (n_samples,)). Starts in
    equilibrium at the first reference. Returns arrays force_N, pressure_bar, spool,
    command, saturated, each shape (n_samples, B).
    """
    F_ref = np.atleast_2d(np.asarray(F_ref, float).T).T
    n, B = F_ref.shape
    kap = np.broadcast_to(np.atleast_2d(np.asarray(kappa_pct, float).T).T, (n, B))
    kd = np.zeros((n, B)) if kappa_rate_pct_s is None else np.broadcast_to(
        np.atleast_2d(np.asarray(kappa_rate_pct_s, float).T).T, (n, B))
    plant = plant or MusclePlant(ctrl.muscle, ctrl.spec.sample_time_s)
    fm, m = ctrl.force_map, ctrl.muscle
    lo, hi = ctrl.reference_limits(kap[0])
    F0 = np.clip(F_ref[0], lo, hi)
    x = np.vstack([equilibrium_pressure(fm, m, F0, kap[0]), np.zeros(B)])
    st = ctrl.initial_state((B,), 0.0)
    st = ControllerState(st.integral_Ns, F0.copy(), st.saturated)
    out = {k: np.empty((n, B)) for k in ("force_N", "pressure_bar", "spool", "command", "saturated")}
    for i in range(n):
        F = np.asarray(fm.force((x[0] - m.atmosphere_Pa) * 1e-5, kap[i]), float)
        u, st = ctrl.step(st, F_ref[i], F, x[0], kap[i], kd[i])
        out["force_N"][i], out["pressure_bar"][i] = F, (x[0] - m.atmosphere_Pa) * 1e-5
        out["spool"][i], out["command"][i], out["saturated"][i] = x[1], u, st.saturated
        x = plant.step(x, u, kap[i], kd[i])
    return out


@dataclass(frozen=True)
class ForceLoopResponse:
    """Measured small-signal response of the closed force loop, and its reduced model."""

    frequencies_hz: np.ndarray
    gain: np.ndarray
    phase_deg: np.ndarray
    bandwidth_hz: float  # -3 dB; inf if not reached in the band
    equivalent: LoopModel
    operating_force_N: float
    operating_contraction_pct: float
    amplitude_N: float

    def phase_lag_at(self, f_hz) -> np.ndarray:
        return -np.interp(f_hz, self.frequencies_hz, self.phase_deg)

    def to_json(self) -> dict:
        return {"frequencies_hz": self.frequencies_hz.tolist(), "gain": self.gain.tolist(),
                "phase_deg": self.phase_deg.tolist(), "bandwidth_hz": self.bandwidth_hz,
                "equivalent_model": "(1 + a s) / (1 + b s + c s^2) exp(-s delay)",
                "equivalent_a_s": self.equivalent.a_s, "equivalent_b_s": self.equivalent.b_s,
                "equivalent_c_s2": self.equivalent.c_s2, "equivalent_delay_s": self.equivalent.delay_s, "operating_force_N": self.operating_force_N,
                "operating_contraction_pct": self.operating_contraction_pct, "amplitude_N": self.amplitude_N}


def _crossing_hz(f: np.ndarray, gain: np.ndarray, level: float) -> float:
    """First frequency where the gain falls below ``level`` (log interpolation); inf if never."""
    idx = np.nonzero(gain < level)[0]
    if idx.size == 0:
        return math.inf
    j = int(idx[0])
    if j == 0:
        return float(f[0])
    x = (np.log(level) - np.log(gain[j - 1])) / (np.log(gain[j]) - np.log(gain[j - 1]))
    return float(np.exp(np.log(f[j - 1]) + x * (np.log(f[j]) - np.log(f[j - 1]))))


#: responses already simulated in this process, by :func:`_response_key` (a study's actuator
#: stage and its tune stage ask for the same one: 4000 steps of the nonlinear loop, 1–2 s)
_RESPONSES: dict[str, ForceLoopResponse] = {}
_RESPONSES_KEPT = 8


def _response_key(*inputs) -> str | None:
    """A digest of everything the response depends on; None if it cannot be pickled."""
    import hashlib
    import pickle

    try:
        return hashlib.sha256(pickle.dumps(inputs, protocol=4)).hexdigest()
    except (pickle.PicklingError, TypeError, AttributeError):
        return None


def _copied(r: ForceLoopResponse) -> ForceLoopResponse:
    return ForceLoopResponse(r.frequencies_hz.copy(), r.gain.copy(), r.phase_deg.copy(), r.bandwidth_hz, r.equivalent,
                             r.operating_force_N, r.operating_contraction_pct, r.amplitude_N)


def force_loop_response(ctrl: ForceController, F0_N: float, kappa_pct: float, amplitude_N: float = 20.0,
                        frequencies_hz=None, duration_s: float = 4.0) -> ForceLoopResponse:
    """Sine tracking at each frequency (one batched simulation), gain and phase by
    least squares over the settled second half, then a fit of :class:`LoopModel`.
    Simulated once per process for the same inputs (a copy of the first result after)."""
    f = np.asarray(frequencies_hz if frequencies_hz is not None else np.geomspace(0.5, 80.0, 22), float)
    key = _response_key(ctrl, float(F0_N), float(kappa_pct), float(amplitude_N), f, float(duration_s))
    if key is not None and key in _RESPONSES:
        return _copied(_RESPONSES[key])
    r = _simulated_response(ctrl, F0_N, kappa_pct, amplitude_N, f, duration_s)
    if key is not None:
        if len(_RESPONSES) >= _RESPONSES_KEPT:
            _RESPONSES.pop(next(iter(_RESPONSES)))
        _RESPONSES[key] = _copied(r)
    return r


def _simulated_response(ctrl: ForceController, F0_N: float, kappa_pct: float, amplitude_N: float, f: np.ndarray,
                        duration_s: float) -> ForceLoopResponse:
    from scipy.optimize import least_squares

    Ts = ctrl.spec.sample_time_s
    t = np.arange(0.0, duration_s, Ts)
    ref = F0_N + amplitude_N * np.sin(2 * np.pi * np.outer(t, f))
    sim = simulate_force_loop(ctrl, t, ref, np.full(len(t), kappa_pct))
    keep = t >= duration_s / 2
    G = np.empty(len(f), complex)
    for j, fj in enumerate(f):
        w = 2 * np.pi * fj * t[keep]
        A = np.column_stack([np.sin(w), np.cos(w), np.ones_like(w)])
        cy = np.linalg.lstsq(A, sim["force_N"][keep, j], rcond=None)[0]
        G[j] = (cy[0] + 1j * cy[1]) / amplitude_N  # sin → 1, cos → j
    gain, phase = np.abs(G), np.degrees(np.unwrap(np.angle(G)))
    bw = _crossing_hz(f, gain, 1 / math.sqrt(2))
    band = gain > 0.5  # fit the reduced model where the loop still passes the signal

    def resid(x):
        m = LoopModel(*x).response(f[band])
        return np.r_[(m - G[band]).real, (m - G[band]).imag]

    k_p, tv = ctrl.spec.k_p, ctrl.muscle.valve_time_constant_s
    x0 = [1 / k_p if ctrl.spec.feedforward else 0.0, 1 / k_p, tv / k_p, Ts / 2]
    fit = least_squares(resid, x0, bounds=([0, 0, 0, 0], [1, 1, 1, 0.1]), x_scale=np.maximum(x0, 1e-5))
    return ForceLoopResponse(f, gain, phase, bw, LoopModel(*map(float, fit.x)),
                             F0_N, kappa_pct, amplitude_N)


def operating_force_N(problem) -> float:
    """One muscle's force at the operating point: half the largest pair pre-tension,
    kept clear of the minimum force so the loop is linearised where it works."""
    ms = problem.muscle
    F0 = max(a.pretension_N for a in problem.actuators) / 2 if problem.actuators else 300.0
    return max(F0, ms.control.min_force_N + 50.0)


def equivalent_loop(problem) -> ForceLoopResponse:
    """The force loop of a problem's muscles at the pair pre-tension (what tuning uses);
    for inertial actuators their amplifier, exactly the model (no simulation to fit)."""
    if problem.inertial is not None:
        m = amplifier_loop(problem.inertial)
        f = np.geomspace(0.5, 80.0, 22)
        G = m.response(f)
        return ForceLoopResponse(f, np.abs(G), np.degrees(np.unwrap(np.angle(G))),
                                 problem.inertial.amplifier_bandwidth_hz, m, 0.0, 0.0, 0.0)
    ms = problem.muscle
    ctrl = ForceController(ms.force_map, ms.muscle, ms.control)
    return force_loop_response(ctrl, operating_force_N(problem), ms.operating_contraction_pct)
