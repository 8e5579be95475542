"""An inertial (proof-mass) actuator: a moving mass on a suspension, driven by a voice coil.

The coil pushes the deck with the command's force ``f`` (N, positive up) and the moving
mass with ``−f``; the suspension (stiffness k, damping c) joins the two. A current
amplifier realises the command through a first-order lag of the stated bandwidth and a
latency (the loop model of :class:`~ribbonopt.actuator.pneumatics.LoopModel`, in front of
the coil). Linear for the tuner; stroke and force limits bound what the design may ask.

With the deck at the attachment point w and the mass at z (absolute, m)::

    force on the deck   F = f + k (z − w) + c (ż − ẇ)
    moving mass         m z̈ = −k (z − w) − c (ż − ẇ) − f

so a deck held still sees ``f`` at frequencies far above the suspension's
(the proof mass stays put) and nothing at DC (the spring carries the mass's weight).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ribbonopt.actuator.pneumatics import LoopModel

__all__ = ["InertialActuatorSpec", "INERTIAL_DEFAULTS_SOURCE", "amplifier_loop", "stroke_limited_force_N",
           "available_force_N", "attach_inertial"]

#: Where the defaults come from (docs/modal-bridge.md).
INERTIAL_DEFAULTS_SOURCE = (
    "representative of a commercial long-stroke electrodynamic shaker used as an inertial "
    "actuator on floors and footbridges (APS 400 ELECTRO-SEIS class: ~30 kg moving mass, "
    "~445 N peak force, ~158 mm peak-to-peak stroke); not checked against a specific datasheet")


@dataclass(frozen=True)
class InertialActuatorSpec:
    """One inertial actuator's mechanics and drive, the same for every ``[[actuators]]`` entry.

    The defaults are representative of a commercial-class electrodynamic proof-mass shaker
    (:data:`INERTIAL_DEFAULTS_SOURCE`), not of a specific datasheet.
    """

    moving_mass_kg: float = 30.0
    #: suspension natural frequency with the deck held still (Hz): sets k = m (2π f)²
    suspension_frequency_hz: float = 1.0
    suspension_damping_ratio: float = 0.25  # fraction of critical, of the mass on its suspension
    force_constant_N_per_A: float = 30.0  # coil force per ampere: converts the command to current
    amplifier_bandwidth_hz: float = 500.0  # -3 dB of the current amplifier (first order)
    latency_s: float = 0.0  # from the command's sample to the current (DAC, amplifier)
    stroke_limit_m: float = 0.075  # peak relative displacement of the mass either way
    force_limit_N: float = 445.0  # peak coil force
    source: str = INERTIAL_DEFAULTS_SOURCE
    #: the controller's stroke limiter (docs/modal-bridge.md, "The stroke limiter"): as the
    #: observer's predicted peak travel goes from start_fraction to end_fraction of
    #: ``stroke_limit_m`` the command is blended into a brake of brake_fraction of
    #: ``force_limit_N`` against the mass's velocity; below the start it is untouched
    stroke_limiter: bool = True
    stroke_limiter_start_fraction: float = 0.7
    stroke_limiter_end_fraction: float = 0.95
    stroke_limiter_brake_fraction: float = 0.8

    @property
    def suspension_stiffness_N_per_m(self) -> float:
        return self.moving_mass_kg * (2 * math.pi * self.suspension_frequency_hz) ** 2

    @property
    def suspension_damping_Ns_per_m(self) -> float:
        return 2 * self.suspension_damping_ratio * self.moving_mass_kg * 2 * math.pi * self.suspension_frequency_hz

    @property
    def current_limit_A(self) -> float:
        return self.force_limit_N / self.force_constant_N_per_A


def amplifier_loop(spec: InertialActuatorSpec) -> LoopModel:
    """The command-to-coil-force model the tuner puts in front of the coil."""
    return LoopModel(0.0, 1.0 / (2 * math.pi * spec.amplifier_bandwidth_hz), 0.0, spec.latency_s)


def stroke_limited_force_N(spec: InertialActuatorSpec, omega_rad_s: float) -> float:
    """The coil force amplitude that drives the mass to its stroke limit at ω, the deck
    held still: |k − m ω² + i c ω| · s_max."""
    k, c, m = spec.suspension_stiffness_N_per_m, spec.suspension_damping_Ns_per_m, spec.moving_mass_kg
    return float(abs(k - m * omega_rad_s**2 + 1j * c * omega_rad_s) * spec.stroke_limit_m)


def available_force_N(spec: InertialActuatorSpec, omega_rad_s: float) -> float:
    """The force amplitude the actuator can give at ω: the coil's limit or the stroke's."""
    return min(spec.force_limit_N, stroke_limited_force_N(spec, omega_rad_s))


def attach_inertial(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, point_rows: np.ndarray,
                    spec: InertialActuatorSpec, loop_ss: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Couple one inertial actuator to each point-force input of a bridge.

    Parameters
    ----------
    A, B, C, D : the bridge ``x' = A x + B F``, ``y = C x + D F`` with x = [q, q̇] (2n)
        and F the vertical point forces at the actuators (N, positive up), shape (2n, na).
    point_rows : (na, n), the attachment's displacement as ``row @ q`` (m).
    spec : the actuator, the same at every point.
    loop_ss : (Al, Bl, Cl, Dl) of the command-to-coil-force loop, one input, one output.

    Returns
    -------
    (A, B, C, D) of the coupled system: states the bridge, then (z, ż) per actuator, then
    the loop's states per actuator; inputs the commands (N); outputs the bridge's sensors.
    """
    n2, na = B.shape
    Al, Bl, Cl, Dl = (np.atleast_2d(np.asarray(x, float)) for x in loop_ss)
    nl = Al.shape[0]
    k, c, m = spec.suspension_stiffness_N_per_m, spec.suspension_damping_Ns_per_m, spec.moving_mass_kg
    W = np.asarray(point_rows, float).reshape(na, n2 // 2)
    Wd = np.hstack([W, np.zeros_like(W)])  # deck displacement at each attachment
    Wv = np.hstack([np.zeros_like(W), W])  # … and its velocity
    I = np.eye(na)
    Z, Zd = np.hstack([I, np.zeros((na, na))]), np.hstack([np.zeros((na, na)), I])  # rows of (z, ż) states
    nm = 2 * na
    N = n2 + nm + nl * na
    sx, sm, sl = slice(0, n2), slice(n2, n2 + nm), slice(n2 + nm, N)
    # the coil force f = Cl xl + Dl u per actuator, as rows over the full state (+ the input)
    Fx = np.zeros((na, N))
    Fx[:, sl] = np.kron(I, Cl)
    Fu = np.kron(I, Dl)
    # the suspension's force on the deck, k (z − w) + c (ż − ẇ), as rows over the full state
    S = np.zeros((na, N))
    S[:, sx] = -k * Wd - c * Wv
    S[:, sm] = k * Z + c * Zd
    Fdeck_x, Fdeck_u = Fx + S, Fu
    Ac = np.zeros((N, N))
    Bc = np.zeros((N, na))
    Ac[sx, sx] = A
    Ac[sx] += B @ Fdeck_x
    Bc[sx] = B @ Fdeck_u
    Ac[n2:n2 + na] = np.hstack([np.zeros((na, n2)), Zd, np.zeros((na, nl * na))])  # z' = ż
    Ac[n2 + na:n2 + nm] = (-S - Fx) / m  # m z̈ = −suspension − f
    Bc[n2 + na:n2 + nm] = -Fu / m
    Ac[sl, sl] = np.kron(I, Al)
    Bc[sl] = np.kron(I, Bl)
    Cc = np.hstack([C, np.zeros((C.shape[0], N - n2))]) + D @ Fdeck_x
    Dc = D @ Fdeck_u
    return Ac, Bc, Cc, Dc
