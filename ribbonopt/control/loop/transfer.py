"""Scalar loop transfer functions of one actuator–sensor loop, evaluated at any z.

The plant P(z) = z^{-m} c (zI − A_d)⁻¹ (G₀ + G₁ z⁻¹) is kept as poles and residues, so it
and its derivative cost O(n) at any point. The filter H(z) is the Tustin image of H(s),
evaluated as H(s(z)) with s(z) = (2/Ts)(z − 1)/(z + 1) (identical to the discretised filter).
The delay is the ideal fractional delay z^{-d}: smooth in d, and indistinguishable at the
bridge's frequencies from the Lagrange line the controller runs (< 1e-9 at 10 Hz, 1 kHz).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.control.plant.sampled import SampledPlant
from ribbonopt.control.loop.filters import stage_response
from ribbonopt.control.loop.structure import ControllerParams, filter_stages

__all__ = ["ResiduePlant", "residue_plant", "filter_at", "filter_log_gradient", "loop_at", "polar", "power"]


@dataclass(frozen=True)
class ResiduePlant:
    """One actuator–sensor loop's sampled plant P(z) = z^{−m} Σ_k (r0_k + r1_k z⁻¹)/(z − λ_k) as
    poles and residues, with the open-loop structural poles and which of them the loop sees."""

    poles: np.ndarray  # eigenvalues of A_d
    r0: np.ndarray  # residues of the G₀ part
    r1: np.ndarray  # residues of the G₁ part (times z⁻¹)
    m: int
    Ts: float
    structural_z: np.ndarray  # open-loop structural poles (upper half plane), sorted by frequency
    coupled: np.ndarray  # bool per structural mode: the loop sees it (non-zero residue)

    def value(self, z):
        """P(z) at ``z`` (complex, any shape; the result has its shape)."""
        z = np.asarray(z, complex)
        zz = z[..., None]
        terms = (self.r0 + self.r1 / zz) / (zz - self.poles)
        return terms.sum(-1) * z ** (-self.m)


#: Residue (relative to the strongest) below which the loop is taken not to see a mode.
COUPLING_THRESHOLD = 1e-6


def residue_plant(plant: SampledPlant, actuator: int, sensor: int) -> ResiduePlant:
    """The residue form of ``plant`` from pair ``actuator`` to sensor ``sensor`` (0-based), by an
    eigendecomposition of A_d; a mode whose residue is below :data:`COUPLING_THRESHOLD` of the
    strongest is not coupled (the comment in the body says why)."""
    lam, V = np.linalg.eig(plant.Ad)
    Vi = np.linalg.inv(V)
    c = plant.C[sensor] @ V
    b0 = Vi @ plant.G0[:, actuator]
    b1 = Vi @ plant.G1[:, actuator]
    zs = np.exp(plant.cont.open_loop_poles * plant.Ts)
    r0, r1 = c * b0, c * b1
    res = np.abs(r0 + r1 / lam)
    idx = [int(np.argmin(np.abs(lam - z))) for z in zs]
    # e.g. antisymmetric modes in a symmetric loop, or modes a modal filter removes. A mode
    # 1e-6 below the strongest moves by ~1e-9 in z (ζ by ~1e-7): it keeps its open-loop
    # pole. Tracking it would put the root within round-off of the plant pole, where the
    # residual test fails by chance (set-up B's mode 4 at 1e-9) and a good design is lost.
    coupled = res[idx] > COUPLING_THRESHOLD * res.max()
    return ResiduePlant(lam, r0, r1, plant.m, plant.Ts, zs, coupled)


def _s_of_z(z, Ts):
    return 2 / Ts * (z - 1) / (z + 1)


def filter_at(params: ControllerParams, z, lowpass_hz=None):
    """H(z) and dH/dz of the Tustin-discretised filter (closed forms of H(s(z))).

    ``lowpass_hz`` may be an array broadcasting against ``z`` (a batch of designs)."""
    Ts = params.sample_time_s
    zp1 = z + 1  # the common sums computed once: the same operations, so the same bits
    s = 2 / Ts * (z - 1) / zp1
    ds_dz = 4 / Ts / zp1 ** 2
    if not params.default_filter:
        H, dlog = _general_filter(params, s, lowpass_hz)
        return H, H * dlog * ds_dz
    wh = 2 * np.pi * params.highpass_hz
    wl = 2 * np.pi * (params.lowpass_hz if lowpass_hz is None else lowpass_hz)
    sh, sl = s + wh, s + wl
    if params.variant == "velocity":  # s ω_l / ((s + ω_h)² (s + ω_l))
        H = wl * s / (sh ** 2 * sl)
        dlog = 1 / s - 2 / sh - 1 / sl
    else:  # (ω_l/ω_ref) s / ((s + ω_h)(s + ω_l))
        H = wl / (2 * np.pi * params.reference_hz) * s / (sh * sl)
        dlog = 1 / s - 1 / sh - 1 / sl
    return H, H * dlog * ds_dz


def _core(params: ControllerParams, s):
    """The variant's integrator without its low-pass, and d ln/ds."""
    wh = 2 * np.pi * params.highpass_hz
    if params.variant == "velocity":
        return s / (s + wh) ** 2, 1 / s - 2 / (s + wh)
    return s / (2 * np.pi * params.reference_hz) / (s + wh), 1 / s - 1 / (s + wh)


def _general_filter(params: ControllerParams, s, lowpass_hz=None):
    H, dlog = _core(params, s)
    for i, (kind, values) in enumerate(filter_stages(params)):
        if i == 0 and lowpass_hz is not None:
            values = (lowpass_hz, *values[1:])
        Hk, dk, _ = stage_response(kind, values, s, grad=False)
        H, dlog = H * Hk, dlog + dk
    return H, dlog


def filter_log_gradient(params: ControllerParams, z) -> np.ndarray:
    """d ln H(z)/dθ for θ = (low-pass corner (Hz), *params.filter_values), on the last axis:
    exact (each stage's closed form; its dimensionless parameters by complex step)."""
    s = _s_of_z(np.asarray(z, complex), params.sample_time_s)
    out = []
    for kind, values in filter_stages(params):
        _, _, grads = stage_response(kind, values, s)
        out += grads
    return np.stack(out, axis=-1)


def polar(z) -> tuple[np.ndarray, np.ndarray] | None:
    """ln|z|² and arg z, the parts of :func:`power` that do not depend on the exponent:
    the plant's delay and the controller's at the same points share them (two of its five
    transcendental calls). None for the small arrays :func:`power` leaves to numpy."""
    z = np.asarray(z, complex)
    if z.size < 64:
        return None
    re, im = z.real, z.imag
    return np.log(re * re + im * im), np.arctan2(im, re)


def power(z: np.ndarray, d, polar_z=None) -> np.ndarray:
    """z**(−d) for complex z and real d (broadcast), the delay's factor; ``polar_z`` is
    :func:`polar` of ``z`` when the caller has it already (the same bits either way).

    numpy's complex power costs about 0.35 µs an element, most of a scan's continuation;
    on the real and imaginary parts with real exp, log, atan2, cos and sin it costs a
    fifth of that (agreeing to 1e-14). Small arrays keep the one call, as call overhead
    rules there."""
    z = np.asarray(z, complex)
    if z.size < 64:
        return z ** (-np.asarray(d))
    log_r2, arg = polar(z) if polar_z is None else polar_z
    d = np.asarray(d, float)
    r = np.exp(-0.5 * d * log_r2)
    ph = d * arg
    out = np.empty(np.broadcast_shapes(z.shape, d.shape), complex)
    out.real = r * np.cos(ph)
    out.imag = -r * np.sin(ph)
    return out


def loop_at(params: ControllerParams, z, delay_samples=None, lowpass_hz=None, polar_z=None):
    """K(z) = H(z) z^{-d} (without the gain) and its derivative; batchable like filter_at;
    ``polar_z`` as for :func:`power`."""
    z = np.asarray(z, complex)
    d = params.delay_s / params.sample_time_s if delay_samples is None else delay_samples
    H, dH = filter_at(params, z, lowpass_hz)
    zd = power(z, d, polar_z)
    return H * zd, dH * zd - d * H * zd / z
