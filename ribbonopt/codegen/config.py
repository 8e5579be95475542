"""Everything the sampled controller needs, as plain numbers: the seam between design
(problem + tuned controller) and the two implementations (the Python twin and the C code).

``runtime_config(problem, choice)`` is pure. The tuning file is read by
:mod:`ribbonopt.control.controller`, nowhere else.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ribbonopt.actuator.pneumatics import R_AIR
from ribbonopt.codegen.stroke_limiter import StrokeLimiterConstants, stroke_limiter_constants
from ribbonopt.control.loop.structure import LAGRANGE_ORDER, filter_sections, lagrange_taps
from ribbonopt.control.controller import Controller
from ribbonopt.errors import ProblemError
from ribbonopt.problem.schema import Problem

__all__ = ["RuntimeConfig", "runtime_config", "ring_length", "q15_quanta", "STATUS_BITS", "RING_FORMATS", "Q15_MAX"]

#: delay-line storage: the controller's real type, or 16-bit fixed point (docs/codegen.md)
RING_FORMATS = ("real", "q15")
Q15_MAX = 32767

#: Status word bits, shared by the twin, the C header and the docs.
STATUS_BITS = {
    "ACC_INVALID": 1 << 0,     # an acceleration reading is NaN, ±Inf or beyond the plausible range
    "ACC_STUCK": 1 << 1,       # an acceleration reading has not changed for stuck_samples steps
    "MUSCLE_INVALID": 1 << 2,  # a force, pressure or contraction reading is NaN, ±Inf or implausible
    "MISSED_STEP": 1 << 3,     # the tick did not advance by exactly one
    "SAFE_STATE": 1 << 4,      # vibration feedback off: holding the pre-tension
    "SETTLING": 1 << 5,        # measuring the sensor offsets (after start and after a fault)
    "FORCE_LIMITED": 1 << 6,   # a force reference was clipped to [F_min, F(p_max, κ)]
    "RATE_LIMITED": 1 << 7,    # a force reference was rate limited
    "VALVE_SATURATED": 1 << 8,  # a spool command reached ±1
    "NUMERIC": 1 << 9,         # a non-finite intermediate was replaced by the safe command
    "STROKE_LIMITED": 1 << 10,  # inertial actuators: the stroke limiter scaled a command down
}
FAULT_MASK = STATUS_BITS["ACC_INVALID"] | STATUS_BITS["ACC_STUCK"] | STATUS_BITS["MUSCLE_INVALID"] | STATUS_BITS["MISSED_STEP"]


@dataclass(frozen=True)
class RuntimeConfig:
    """Numbers of one controller instance. Units in the names; arrays are tuples."""

    sample_time_s: float
    n_sensors: int
    n_pairs: int
    filter_b: tuple[float, float, float, float]  # in powers of z⁻¹, zero padded
    filter_a: tuple[float, float, float, float]  # a[0] = 1
    delay_n0: int
    delay_weights: tuple[float, float, float, float]
    ring_length: int  # delay line length (compile-time constant of the C code)
    gain_Ns_per_m: tuple[tuple[float, ...], ...]  # (n_pairs, n_channels): δF_pair = −K v̂
    pretension_pair_N: tuple[float, ...]
    min_force_N: float
    force_rate_limit_N_per_s: float
    k_p_per_s: float
    k_i_per_s2: float
    feedforward: bool
    kappa_rate_alpha: float
    max_pressure_abs_Pa: float
    polytropic_index: float
    gas_RT_J_per_kg: float
    acceleration_limit_m_per_s2: float
    force_range_N: tuple[float, float]
    pressure_range_abs_Pa: tuple[float, float]
    contraction_range_pct: tuple[float, float]
    stuck_samples: int
    settle_samples: int
    #: how the delay line stores the filter's output: "real" (ro_real) or "q15" (int16_t,
    #: value = ring_quantum[s] × q, |q| ≤ 32767; half the memory, see :func:`q15_quanta`)
    ring_format: str = "real"
    ring_quantum: tuple[float, ...] = ()  # per channel, in the filter output's unit (q15 only)
    #: several target modes (control/multimode): channel c reads Σ_s W[c][s] (a_s − offset_s) and
    #: has its own filter and delay taps. Empty: one channel per sensor, reading it alone, every
    #: channel with filter_b/filter_a and delay_n0/delay_weights (the single and the modal loop)
    channel_input: tuple[tuple[float, ...], ...] = ()
    channel_filter_b: tuple[tuple[float, float, float, float], ...] = ()
    channel_filter_a: tuple[tuple[float, float, float, float], ...] = ()
    channel_delay_n0: tuple[int, ...] = ()
    channel_delay_weights: tuple[tuple[float, float, float, float], ...] = ()
    #: a structure beyond today's (control/loop/filters.py): biquad sections after the filter
    #: head, each (b0, b1, b2, 1, a1, a2), every channel the same (one channel, or one per sensor)
    filter_sos: tuple[tuple[float, ...], ...] = ()
    #: several target modes whose structures go beyond today's: per channel its own biquad
    #: sections (as filter_sos), every channel padded to the same count with the identity
    #: section (1, 0, 0, 1, 0, 0), which passes its input through exactly
    channel_sos: tuple[tuple[tuple[float, ...], ...], ...] = ()
    #: "inertial": proof-mass actuators (``[actuator] kind``); the output is each one's coil
    #: force command, clipped to ± coil_force_limit_N, and its current; the muscle fields are
    #: then unused (zero)
    actuator_kind: str = "muscle_pair"
    coil_force_limit_N: float = 0.0
    force_constant_N_per_A: float = 0.0
    #: inertial actuators' stroke limiter (codegen/stroke_limiter.py): the observer's step
    #: (Φ, Γ with columns u_prev, a_prev, a_now), the deck's acceleration at each actuator
    #: from the sensors, and the amplitudes where the gain starts falling and reaches zero
    stroke_limiter: bool = False
    stroke_phi: tuple[tuple[float, ...], ...] = ()
    stroke_gamma: tuple[tuple[float, ...], ...] = ()
    stroke_deck_weights: tuple[tuple[float, ...], ...] = ()
    stroke_start_m: float = 0.0
    stroke_end_m: float = 0.0
    stroke_brake_N: float = 0.0
    stroke_moving_mass_kg: float = 0.0
    stroke_lag_samples: int = 0

    @property
    def limiter_constants(self) -> StrokeLimiterConstants | None:
        if not self.stroke_limiter:
            return None
        return StrokeLimiterConstants(self.stroke_phi, self.stroke_gamma, self.stroke_deck_weights,
                                      self.stroke_start_m, self.stroke_end_m, self.stroke_brake_N,
                                      self.stroke_moving_mass_kg, self.stroke_lag_samples)

    @property
    def inertial(self) -> bool:
        return self.actuator_kind == "inertial"

    @property
    def n_muscles(self) -> int:
        return 2 * self.n_pairs

    @property
    def mixed(self) -> bool:
        """Channels that mix the sensors (several target modes)."""
        return bool(self.channel_input)

    @property
    def n_channels(self) -> int:
        return len(self.channel_input) if self.mixed else self.n_sensors

    def sections(self, c: int) -> tuple[tuple[float, ...], ...]:
        """Channel c's biquad sections, each (b0, b1, b2, 1, a1, a2)."""
        return self.channel_sos[c] if self.channel_sos else self.filter_sos

    @property
    def n_sos(self) -> int:
        """Biquad sections per channel (every channel has as many)."""
        return len(self.sections(0)) if self.n_channels else 0

    def channel(self, c: int):
        """(filter b, filter a, delay n0, delay weights) of channel c."""
        if self.mixed:
            return (self.channel_filter_b[c], self.channel_filter_a[c], self.channel_delay_n0[c],
                    self.channel_delay_weights[c])
        return self.filter_b, self.filter_a, self.delay_n0, self.delay_weights

    @property
    def ring_inv_quantum(self) -> tuple[float, ...]:
        """The quanta's reciprocals, written into the C code so that a store is a product."""
        return tuple(1.0 / q for q in self.ring_quantum)

    @property
    def ring_force_error_bound_N(self) -> float:
        """The most the q15 delay line can move a muscle's force reference from the real
        one while no stored sample is at full scale: rounding is at most half a quantum per
        sample, the four taps weigh it by Σ|w|, the gains by Σ_s|K_is|, a muscle takes half
        of its pair's change. 0 for the real format."""
        if self.ring_format != "q15":
            return 0.0
        wsum = [sum(abs(w) for w in self.channel(c)[3]) for c in range(self.n_channels)]
        return max(0.5 * sum(abs(k) * 0.5 * q * ws for k, q, ws in zip(row, self.ring_quantum, wsum))
                   for row in self.gain_Ns_per_m)

    def to_json(self) -> dict:
        from dataclasses import asdict

        out = asdict(self)
        if not self.filter_sos:  # today's structure: the manifest as it was
            del out["filter_sos"]
        if not self.inertial:  # the muscles' manifest as it was
            for k in ("actuator_kind", "coil_force_limit_N", "force_constant_N_per_A"):
                del out[k]
        if not self.stroke_limiter:  # the manifest as it was before the limiter
            for k in [k for k in out if k.startswith("stroke_")]:
                del out[k]
        if not self.channel_sos:
            del out["channel_sos"]
        return out

    @staticmethod
    def from_json(js: dict) -> "RuntimeConfig":
        """The configuration as a package's ``manifest.json`` records it (``runtime``)."""
        from dataclasses import fields

        def tup(v):
            return tuple(tup(x) for x in v) if isinstance(v, list) else v

        from dataclasses import MISSING

        # a manifest from before a field existed holds its default
        return RuntimeConfig(**{f.name: tup(js[f.name]) for f in fields(RuntimeConfig)
                                if f.name in js or f.default is MISSING})


def _pad4(x) -> tuple[float, float, float, float]:
    x = [float(v) for v in x]
    if len(x) > 4:
        raise ValueError(f"filter of order {len(x) - 1} exceeds the runtime's order 3")
    return tuple(x + [0.0] * (4 - len(x)))  # type: ignore[return-value]


def ring_length(problem: Problem, Ts: float) -> int:
    max_delay = problem.runtime.max_delay_s
    if max_delay is None:
        max_delay = problem.tuning.delay_bounds_s[1]
    return int(math.floor(max_delay / Ts + 1e-9)) + LAGRANGE_ORDER + 2


def q15_quanta(gain_Ns_per_m, pretension_pair_N, min_force_N: float, max_force_N: float) -> tuple[float, ...]:
    """Per channel (a sensor, or a target mode's channel), the quantum of the 16-bit delay line: its full scale (32767 quanta) is
    the filter output at which that sensor's term alone asks every pair it drives for twice
    the largest force change the pair can make (from the pre-tension to 2 F_min or to
    2 F(p_max, 0)), so a sample that saturates asked for a clipped force anyway. A sensor
    no pair uses gets quantum 1."""
    K = np.abs(np.asarray(gain_Ns_per_m, float))
    span = np.array([max(abs(2 * min_force_N - f), abs(2 * max_force_N - f)) for f in pretension_pair_N])
    out = []
    for s in range(K.shape[1]):
        used = K[:, s] > 0
        full = 2.0 * float(np.max(span[used] / K[used, s])) if used.any() else float(Q15_MAX)
        out.append(full / Q15_MAX)
    return tuple(out)


def runtime_config(problem: Problem, controller: Controller | None, ring_format: str = "real") -> RuntimeConfig:
    """The controller's numbers; ``controller=None`` gives the passive controller (holds the
    pre-tension, no vibration feedback). ``ring_format``: one of :data:`RING_FORMATS`.

    One channel runs as one filter and delay line per sensor ahead of the gain matrix
    σ g b wᵀ (the filter is linear, so this is the channel's w·a filtered once); several
    channels mix the sensors first, each channel its own filter and delay taps."""
    if ring_format not in RING_FORMATS:
        raise ProblemError(f"delay-line format {ring_format!r} is not one of {', '.join(RING_FORMATS)}",
                           key="ring_format")
    if problem.muscle is None and problem.inertial is None:
        raise ProblemError("the problem has no [muscle] section; the controller drives muscles", file=problem.source_file)
    Ts = problem.tuning.sample_time_s if problem.inertial is not None else problem.muscle.control.sample_time_s
    n_s, n_a = len(problem.sensors), len(problem.actuators)
    if n_s == 0 or n_a == 0:
        raise ProblemError(f"the controller needs at least one sensor and one actuator pair; the problem has {n_s} "
                           f"sensor(s) and {n_a} actuator(s)", file=problem.source_file,
                           key="sensors" if n_s == 0 else "actuators")
    L = ring_length(problem, Ts)
    if controller is None:
        cfg = _config(problem, ring_format, np.zeros((n_a, n_s)), _pad4((0.0,)), _pad4((1.0,)), 0,
                      (1.0, 0.0, 0.0, 0.0), L)
        return cfg
    if abs(controller.sample_time_s - Ts) > 1e-12:
        raise ProblemError(f"the controller was tuned at Ts = {controller.sample_time_s:g} s but the "
                           + ("problem's [tuning] sample time is" if problem.inertial is not None else
                              "force loop runs at") + f" {Ts:g} s; re-tune with force_control.sample_time_s = "
                           "tuning.sample_time_s",
                           file=controller.source, key=controller.sample_time_key)
    bs, as_, n0s, ws, per_channel = [], [], [], [], []
    sos = ()
    for j, ch in enumerate(controller.channels):
        p = ch.params
        (b, a), *more = filter_sections(p)
        b, a = _normalised(b, a)
        sos = tuple(tuple(float(v) for v in (*qb, *qa)) for qb, qa in (_normalised(*q) for q in more))
        n0, w = lagrange_taps(p.delay_s / Ts)
        if n0 + LAGRANGE_ORDER >= L:
            of = f" of channel {j} (mode {ch.mode})" if len(controller.channels) > 1 else ""
            raise ProblemError(f"delay {p.delay_s:g} s{of} does not fit the delay line of {L} samples; "
                               "raise runtime.max_delay_s", file=controller.source, key=ch.key_prefix + "delay_s")
        bs.append(_pad4(b)), as_.append(_pad4(a)), n0s.append(int(n0)), ws.append(_pad4(w))
        per_channel.append(sos)
    if len(controller.channels) == 1:
        cfg = _config(problem, ring_format, controller.gain_matrix(), bs[0], as_[0], n0s[0], ws[0], L)
        return dataclasses.replace(cfg, filter_sos=sos) if sos else cfg
    K = np.array([c.force_distribution for c in controller.channels], float).T * np.array(
        [c.signed_gain_Ns_per_m for c in controller.channels])[None, :]
    cfg = _config(problem, ring_format, K, bs[0], as_[0], n0s[0], ws[0], L)
    n_sos = max(len(q) for q in per_channel)
    channel_sos = () if n_sos == 0 else tuple(q + (IDENTITY_SECTION,) * (n_sos - len(q)) for q in per_channel)
    return dataclasses.replace(cfg, channel_input=tuple(tuple(float(v) for v in c.modal_filter)
                                                        for c in controller.channels),
                               channel_filter_b=tuple(bs), channel_filter_a=tuple(as_),
                               channel_delay_n0=tuple(n0s), channel_delay_weights=tuple(ws), channel_sos=channel_sos)


#: a biquad section that passes its input through: y = u, its states stay zero
IDENTITY_SECTION = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)


def _normalised(b, a):
    a0 = float(np.asarray(a, float)[0])
    return np.asarray(b, float) / a0, np.asarray(a, float) / a0


def _config(problem: Problem, ring_format: str, K, b, a, n0: int, w, L: int) -> RuntimeConfig:
    if problem.inertial is not None:
        return _inertial_config(problem, ring_format, K, b, a, n0, w, L)
    ms, rt = problem.muscle, problem.runtime
    Ts = ms.control.sample_time_s
    m = ms.muscle
    fmax0 = float(ms.force_map.force(m.max_pressure_bar, 0.0))
    pret = tuple(float(x.pretension_N) for x in problem.actuators)
    quanta = q15_quanta(K, pret, ms.control.min_force_N, fmax0) if ring_format == "q15" else ()
    return RuntimeConfig(
        sample_time_s=Ts, n_sensors=len(problem.sensors), n_pairs=len(problem.actuators),
        filter_b=b, filter_a=a, delay_n0=n0, delay_weights=w, ring_length=L,
        gain_Ns_per_m=tuple(tuple(float(v) for v in row) for row in np.asarray(K, float)),
        pretension_pair_N=pret,
        min_force_N=ms.control.min_force_N, force_rate_limit_N_per_s=rt.force_rate_limit_N_per_s,
        k_p_per_s=ms.control.k_p, k_i_per_s2=ms.control.k_i, feedforward=bool(ms.control.feedforward),
        kappa_rate_alpha=math.exp(-2 * math.pi * rt.kappa_rate_filter_hz * Ts),
        max_pressure_abs_Pa=m.max_pressure_bar * 1e5 + m.atmosphere_Pa,
        polytropic_index=m.polytropic_index, gas_RT_J_per_kg=R_AIR * m.temperature_K,
        acceleration_limit_m_per_s2=rt.acceleration_limit_m_per_s2,
        force_range_N=(-0.05 * fmax0, rt.max_force_margin * fmax0),
        pressure_range_abs_Pa=(0.5 * m.atmosphere_Pa, m.supply_pressure_bar * 1e5 + m.atmosphere_Pa + 0.5e5),
        contraction_range_pct=(-5.0, 40.0),
        stuck_samples=rt.stuck_samples, settle_samples=rt.settle_samples,
        ring_format=ring_format, ring_quantum=quanta,
    )


def _inertial_config(problem: Problem, ring_format: str, K, b, a, n0: int, w, L: int) -> RuntimeConfig:
    """Proof-mass actuators: the vibration path as for the muscles, the output each
    actuator's command (no pre-tension, no force loop: those fields zero)."""
    act, rt = problem.inertial, problem.runtime
    n_a = len(problem.actuators)
    limit = act.force_limit_N
    # the q15 full scale: the command at which a channel alone asks twice the coil's limit
    quanta = q15_quanta(K, (0.0,) * n_a, -limit, limit) if ring_format == "q15" else ()
    return RuntimeConfig(
        sample_time_s=problem.tuning.sample_time_s, n_sensors=len(problem.sensors), n_pairs=n_a,
        filter_b=b, filter_a=a, delay_n0=n0, delay_weights=w, ring_length=L,
        gain_Ns_per_m=tuple(tuple(float(v) for v in row) for row in np.asarray(K, float)),
        pretension_pair_N=(0.0,) * n_a, min_force_N=0.0, force_rate_limit_N_per_s=0.0, k_p_per_s=0.0,
        k_i_per_s2=0.0, feedforward=False, kappa_rate_alpha=0.0, max_pressure_abs_Pa=0.0, polytropic_index=0.0,
        gas_RT_J_per_kg=0.0, acceleration_limit_m_per_s2=rt.acceleration_limit_m_per_s2,
        force_range_N=(0.0, 0.0), pressure_range_abs_Pa=(0.0, 0.0), contraction_range_pct=(0.0, 0.0),
        stuck_samples=rt.stuck_samples, settle_samples=rt.settle_samples, ring_format=ring_format,
        ring_quantum=quanta, actuator_kind="inertial", coil_force_limit_N=limit,
        force_constant_N_per_A=act.force_constant_N_per_A, **_limiter_fields(problem))


def _limiter_fields(problem: Problem) -> dict:
    lim = stroke_limiter_constants(problem, problem.tuning.sample_time_s)
    if lim is None:
        return {}
    return {"stroke_limiter": True, "stroke_phi": lim.phi, "stroke_gamma": lim.gamma,
            "stroke_deck_weights": lim.deck_weights, "stroke_start_m": lim.start_m, "stroke_end_m": lim.end_m,
            "stroke_brake_N": lim.brake_N, "stroke_moving_mass_kg": lim.moving_mass_kg,
            "stroke_lag_samples": lim.lag_samples}
