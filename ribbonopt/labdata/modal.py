"""A linear modal system with known modes, excited as laboratories excite bridges.

Each mode r has frequency f_r, damping ratio ζ_r, unit modal mass and a shape value at
every channel and excitation point. A mode's acceleration response to a force is the
exact zero-order-hold discretisation of ẍ + 2ζωẋ + ω²x = φ_in F, output
φ_out (F φ_in − 2ζωẋ − ω²x): frequencies and damping ratios of the record are those of
the system to rounding. A mode may drift with amplitude (softening or stiffening): its
free vibration after an impact then follows f(a) = f_r (1 + drift (a / a_ref)²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal as sig

__all__ = ["ModalSystem", "SyntheticRecord", "hammer_record", "ambient_record", "forced_response", "system_from_problem"]


@dataclass(frozen=True)
class ModalSystem:
    """Modes (frequency Hz, damping ratio) and their shapes at the channels.

    ``shapes`` has shape (channels, modes); ``input_shapes`` (inputs, modes) are the
    shapes at the excitation points. ``drift`` (modes,) is the relative frequency change
    at the reference amplitude (0: linear).
    """

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    input_shapes: np.ndarray
    channels: tuple[str, ...]
    drift: np.ndarray | None = None

    @property
    def n_modes(self) -> int:
        return int(np.asarray(self.frequencies_hz).size)


@dataclass(frozen=True)
class SyntheticRecord:
    """A noise-free record and the truth behind it."""

    t_s: np.ndarray
    data: np.ndarray  # (n, channels), m/s²
    channels: tuple[str, ...]
    system: ModalSystem
    impacts_s: tuple[float, ...] = field(default=())


def _mode_filter(f_hz: float, zeta: float, fs: float):
    w = 2 * math.pi * f_hz
    A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[-w * w, -2 * zeta * w]])
    D = np.array([[1.0]])
    Ad, Bd, Cd, Dd, _ = sig.cont2discrete((A, B, C, D), 1.0 / fs, method="zoh")
    b, a = sig.ss2tf(Ad, Bd, Cd, Dd)
    return b[0], a


def _response(system: ModalSystem, forces: np.ndarray, fs: float, modes=None) -> np.ndarray:
    """Channel accelerations (n, channels) for input forces (n, inputs)."""
    out = np.zeros((forces.shape[0], system.shapes.shape[0]))
    for r in (range(system.n_modes) if modes is None else modes):
        gen = forces @ system.input_shapes[:, r]
        b, a = _mode_filter(float(system.frequencies_hz[r]), float(system.damping_ratios[r]), fs)
        q = sig.lfilter(b, a, gen)
        out += np.outer(q, system.shapes[:, r])
    return out


def forced_response(system: ModalSystem, forces_N: np.ndarray, fs: float) -> np.ndarray:
    """Channel accelerations (n, channels), m/s², of the linear modes to forces (n, inputs)
    at the system's input points: a shaker, a roller, traffic."""
    return _response(system, np.asarray(forces_N, float).reshape(len(forces_N), -1), fs)


def _half_sine(fs: float, duration_s: float) -> np.ndarray:
    n = max(2, int(round(duration_s * fs)))
    return np.sin(np.pi * (np.arange(n) + 0.5) / n)


def hammer_record(system: ModalSystem, *, fs: float, duration_s: float, impacts_s=(1.0,), input_index: int = 0,
                  force_N: float = 1.0, pulse_s: float = 0.004, drift_reference: float | None = None) -> SyntheticRecord:
    """Impacts (half-sine force pulses) at the given times; linear modes by exact
    discretisation, drifting modes as free vibrations with amplitude-dependent frequency."""
    n = int(round(duration_s * fs))
    F = np.zeros((n, system.input_shapes.shape[0]))
    pulse = force_N * _half_sine(fs, pulse_s)
    for ti in impacts_s:
        k = int(round(ti * fs))
        m = min(pulse.size, n - k)
        F[k:k + m, input_index] += pulse[:m]
    drift = np.zeros(system.n_modes) if system.drift is None else np.asarray(system.drift, float)
    linear = [r for r in range(system.n_modes) if drift[r] == 0]
    y = _response(system, F, fs, linear)
    t = np.arange(n) / fs
    for r in np.nonzero(drift)[0]:
        y += _drifting_mode(system, r, t, impacts_s, pulse.sum() / fs, input_index, drift[r], drift_reference)
    return SyntheticRecord(t, y, system.channels, system, tuple(float(x) for x in impacts_s))


def _drifting_mode(system, r, t, impacts_s, impulse_Ns, input_index, drift, a_ref):
    """Free vibration after each impulse with f(a) = f0 (1 + drift (a/a_ref)²), a the
    modal velocity amplitude relative to its initial value (a_ref None: the first impact's)."""
    f0, z = float(system.frequencies_hz[r]), float(system.damping_ratios[r])
    w0 = 2 * math.pi * f0
    out = np.zeros((t.size, system.shapes.shape[0]))
    v0 = impulse_Ns * system.input_shapes[input_index, r]
    ref = abs(v0) if a_ref is None else a_ref
    for ti in impacts_s:
        tau = t - ti
        on = tau >= 0
        tt = tau[on]
        env = np.exp(-z * w0 * tt)
        # phase: ∫ ω0 (1 + drift (v0 env / ref)²) dt, in closed form
        phase = w0 * tt + w0 * drift * (v0 / ref) ** 2 * (1 - np.exp(-2 * z * w0 * tt)) / (2 * z * w0)
        w_inst = w0 * (1 + drift * (v0 * env / ref) ** 2)
        # acceleration of q = (v0/ω) env sin(phase): the leading term −v0 ω env sin(phase)
        acc = -v0 * w_inst * env * np.sin(phase)
        out[on] += np.outer(acc, system.shapes[:, r])
    return out


def ambient_record(system: ModalSystem, *, fs: float, duration_s: float, seed: int = 0,
                   force_rms_N: float = 1.0) -> SyntheticRecord:
    """White-noise forces at every input point (independent), as traffic, wind and
    footfall give a bridge in operation."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs))
    settle = int(round(5 / (2 * math.pi * float(np.min(system.frequencies_hz * system.damping_ratios)) ) * fs))
    settle = min(settle, 4 * n)
    F = force_rms_N * rng.standard_normal((n + settle, system.input_shapes.shape[0]))
    y = _response(system, F, fs)[settle:]
    return SyntheticRecord(np.arange(n) / fs, y, system.channels, system)


def system_from_problem(problem, positions_m, *, input_positions_m=None, extra_modes=()) -> ModalSystem:
    """The problem's empty-deck model as a modal system: its frequencies, damping ratios
    and mass-normalised vertical shapes at the channel positions (and at the inputs).
    ``extra_modes``: (frequency, damping, shape at each channel) of modes the model does
    not have (a torsional or lateral mode that a real bridge shows)."""
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.schema import PedestrianScenario

    res = analyse_model(problem, PedestrianScenario("empty"))
    rows = res.chain.layout.interpolation_matrix(positions_m)
    inputs = res.chain.layout.interpolation_matrix(input_positions_m if input_positions_m is not None else positions_m)
    Phi = res.modes.shapes
    f = np.asarray(res.modes.frequencies_hz, float)
    z = np.asarray(res.damping_ratios, float)
    shapes, ins = rows @ Phi, inputs @ Phi
    if extra_modes:
        ef = np.array([m[0] for m in extra_modes], float)
        ez = np.array([m[1] for m in extra_modes], float)
        es = np.column_stack([np.asarray(m[2], float) for m in extra_modes]) * np.abs(shapes).max()
        f, z = np.concatenate([f, ef]), np.concatenate([z, ez])
        shapes = np.hstack([shapes, es])
        ins = np.hstack([ins, es[: ins.shape[0]] if es.shape[0] >= ins.shape[0] else np.resize(es, (ins.shape[0], es.shape[1]))])
    names = tuple(f"acc_{x:g}m" for x in positions_m)
    return ModalSystem(f, z, shapes, ins, names)
