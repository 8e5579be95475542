"""The sampled vibration controller: velocity estimate, fractional delay line, gain.

δF_ref,a = −σ_a g_a · v̂_a(t − τ), where v̂ is a velocity estimate from the measured
acceleration of the actuator's sensor (Tustin discretisation of a band-limited
integrator), and τ is realised by a delay line with third-order Lagrange interpolation
(continuous in τ). σ_a = ±1 makes positive gains add damping to mode 1 (see
:func:`damping_signs`).

Filters (s-domain, ω_h = 2π highpass_hz, ω_l = 2π lowpass_hz):

* ``velocity``:      H(s) = s / (s + ω_h)² · ω_l / (s + ω_l)      (≈ 1/s between the corners)
* ``acceleration``:  H(s) = (1/ω_ref) s / (s + ω_h) · ω_l / (s + ω_l)  (a delayed acceleration,
  scaled by the reference mode-1 frequency so g keeps its unit N s/m)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

__all__ = ["ControllerParams", "filter_tf", "lagrange_taps", "controller_ss", "LAGRANGE_ORDER"]

LAGRANGE_ORDER = 3


@dataclass(frozen=True)
class ControllerParams:
    """The sampled controller's numbers (see the module docstring): per actuator a gain (N s/m)
    and a sign, the delay τ (s), the filter's corners (Hz), its variant and the acceleration
    variant's reference frequency (Hz), and the sample time (s)."""

    gains_Ns_per_m: tuple[float, ...]
    delay_s: float
    highpass_hz: float
    lowpass_hz: float
    variant: Literal["velocity", "acceleration"] = "velocity"
    reference_hz: float = 1.33  # ω_ref of the acceleration variant
    signs: tuple[float, ...] = (1.0,)
    sample_time_s: float = 1e-3

    def with_(self, **kw) -> "ControllerParams":
        """A copy with the fields ``kw`` replaced (TypeError for a field it does not have)."""
        return replace(self, **kw)


def filter_tf(p: ControllerParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous numerator and denominator (highest power first) of H(s)."""
    wh, wl = 2 * np.pi * p.highpass_hz, 2 * np.pi * p.lowpass_hz
    if p.variant == "velocity":
        num = np.array([wl, 0.0])
        den = np.polymul(np.polymul([1.0, wh], [1.0, wh]), [1.0, wl])
    else:
        w0 = 2 * np.pi * p.reference_hz
        num = np.array([wl / w0, 0.0])
        den = np.polymul([1.0, wh], [1.0, wl])
    return num, den


def filter_discrete(p: ControllerParams):
    """Tustin (bilinear, no prewarp) discretisation: (num_z, den_z) in powers of z⁻¹."""
    num, den = filter_tf(p)
    return sig.bilinear(num, den, fs=1.0 / p.sample_time_s)


def lagrange_taps(delay_samples: float, order: int = LAGRANGE_ORDER) -> tuple[int, np.ndarray]:
    """Interpolation weights w over x[k-n0 … k-n0-order] for a delay of ``delay_samples``.

    The stencil is centred on the delay where the line allows it; at a node the weights
    are exact (one 1, the rest 0), so the line is continuous in the delay.
    """
    d = float(delay_samples)
    n0 = max(0, int(np.floor(d)) - (order - 1) // 2)
    nodes = n0 + np.arange(order + 1)
    w = np.ones(order + 1)
    for j in range(order + 1):
        for m in range(order + 1):
            if m != j:
                w[j] *= (d - nodes[m]) / (nodes[j] - nodes[m])
    return n0, w


def controller_ss(p: ControllerParams, n_taps: int | None = None):
    """Discrete state space of the whole controller, per actuator, stacked.

    Input: the actuators' sensor readings (m/s²); output: δF_ref (N). States: filter
    states, then the delay line holding past filter outputs. Returns (A, B, C, D).
    """
    bz, az = filter_discrete(p)
    Af, Bf, Cf, Df = sig.tf2ss(bz, az)
    n0, w = lagrange_taps(p.delay_s / p.sample_time_s)
    L = n_taps or (n0 + len(w))
    if n0 + len(w) > L:
        raise ValueError(f"delay {p.delay_s} s needs {n0 + len(w)} taps, line has {L}")
    # delay line d_k = [v_{k-1}, …, v_{k-L}];  output uses v_{k-j} for j = n0 … n0+order
    nf = Af.shape[0]
    blocks = []
    for g, s in zip(p.gains_Ns_per_m, p.signs):
        A = np.zeros((nf + L, nf + L))
        B = np.zeros((nf + L, 1))
        C = np.zeros((1, nf + L))
        A[:nf, :nf], B[:nf, 0] = Af, Bf[:, 0]
        A[nf, :nf], B[nf, 0] = Cf[0], Df[0, 0]  # v_k enters the line
        for i in range(1, L):
            A[nf + i, nf + i - 1] = 1.0
        D = np.zeros((1, 1))
        for j, wj in zip(range(n0, n0 + len(w)), w):
            if j == 0:
                C[0, :nf] += wj * Cf[0]
                D[0, 0] += wj * Df[0, 0]
            else:
                C[0, nf + j - 1] += wj
        blocks.append((A, B, -s * g * C, -s * g * D))
    return (sla.block_diag(*[b[0] for b in blocks]), sla.block_diag(*[b[1] for b in blocks]),
            sla.block_diag(*[b[2] for b in blocks]), sla.block_diag(*[b[3] for b in blocks]))
