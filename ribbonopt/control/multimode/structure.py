"""The multivariable controller: one channel per target mode.

Channel j reads the modal estimate y_j = w_j · a (a row of the modal filter over the
sensors), runs its own velocity-estimate filter, delay and gain, and drives the pairs
with the force distribution b_j:

    δF_ref = −Σ_j b_j σ_j g_j H_j(z) z^{−d_j} (w_j · a).

So the controller is K(z) = −B diag(σ_j g_j H_j z^{−d_j}) W, pairs × sensors. With one
channel it is the modal loop of :mod:`ribbonopt.control.loop.directions`. Every channel
shares the high-pass corner and the sample time; each has its own variant, sign,
gain, delay, low-pass corner and filter structure (:mod:`ribbonopt.control.loop.filters`:
the low-pass's kind and further values, and further stages such as notches), so a
channel's H_j is the single loop's H of the same structure.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from ribbonopt.control.loop.filters import FilterStage
from ribbonopt.control.loop.structure import ControllerParams, controller_ss, structure_json

__all__ = ["Channel", "MultiModeController", "PARAMS_PER_CHANNEL"]

#: gain (N s/m), delay (s), low-pass corner (Hz): a channel of today's structure; a channel
#: of another structure has its further filter values after these (Channel.filter_values)
PARAMS_PER_CHANNEL = 3


@dataclass(frozen=True)
class Channel:
    """One channel's tuned numbers: its target mode (1-based), gain (N s/m), delay (s), low-pass
    corner (Hz), filter variant, sign, the acceleration variant's reference frequency (Hz),
    and its filter structure (the low-pass's kind and further values, the further stages;
    the fields of :class:`~ribbonopt.control.loop.structure.ControllerParams`)."""

    mode: int  # the target mode, 1-based
    gain_Ns_per_m: float
    delay_s: float
    lowpass_hz: float
    variant: str = "velocity"
    sign: float = 1.0
    reference_hz: float = 1.33  # ω_ref of the acceleration variant (the mode's frequency)
    lowpass_kind: str = "first_order"
    lowpass_args: tuple[float, ...] = ()
    stages: tuple[FilterStage, ...] = ()

    @property
    def filter_values(self) -> tuple[float, ...]:
        """The filter's tuned values beyond the corner (ControllerParams.filter_values' order)."""
        return tuple(self.lowpass_args) + tuple(v for st in self.stages for v in st.values)


@dataclass(frozen=True)
class MultiModeController:
    """K(z) = −B diag(σ_j g_j H_j z^{−d_j}) W: the channels, the modal filter W, the force
    distribution Bᵀ, and the high-pass corner (Hz) and sample time (s) they share."""

    channels: tuple[Channel, ...]
    modal_filter: tuple[tuple[float, ...], ...]  # W: per channel, a weight per sensor
    force_distribution: tuple[tuple[float, ...], ...]  # Bᵀ: per channel, a weight per pair
    highpass_hz: float
    sample_time_s: float

    @property
    def W(self) -> np.ndarray:
        """The modal filter W, channels × sensors."""
        return np.array(self.modal_filter, float)

    @property
    def B(self) -> np.ndarray:
        """pairs × channels"""
        return np.array(self.force_distribution, float).T

    @property
    def modes(self) -> tuple[int, ...]:
        """The target mode of each channel (1-based), in channel order."""
        return tuple(c.mode for c in self.channels)

    def channel_params(self, j: int) -> ControllerParams:
        """Channel j as a single loop's parameters (its sign and gain included)."""
        c = self.channels[j]
        return ControllerParams((c.gain_Ns_per_m,), c.delay_s, self.highpass_hz, c.lowpass_hz, variant=c.variant,
                                reference_hz=c.reference_hz, signs=(c.sign,), sample_time_s=self.sample_time_s,
                                lowpass_kind=c.lowpass_kind, lowpass_args=tuple(c.lowpass_args),
                                stages=tuple(c.stages))

    @property
    def sizes(self) -> tuple[int, ...]:
        """Per channel, how many tuned parameters it has in :meth:`vector`: 3 + its filter values."""
        return tuple(PARAMS_PER_CHANNEL + len(c.filter_values) for c in self.channels)

    @property
    def offsets(self) -> tuple[int, ...]:
        """Per channel, where its parameters start in :meth:`vector` (its gain's index)."""
        return tuple(int(v) for v in np.cumsum((0,) + self.sizes[:-1]))

    def vector(self) -> np.ndarray:
        """(g_1, τ_1, f_1, *filter values_1, g_2, …): the tuned parameters, channel by channel
        (three per channel of today's structure)."""
        return np.array([v for c in self.channels
                         for v in (c.gain_Ns_per_m, c.delay_s, c.lowpass_hz, *c.filter_values)], float)

    def with_vector(self, x) -> "MultiModeController":
        """A copy with the tuned parameters ``x`` as :meth:`vector` gives them (ValueError
        unless there are :meth:`sizes` of them)."""
        x = np.asarray(x, float)
        if x.size != sum(self.sizes):
            raise ValueError(f"{x.size} parameters for channels of {list(self.sizes)}")
        out = []
        for j, (c, o, n) in enumerate(zip(self.channels, self.offsets, self.sizes)):
            g, d, f, *rest = (float(v) for v in x[o:o + n])
            c = replace(c, gain_Ns_per_m=g, delay_s=d, lowpass_hz=f)
            if rest:
                p = self.channel_params(j).with_filter_values(rest)
                c = replace(c, lowpass_args=p.lowpass_args, stages=p.stages)
            out.append(c)
        return replace(self, channels=tuple(out))

    @property
    def default_filters(self) -> bool:
        """Every channel runs today's structure (the first-order low-pass alone)."""
        return all(c.lowpass_kind == "first_order" and not c.stages for c in self.channels)

    def shifted(self, shift_samples: int, gain: float) -> "MultiModeController":
        """The controller that closes the nominal plant into the loop of an uncertainty corner
        (as :func:`~ribbonopt.control.checks.certify.at_corner` for one loop): every
        channel's delay longer by ``shift_samples`` samples, every gain times ``gain``."""
        dt = int(shift_samples) * self.sample_time_s
        return replace(self, channels=tuple(replace(c, delay_s=c.delay_s + dt, gain_Ns_per_m=c.gain_Ns_per_m * gain)
                                            for c in self.channels))

    def scaled(self, t: float) -> "MultiModeController":
        """Every gain times ``t`` (the continuation's path)."""
        return replace(self, channels=tuple(replace(c, gain_Ns_per_m=c.gain_Ns_per_m * t) for c in self.channels))

    def gain_matrix(self) -> np.ndarray:
        """The static part −K at the channels' DC-free gains: Σ_j σ_j g_j b_j w_jᵀ (pairs × sensors)."""
        g = np.array([c.sign * c.gain_Ns_per_m for c in self.channels])
        return self.B @ np.diag(g) @ self.W

    def state_space(self):
        """Discrete (A, B, C, D) of the whole controller with its Lagrange delay lines:
        sensor accelerations in, the pairs' δF_ref out (for the full-eigenvalue check)."""
        parts = [controller_ss(self.channel_params(j)) for j in range(len(self.channels))]
        A = sla.block_diag(*[p[0] for p in parts])
        Bc = sla.block_diag(*[p[1] for p in parts]) @ self.W
        Cc = self.B @ sla.block_diag(*[p[2] for p in parts])
        Dc = self.B @ sla.block_diag(*[p[3] for p in parts]) @ self.W
        return A, Bc, Cc, Dc

    def to_json(self) -> dict:
        """The controller as the multimode tuning file's ``controller`` table."""
        return {"highpass_hz": self.highpass_hz, "sample_time_s": self.sample_time_s,
                "channels": [{"mode": c.mode, "gain_Ns_per_m": c.gain_Ns_per_m, "delay_s": c.delay_s,
                              "lowpass_hz": c.lowpass_hz, "variant": c.variant, "sign": c.sign,
                              "reference_hz": c.reference_hz, "modal_filter": list(w), "force_distribution": list(b),
                              **structure_json(self.channel_params(j))}
                             for j, (c, w, b) in enumerate(zip(self.channels, self.modal_filter,
                                                               self.force_distribution))]}
