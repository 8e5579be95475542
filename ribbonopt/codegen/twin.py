"""The Python twin of the generated C controller: the same sampled algorithm, operation
for operation, on Python floats (IEEE double, like the C double build), or for inertial
actuators also on float32 (``real="float"``, like the float build of a Cortex-M package:
every constant rounded to float as ``RO_R`` does, every operation rounded to float).

This is the controller the simulator runs, so design, simulation and target share one
behaviour. One step, per sample (docs/codegen.md has the same list for the C side):

1. check the tick (missed steps), the readings (NaN, ±Inf, out of range) and whether an
   accelerometer is stuck; any fault resets the vibration path and starts settling;
2. settle: average ``settle_samples`` readings as the accelerometer offsets;
3. velocity estimate: the tuned filter (direct form II transposed) of the offset-free
   acceleration, then its biquad sections in series, if the structure has any;
4. delay line: a ring buffer of the filter outputs, read with 4-tap Lagrange weights;
   (steps 3–4 run per channel: one per sensor, or with several target modes one per
   mode, reading its modal-filter row of the offset-free accelerations, with its own
   filter and delay taps);
5. pair force change δF = −K v̂ (zero in the safe state), each muscle takes half;
6. per muscle: rate limit, then clip to [F_min, F(p_max, κ)];
7. force loop by exact linearisation (Ḟ = ν), inverse valve map, relief at p_max,
   conditional integration as anti-windup; spool command in [−1, 1].

With inertial (proof-mass) actuators steps 5–7 are one: each actuator's command is
F = −K v̂ itself, blended into a brake by the stroke limiter where the observer's
predicted peak of the proof mass's travel nears the stroke (codegen/stroke_limiter.py), clipped to the coil's
± limit, and its current F / k_F; there are no muscle readings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ribbonopt.codegen.config import FAULT_MASK, Q15_MAX, STATUS_BITS, RuntimeConfig
from ribbonopt.codegen.muscle_terms import muscle_terms_function
from ribbonopt.codegen.stroke_limiter import StrokeLimiter
from ribbonopt.codegen.sx_emit import python_function

__all__ = ["ControllerTwin", "TwinOutput"]

_B = STATUS_BITS


@dataclass(frozen=True)
class TwinOutput:
    spool: tuple[float, ...]  # valve command per muscle, [-1, 1]
    force_ref_N: tuple[float, ...]  # force reference per muscle
    status: int
    command_N: tuple[float, ...] = ()  # inertial actuators: coil force command per actuator
    current_A: tuple[float, ...] = ()  # inertial actuators: the same as current
    stroke_estimate_m: tuple[float, ...] = ()  # with the stroke limiter: the observer's predicted peak travel per actuator


def _q15(x: float) -> int:
    """The delay line's 16-bit value of x quanta, as ribbonopt_ctrl.c rounds it: half up,
    clamped to ±32767, NaN to 0."""
    if x != x:
        return 0
    if x >= Q15_MAX:
        return Q15_MAX
    if x <= -Q15_MAX:
        return -Q15_MAX
    return math.floor(x + 0.5)


def _sgn(x: float) -> int:
    return (x > 0) - (x < 0)


class ControllerTwin:
    """One controller instance. ``step`` mutates this instance's state only."""

    def __init__(self, cfg: RuntimeConfig, muscle_setup=None, *, real: str = "double"):
        if real not in ("double", "float"):
            raise ValueError(f"real must be 'double' or 'float', not {real!r}")
        if real == "float" and not cfg.inertial:
            # the muscles' terms call expf, whose last bit is the C library's, not IEEE's
            raise ValueError("a float twin is for inertial actuators only (the muscles' terms call expf)")
        self.cfg = cfg
        self.real = real
        r = self._r = float if real == "double" else np.float32
        self._zero = r(0.0)
        self._terms = None if cfg.inertial else python_function(muscle_terms_function(muscle_setup), "muscle_terms")
        # the constants the vibration path and the inertial output read, in the build's real
        # (derived once, not per sample)
        self._ring_inv = tuple(r(v) for v in cfg.ring_inv_quantum)
        self._ring_q = tuple(r(v) for v in cfg.ring_quantum)
        self._channels = [(tuple(r(v) for v in b), tuple(r(v) for v in a), int(n0), tuple(r(v) for v in w))
                          for b, a, n0, w in (cfg.channel(ch) for ch in range(cfg.n_channels))]
        self._channel_input = tuple(tuple(r(v) for v in row) for row in cfg.channel_input)
        self._gain = tuple(tuple(r(v) for v in row) for row in cfg.gain_Ns_per_m)
        self._acc_limit = r(cfg.acceleration_limit_m_per_s2)
        self._coil_limit, self._kF = r(cfg.coil_force_limit_N), r(cfg.force_constant_N_per_A)
        lim = cfg.limiter_constants
        self.limiter = StrokeLimiter(lim, r) if lim is not None else None
        self.reset()

    def reset(self) -> None:
        c = self.cfg
        S, M, L, C = c.n_sensors, c.n_muscles, c.ring_length, c.n_channels
        o = self._zero
        self.z = [[o, o, o] for _ in range(C)]
        self._sos = [tuple(tuple(self._r(v) for v in sec) for sec in c.sections(ch)) for ch in range(C)]
        self.sz = [[[o, o] for _ in self._sos[ch]] for ch in range(C)]
        self.ring = [[o] * L for _ in range(C)]
        self.head = 0
        self.offset = [o] * S
        self.offset_sum = [o] * S
        self.settle_count = 0
        self.prev_acc = [o] * S
        self.same_count = [0] * S
        self.integral = [0.0] * M
        self.prev_ref = [0.5 * c.pretension_pair_N[m // 2] for m in range(M)]
        self.kappa_prev = [0.0] * M
        self.kappa_rate = [0.0] * M
        self.kappa_valid = [False] * M
        self.last_tick = 0
        self.started = False
        if self.limiter is not None:
            self.limiter.reset()

    def _reset_vibration_path(self) -> None:
        S, L, o = self.cfg.n_sensors, self.cfg.ring_length, self._zero
        for ch in range(self.cfg.n_channels):
            self.z[ch] = [o, o, o]
            self.sz[ch] = [[o, o] for _ in self._sos[ch]]
            self.ring[ch] = [o] * L
        for s in range(S):
            self.offset_sum[s] = o
        self.head = 0
        self.settle_count = 0

    def step(self, tick: int, acc, force_N=(), pressure_abs_Pa=(), contraction_pct=()) -> TwinOutput:
        """One sample; inertial actuators take the accelerations only."""
        c = self.cfg
        S, M = c.n_sensors, (0 if c.inertial else c.n_muscles)
        status = 0
        tick &= 0xFFFFFFFF
        if self.started and tick != ((self.last_tick + 1) & 0xFFFFFFFF):
            status |= _B["MISSED_STEP"]
        self.last_tick, self.started = tick, True
        acc = [self._r(a) for a in acc]
        for s in range(S):
            a = acc[s]
            if not math.isfinite(a) or abs(a) > self._acc_limit:
                status |= _B["ACC_INVALID"]
                self.same_count[s] = 0
                continue
            if a == self.prev_acc[s]:
                if self.same_count[s] < c.stuck_samples:
                    self.same_count[s] += 1
            else:
                self.same_count[s] = 0
                self.prev_acc[s] = a
            if self.same_count[s] >= c.stuck_samples:
                status |= _B["ACC_STUCK"]
        ok = []
        for m in range(M):
            F, p, k = float(force_N[m]), float(pressure_abs_Pa[m]), float(contraction_pct[m])
            good = (math.isfinite(F) and math.isfinite(p) and math.isfinite(k)
                    and c.force_range_N[0] <= F <= c.force_range_N[1]
                    and c.pressure_range_abs_Pa[0] <= p <= c.pressure_range_abs_Pa[1]
                    and c.contraction_range_pct[0] <= k <= c.contraction_range_pct[1])
            ok.append(good)
            if not good:
                status |= _B["MUSCLE_INVALID"]
        fault = (status & FAULT_MASK) != 0
        if fault:
            self._reset_vibration_path()
        C = c.n_channels
        vd = [self._zero] * C
        active = False
        if not fault:
            if self.settle_count < c.settle_samples:
                for s in range(S):
                    self.offset_sum[s] += acc[s]
                self.settle_count += 1
                if self.settle_count == c.settle_samples:
                    for s in range(S):
                        self.offset[s] = self.offset_sum[s] / c.settle_samples
                status |= _B["SETTLING"]
            else:
                active = True
                L = c.ring_length
                q15 = c.ring_format == "q15"
                for s in range(C):
                    b, a, n0, w = self._channels[s]
                    if c.mixed:  # the channel's modal-filter row, summed in sensor order (as the C code)
                        x = self._zero
                        row = self._channel_input[s]
                        for k in range(S):
                            x += row[k] * (acc[k] - self.offset[k])
                    else:
                        x = acc[s] - self.offset[s]
                    z = self.z[s]
                    y = b[0] * x + z[0]
                    z[0] = b[1] * x - a[1] * y + z[1]
                    z[1] = b[2] * x - a[2] * y + z[2]
                    z[2] = b[3] * x - a[3] * y
                    for sec, q in zip(self._sos[s], self.sz[s]):  # the biquads, as the C code's sos loop
                        u = y
                        y = sec[0] * u + q[0]
                        q[0] = sec[1] * u - sec[4] * y + q[1]
                        q[1] = sec[2] * u - sec[5] * y
                    ring = self.ring[s]
                    ring[self.head] = _q15(y * self._ring_inv[s]) if q15 else y
                    qs = self._ring_q[s] if q15 else None  # the C code's RO_RING_LOAD
                    v = self._zero
                    for j in range(4):
                        idx = self.head - (n0 + j)
                        if idx < 0:
                            idx += L
                        v += w[j] * (ring[idx] if qs is None else qs * ring[idx])
                    vd[s] = v
                self.head += 1
                if self.head == L:
                    self.head = 0
        if not active:
            status |= _B["SAFE_STATE"]
        dF = [self._zero] * c.n_pairs
        if active:
            for i in range(c.n_pairs):
                acc_sum = self._zero
                row = self._gain[i]
                for s in range(C):
                    acc_sum += row[s] * vd[s]
                dF[i] = -acc_sum
        if c.inertial:
            return self._inertial_output(dF, status, acc, active)
        Ts = c.sample_time_s
        spools, refs = [0.0] * M, [0.0] * M
        for m in range(M):
            if not ok[m]:
                self.kappa_valid[m] = False
                self.kappa_rate[m] = 0.0
                spools[m], refs[m] = 0.0, self.prev_ref[m]
                continue
            F, p, k = float(force_N[m]), float(pressure_abs_Pa[m]), float(contraction_pct[m])
            t = self._terms(p, k)
            if self.kappa_valid[m]:
                self.kappa_rate[m] = c.kappa_rate_alpha * self.kappa_rate[m] + (1.0 - c.kappa_rate_alpha) * ((k - self.kappa_prev[m]) / Ts)
            else:
                self.kappa_rate[m] = 0.0
            self.kappa_prev[m], self.kappa_valid[m] = k, True
            kd = self.kappa_rate[m]
            prev = self.prev_ref[m]
            target = 0.5 * c.pretension_pair_N[m // 2] + 0.5 * dF[m // 2]
            step = c.force_rate_limit_N_per_s * Ts
            if target > prev + step:
                target = prev + step
                status |= _B["RATE_LIMITED"]
            elif target < prev - step:
                target = prev - step
                status |= _B["RATE_LIMITED"]
            hi = t[1] if t[1] > c.min_force_N else c.min_force_N
            if target > hi:
                target = hi
                status |= _B["FORCE_LIMITED"]
            if target < c.min_force_N:
                target = c.min_force_N
                status |= _B["FORCE_LIMITED"]
            e = target - F
            dref = (target - prev) / Ts if c.feedforward else 0.0
            nu = dref + c.k_p_per_s * e + c.k_i_per_s2 * self.integral[m]
            Fp = t[2] if t[2] > 1e-9 else 1e-9
            pdot = (nu - t[3] * kd) / Fp
            Vd = t[5] * kd
            mdot = t[4] / (c.polytropic_index * c.gas_RT_J_per_kg) * (pdot + c.polytropic_index * p * Vd / t[4])
            if mdot >= 0:
                spool = mdot / (t[6] if t[6] > 1e-12 else 1e-12)
            else:
                spool = mdot / (t[7] if t[7] > 1e-12 else 1e-12)
            if p >= c.max_pressure_abs_Pa and spool > 0:
                spool = 0.0
            if not math.isfinite(spool):
                spool = 0.0
                status |= _B["NUMERIC"]
            sat = abs(spool) >= 1.0
            if spool > 1.0:
                spool = 1.0
            elif spool < -1.0:
                spool = -1.0
            if sat:
                status |= _B["VALVE_SATURATED"]
            if not (sat and _sgn(spool) == _sgn(e)):
                self.integral[m] += e * Ts
            self.prev_ref[m] = target
            spools[m], refs[m] = spool, target
        return TwinOutput(tuple(spools), tuple(refs), status)

    def _inertial_output(self, dF: list[float], status: int, acc, active: bool) -> TwinOutput:
        """Each proof-mass actuator's command, scaled by the stroke limiter and clipped to
        the coil's limit, as the C code's RO_INERTIAL branch."""
        cmd, cur, est = [], [], []
        lim = self.limiter
        for i, u in enumerate(dF):
            if lim is not None:
                amp, restarted = lim.advance(i, acc, self.offset, active)
                if restarted:
                    status |= _B["NUMERIC"]
                est.append(amp)
            if not math.isfinite(u):
                u = self._zero
                status |= _B["NUMERIC"]
            if lim is not None:
                u, limited = lim.scale(i, u, amp)
                if limited:
                    status |= _B["STROKE_LIMITED"]
            if u > self._coil_limit:
                u = self._coil_limit
                status |= _B["FORCE_LIMITED"]
            elif u < -self._coil_limit:
                u = -self._coil_limit
                status |= _B["FORCE_LIMITED"]
            if lim is not None:
                lim.applied(i, u)
            cmd.append(u)
            cur.append(u / self._kF)
        if lim is not None:
            lim.end_sample()
        return TwinOutput((), (), status, tuple(cmd), tuple(cur), tuple(est))
