"""The proof mass's stroke at the design response: the inertial actuator's constraint
beside the force range (control/tuner/nlp.py), with its exact gradient.

At the design response the loop's measured acceleration is a harmonic of amplitude
``a`` (``tuning.design_acceleration_m_per_s2``) at ω₁ of each scenario, the same design
load the force range is held at. The deck at actuator j then moves with ρ_j a, ρ_j the
empty deck's mode-1 shape there over the loop's measured combination of it (1 for a
collocated pair). The command is u = −σ g H(iω) e^{−iω(τ + Ts/2)} a (the controller,
its zero-order hold's half sample), the coil force f_j = b_j L(iω) u (the loop's force
distribution b and the amplifier L, its latency included), and the mass's travel r = z − w
on its suspension obeys m r̈ + c ṙ + k r = −f − m ẅ, so

    stroke_j = |f_j + m ρ_j a| / |k − m ω² + i c ω|.

The coil force and the deck's own motion add with their phases: the delay and the sign
matter here, not only the gain and the filter's magnitude as for the force. The discrete
controller is its continuous H here, as for the force range (O((ωTs)²), 1.6e-4 at 2 Hz
and 1 ms). Gradients: in g and τ exact; in the filter's values through d ln H/dθ
(:func:`ribbonopt.control.tuner.nlp.log_filter_gradients`); in the low-pass corner by a
central difference of H.

The limit held is the stroke the controller's law runs linear to (:func:`held_stroke_limit_m`):
with the stroke limiter on (``[actuator] stroke_limiter``, codegen/stroke_limiter.py) the
limiter starts braking at ``stroke_limiter_start_fraction`` of the stroke, so the design
load is held there and the linear design, the one tuned, is what runs at the design load;
with the limiter off, the full stroke.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.loop.structure import ControllerParams, filter_tf

__all__ = ["StrokeDemand", "stroke_demand", "held_stroke_limit_m"]


def _H(p: ControllerParams, s: np.ndarray) -> np.ndarray:
    num, den = filter_tf(p)
    return np.polyval(num, s) / np.polyval(den, s)


def held_stroke_limit_m(spec) -> tuple[float, str]:
    """(the stroke the tuner holds at the design response (m), why) for an
    :class:`~ribbonopt.actuator.inertial.InertialActuatorSpec`: the stroke limiter's start
    (its ``stroke_limiter_start_fraction`` of the stroke) when the limiter is on, where the
    controller stops being the linear law the tuner designed; the full stroke when it is off."""
    full = spec.stroke_limit_m
    if spec.stroke_limiter:
        frac = spec.stroke_limiter_start_fraction
        return frac * full, (f"the stroke limiter's start: {100 * frac:g} % of the {1e3 * full:g} mm stroke "
                             "([actuator] stroke_limiter_start_fraction), so the linear design runs at the "
                             "design response")
    return full, (f"the full {1e3 * full:g} mm stroke ([actuator] stroke_limiter = false: nothing brakes "
                  "before the end stops)")


@dataclass(frozen=True)
class StrokeDemand:
    """The inertial actuators' stroke at the design response, per scenario (the largest
    over the actuators the loop drives)."""

    moving_mass_kg: float
    stiffness_N_per_m: float
    damping_Ns_per_m: float
    stroke_limit_m: float  # the stroke held at the design response (held_stroke_limit_m)
    loop: LoopModel  # command to coil force (the amplifier)
    input_weights: tuple[float, ...]  # b_j of the actuators the loop drives (non-zero)
    deck_ratios: tuple[float, ...]  # ρ_j: the deck's acceleration at each over the measured one
    design_acc_m_per_s2: float
    full_stroke_m: float  # the actuator's stroke (its end stops)
    limit_reason: str  # why stroke_limit_m is what it is (held_stroke_limit_m)

    def _parts(self, p: ControllerParams, omega: np.ndarray):
        w = np.asarray(omega, float)
        s = 1j * w
        m, k, c = self.moving_mass_kg, self.stiffness_N_per_m, self.damping_Ns_per_m
        lm = self.loop
        amp = (1 + lm.a_s * s) / (1 + lm.b_s * s + lm.c_s2 * s**2) * np.exp(-s * lm.delay_s)
        tau = p.delay_s + 0.5 * p.sample_time_s
        q = -p.signs[0] * _H(p, s) * np.exp(-s * tau) * amp * self.design_acc_m_per_s2  # command per unit gain
        zs = np.abs(k - m * w**2 + 1j * c * w)
        b = np.asarray(self.input_weights, float)[:, None]
        rho = np.asarray(self.deck_ratios, float)[:, None]
        N = b * p.gains_Ns_per_m[0] * q[None, :] + m * rho * self.design_acc_m_per_s2  # (actuators, scenarios)
        S = np.abs(N) / zs[None, :]
        j = np.argmax(S, axis=0)
        cols = np.arange(len(w))
        return s, q, zs, b[j, 0], N[j, cols], S[j, cols]

    def strokes_m(self, p: ControllerParams, omega: np.ndarray) -> np.ndarray:
        """Per scenario (ω₁ each), the largest actuator's stroke amplitude (m)."""
        return self._parts(p, omega)[-1]

    def ratios(self, p: ControllerParams, omega: np.ndarray) -> np.ndarray:
        """Per scenario, the stroke over the stroke limit."""
        return self.strokes_m(p, omega) / self.stroke_limit_m

    def ratio_gradient(self, p: ControllerParams, omega: np.ndarray, log_filter_grads=()) -> tuple[np.ndarray, list]:
        """(ratios, [d/dg, d/d(delay samples), d/d(low-pass Hz), d/d(filter value) …]),
        each per scenario; ``log_filter_grads`` the filter values' d ln H/dθ at iω
        (complex, per scenario)."""
        s, q, zs, b, N, S = self._parts(p, omega)
        g = p.gains_Ns_per_m[0]
        absN = np.maximum(np.abs(N), 1e-300)
        lim = self.stroke_limit_m

        def d(dN):  # d|N|/dθ = Re(conj N dN)/|N|, over |Z| and the limit
            return (np.conj(N) * dN).real / absN / zs / lim

        dq = b * q  # dN/dg
        h = 1e-5 * p.lowpass_hz
        Hp, Hm, H0 = (_H(p.with_(lowpass_hz=p.lowpass_hz + e), s) for e in (h, -h, 0.0))
        dlnH_lp = (Hp - Hm) / (2 * h) / H0
        grads = [d(dq), d(g * dq * (-s) * p.sample_time_s), d(g * dq * dlnH_lp)]
        grads += [d(g * dq * gl) for gl in log_filter_grads]
        return S / lim, grads


def stroke_demand(problem, loop: LoopModel, directions, design_acc_m_per_s2: float) -> StrokeDemand | None:
    """The problem's stroke constraint (None unless its actuators are inertial): the
    deck ratios from the empty deck's mode 1 at the actuators and the loop's sensors, the
    limit from :func:`held_stroke_limit_m`."""
    spec = problem.inertial
    if spec is None:
        return None
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.schema import PedestrianScenario

    empty = analyse_model(problem, PedestrianScenario("empty"))
    phi = empty.modes.shapes[:, 0]
    measured = float(np.asarray(directions.output_weights, float) @ (np.asarray(empty.linear.sensor_rows) @ phi))
    at_actuators = np.asarray(empty.linear.B).T @ phi
    used = [j for j, bj in enumerate(directions.input_weights) if bj != 0]
    limit_m, reason = held_stroke_limit_m(spec)
    return StrokeDemand(spec.moving_mass_kg, spec.suspension_stiffness_N_per_m, spec.suspension_damping_Ns_per_m,
                        limit_m, loop, tuple(float(directions.input_weights[j]) for j in used),
                        tuple(float(at_actuators[j] / measured) for j in used), float(design_acc_m_per_s2),
                        float(spec.stroke_limit_m), reason)
