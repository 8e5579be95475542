"""The stroke limiter of inertial actuators: a model-based observer of each proof mass's
travel and a command gain scheduled on it (docs/modal-bridge.md, "The stroke limiter").

The observer runs the actuator's own linear model (:mod:`ribbonopt.actuator.inertial`) on
what the controller knows without an extra sensor: the command it gave (held over the
sample, as the amplifier receives it, after the amplifier's latency in whole samples) and the deck's acceleration
at the actuator,
estimated from the loop's accelerometer by the empty deck's mode 1 (ρ, as the tuner's
stroke constraint) and taken as linear between samples. With x = [f, r, ṙ] (the coil
force, the mass's travel relative to the deck and its rate)::

    τ ḟ = u − f,        m r̈ + c ṙ + k r = −f − m ẅ,

discretised exactly for a held u and an ẅ linear over the sample, so each sample is
``x⁺ = Φ x + Γ [u_prev, a_prev, a_now]``.

Scaling the command alone does not keep a mass off its stops: above the suspension's
frequency the mass is mass-controlled, the coil's force is what turns it round, and a
command cut while the mass flies outward leaves only the soft suspension to stop it (on
the generic footbridge's free decay a gain scheduled on the travel's amplitude still hit
the stops at 82 mm). So the limiter acts on the **predicted peak**, the distance from the centre of the
point where the brake force F_b would stop the mass,

    r_stop = r + ṙ |ṙ| m / (2 F_b),   p = |r_stop|,

(continuous in r and ṙ: moving outward it is the travel plus the stopping distance, moving
inward fast it is where the mass would come to rest beyond the centre), and above s₀ blends
the linear command into a brake against the mass's velocity while it moves towards that
point's side,

    u = g u_lin + (1 − g) F_b sat(ṙ / v_b) [r_stop ṙ > 0],   g = 1 − 3t² + 2t³,  t = (p − s₀)/(s₁ − s₀) in [0, 1],

(g is C¹ in p, and the brake's switch at r_stop = 0 lies where g = 1, so the command is
continuous; g = 1 below s₀ and the command is then not touched at all, g = 0 from s₁ on),
v_b = √(2 F_b β (s₁ − s₀)/m) the speed the brake stops from within a fraction β = 0.1 of
the limiter's band (:data:`BRAKE_BAND_FRACTION`), so the brake is at full force over nearly
all of a stop, as p assumes. The brake
pushes the deck up when the mass moves up (f > 0 decelerates it: m r̈ = −f − …).

:class:`StrokeLimiter` is the one implementation the twin (double and float, operation
for operation as the C code's ``RO_STROKE_LIMITER`` block) and the modal simulation run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ribbonopt.actuator.inertial import InertialActuatorSpec
from ribbonopt.errors import ProblemError

#: v_b is the speed the brake stops the mass from within this fraction of the limiter's band
#: (s₁ − s₀): so small that the brake is at full force over nearly all of a stop, as the
#: predicted peak assumes (a brake that fell off linearly from 2 v_b would stop the mass
#: later than predicted, and on the generic footbridge's TC3 it did, into the stops)
BRAKE_BAND_FRACTION = 0.1

__all__ = ["BRAKE_BAND_FRACTION", "StrokeLimiterConstants", "stroke_limiter_constants", "observer_matrices", "StrokeLimiter",
           "limiter_gain"]


@dataclass(frozen=True)
class StrokeLimiterConstants:
    """The numbers the limiter runs on (the C code's ``stroke_*`` parameters)."""

    phi: tuple[tuple[float, float, float], ...]  # (3, 3) observer transition over one sample
    gamma: tuple[tuple[float, float, float], ...]  # (3, 3): columns u_prev, a_prev, a_now
    deck_weights: tuple[tuple[float, ...], ...]  # (actuators, sensors): ẅ at actuator i = Σ_s W[i][s] a_s
    start_m: float  # s₀: the blend starts above this predicted peak
    end_m: float  # s₁: the command is the brake alone from this predicted peak on
    brake_N: float  # F_b
    moving_mass_kg: float
    #: the amplifier's latency in whole samples: the observer's command is the one given
    #: this many samples before the last (a fraction of a sample is rounded, as the simulation does)
    lag_samples: int = 0

    @property
    def stop_s2_per_m(self) -> float:
        """m / (2 F_b): the stopping distance per (m/s)²."""
        return self.moving_mass_kg / (2.0 * self.brake_N)

    @property
    def inv_brake_speed_s_per_m(self) -> float:
        """1 / v_b."""
        return 1.0 / math.sqrt(2.0 * self.brake_N * BRAKE_BAND_FRACTION * (self.end_m - self.start_m) / self.moving_mass_kg)

    @property
    def inv_span_per_m(self) -> float:
        return 1.0 / (self.end_m - self.start_m)


def observer_matrices(spec: InertialActuatorSpec, sample_time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Γ) of the observer: the exact step of x = [f, r, ṙ] over ``sample_time_s`` with
    the command held and the deck's acceleration linear from a_prev to a_now."""
    m, k, c = spec.moving_mass_kg, spec.suspension_stiffness_N_per_m, spec.suspension_damping_Ns_per_m
    tau = 1.0 / (2 * math.pi * spec.amplifier_bandwidth_hz)
    Ts = sample_time_s
    # states [f, r, ṙ, u, a, d]: u held, a rising by d over the sample (ȧ = d / Ts)
    M = np.zeros((6, 6))
    M[0, 0], M[0, 3] = -1.0 / tau, 1.0 / tau
    M[1, 2] = 1.0
    M[2, 0], M[2, 1], M[2, 2], M[2, 4] = -1.0 / m, -k / m, -c / m, -1.0
    M[4, 5] = 1.0 / Ts
    E = expm(M * Ts)
    Phi = E[:3, :3]
    Gam = np.column_stack([E[:3, 3], E[:3, 4] - E[:3, 5], E[:3, 5]])  # a(t) = a_prev + (a_now − a_prev) t/Ts
    return Phi, Gam


def stroke_limiter_constants(problem, sample_time_s: float) -> StrokeLimiterConstants | None:
    """The problem's limiter (None if its actuators are not inertial or it is switched off)."""
    spec = problem.inertial
    if spec is None or not spec.stroke_limiter:
        return None
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.schema import PedestrianScenario

    empty = analyse_model(problem, PedestrianScenario("empty"))
    phi1 = empty.modes.shapes[:, 0]
    names = [s.name for s in problem.sensors]
    isen = names.index(problem.tuning.sensor) if problem.tuning.sensor else 0
    rows = np.asarray(empty.linear.sensor_rows)
    measured = float(rows[isen] @ phi1)
    at_actuators = np.asarray(empty.linear.B).T @ phi1
    if abs(measured) < 1e-3 * float(np.max(np.abs(phi1))):
        raise ProblemError(f"the stroke limiter reads the deck's motion at the actuators from sensor "
                           f"{names[isen]!r}, which sits at a node of mode 1 (shape {measured:.3g}); move the "
                           "sensor or set [actuator] stroke_limiter = false", file=problem.source_file,
                           key="actuator.stroke_limiter")
    W = np.zeros((len(problem.actuators), len(problem.sensors)))
    W[:, isen] = at_actuators / measured
    Phi, Gam = observer_matrices(spec, sample_time_s)
    tup = lambda A: tuple(tuple(float(v) for v in row) for row in np.asarray(A))  # noqa: E731
    return StrokeLimiterConstants(tup(Phi), tup(Gam), tup(W), spec.stroke_limiter_start_fraction * spec.stroke_limit_m,
                                  spec.stroke_limiter_end_fraction * spec.stroke_limit_m,
                                  spec.stroke_limiter_brake_fraction * spec.force_limit_N, spec.moving_mass_kg,
                                  int(round(spec.latency_s / sample_time_s)))


def limiter_gain(peak_m: float, start_m: float, end_m: float) -> float:
    """g(p) in double, for analysis and tests (the runtime's arithmetic is :class:`StrokeLimiter`'s)."""
    t = (peak_m - start_m) / (end_m - start_m)
    return 1.0 if t <= 0 else 0.0 if t >= 1 else 1.0 - t * t * (3.0 - 2.0 * t)


class StrokeLimiter:
    """The observer and the gain of every actuator, in the build's real (``float`` or
    ``np.float32``), operation for operation as ribbonopt_ctrl.c."""

    def __init__(self, consts: StrokeLimiterConstants, real=float):
        r = self._r = real
        self.consts = consts
        self._phi = tuple(tuple(r(v) for v in row) for row in consts.phi)
        self._gam = tuple(tuple(r(v) for v in row) for row in consts.gamma)
        self._w = tuple(tuple(r(v) for v in row) for row in consts.deck_weights)
        self._start, self._inv_span = r(consts.start_m), r(consts.inv_span_per_m)
        self._stop, self._brake, self._inv_vb = r(consts.stop_s2_per_m), r(consts.brake_N), r(consts.inv_brake_speed_s_per_m)
        self._zero, self._one, self._two, self._three = r(0.0), r(1.0), r(2.0), r(3.0)
        self.reset()

    def reset(self) -> None:
        o = self._r(0.0)
        na = len(self._w)
        self.x = [[o, o, o] for _ in range(na)]
        # the commands given, the oldest (the one the amplifier held over the last sample) at head
        self.u_hist = [[o] * (self.consts.lag_samples + 1) for _ in range(na)]
        self.head = 0
        self.a_prev = [o] * na
        self.r_stop = [o] * na  # where the brake would stop the mass (this sample's)

    def advance(self, i: int, acc, offset, active: bool) -> tuple[float, bool]:
        """Actuator i's observer from the previous sample to this one; returns (the
        predicted peak p, whether it was not finite and the observer was restarted). ``acc``/``offset``: the readings and the
        offsets, in the build's real; the deck's term counts only while ``active``."""
        o = self._r(0.0)
        ad = o
        if active:
            for s, w in enumerate(self._w[i]):
                ad += w * (acc[s] - offset[s])
        x, P, G = self.x[i], self._phi, self._gam
        up, ap = self.u_hist[i][self.head], self.a_prev[i]
        new = [P[j][0] * x[0] + P[j][1] * x[1] + P[j][2] * x[2] + G[j][0] * up + G[j][1] * ap + G[j][2] * ad
               for j in range(3)]
        self.x[i] = new
        self.a_prev[i] = ad
        r, v = new[1], new[2]
        self.r_stop[i] = r_stop = r + v * abs(v) * self._stop
        peak = abs(r_stop)
        if not math.isfinite(peak):
            self.x[i], self.a_prev[i], self.r_stop[i] = [o, o, o], o, o
            self.u_hist[i] = [o] * len(self.u_hist[i])
            return o, True
        return peak, False

    def scale(self, i: int, u, peak):
        """(actuator i's command blended into the brake, whether it was: above s₀ only)."""
        if not peak > self._start:
            return u, False
        t = (peak - self._start) * self._inv_span
        g = self._zero if t >= self._one else self._one - t * t * (self._three - self._two * t)
        v = self.x[i][2]
        b = v * self._inv_vb if self.r_stop[i] * v > self._zero else self._zero  # towards the stop point's side
        if b > self._one:
            b = self._one
        elif b < -self._one:
            b = -self._one
        return g * u + (self._one - g) * (self._brake * b), True

    def applied(self, i: int, u) -> None:
        """The command given to actuator i's amplifier this sample (after the clip)."""
        self.u_hist[i][self.head] = u

    def end_sample(self) -> None:
        """After every actuator's :meth:`applied`: the history moves on by one sample."""
        self.head += 1
        if self.head == self.consts.lag_samples + 1:
            self.head = 0
