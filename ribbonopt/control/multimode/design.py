"""The multivariable design set: plants, target modes, floors, force ranges, and the
scores and constraint rows the joint solve (:mod:`.nlp`) and the tuner share.

The objective is the worst case over the scenarios of the weighted smallest target-mode
damping, min_s min_j w_j ζ_{j,s}; every mode that is not a target keeps its floor
(:func:`ribbonopt.control.tuner.tuning.mode_floors`), a target mode its declared floor if any.
A pair's force demand is the sum over the channels of |b_aj| g_j |H_j(iω_j)| a_design:
each target mode responding at the design acceleration, all at once (the safe reading).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ribbonopt.control.loop.evaluate import Evaluation
from ribbonopt.control.multimode.bank import ChannelBank
from ribbonopt.control.multimode.evaluate import evaluate_multi, evaluate_multi_from, multi_gradient
from ribbonopt.control.multimode.structure import MultiModeController
from ribbonopt.control.loop.filters import stage_response
from ribbonopt.control.loop.structure import filter_stages, filter_tf

__all__ = ["MultiDesignSet", "channel_amplitude", "Score"]


def channel_amplitude(ctrl: MultiModeController, j: int, w: np.ndarray):
    """(|H_j(iω)|, d|H_j|/dθ) of channel j's continuous filter at ω (rad/s), θ its low-pass
    corner (Hz) and further filter values (a last axis of 1 + their count): d|H|/dθ =
    |H| Re(d ln H/dθ), each stage's closed form."""
    p = ctrl.channel_params(j)
    num, den = filter_tf(p)
    s = 1j * np.asarray(w, float)
    H = np.abs(np.polyval(num, s) / np.polyval(den, s))
    if p.default_filter:
        wl = 2 * np.pi * p.lowpass_hz
        return H, (H * (1 / wl - 1 / (s + wl)).real * 2 * np.pi)[..., None]
    grads = [g for kind, values in filter_stages(p) for g in stage_response(kind, values, s)[2]]
    return H, np.stack([H * g.real for g in grads], -1)


@dataclass(frozen=True)
class Score:
    """How one multimode design stands: the worst weighted target damping, the least floor margin,
    the largest force ratio, and the evaluation they come from."""

    objective: float  # worst weighted target damping (fraction); −inf when a pole was lost
    floor_margin: float  # least margin of a constrained mode to its floor
    force_ratio: float  # largest pair demand over its range
    evaluation: Evaluation

    @property
    def feasible(self) -> bool:
        """Every floor and force range kept (to 1e-7) and no pole lost."""
        return bool(self.floor_margin >= -1e-7 and self.force_ratio <= 1 + 1e-7 and np.isfinite(self.objective))


@dataclass
class MultiDesignSet:
    """The joint solve's design set: the channel bank, targets and weights, floors, open-loop ω
    and force ranges, with a small cache of evaluations per controller."""

    bank: ChannelBank
    targets: tuple[int, ...]  # 0-based mode indices, one per channel, in channel order
    weights: np.ndarray  # per target
    floors: np.ndarray  # per mode (−inf: not constrained)
    omega: np.ndarray  # (S, n_modes) open-loop ω (rad/s)
    f_avail_N: np.ndarray  # per pair
    B: np.ndarray  # pairs × channels
    design_acc: float
    scenario_names: list[str]
    _cache: dict = field(default_factory=dict)

    def evaluation(self, ctrl: MultiModeController, z_near: np.ndarray | None = None,
                   ctrl_near: MultiModeController | None = None) -> Evaluation:
        """Cached; ``z_near`` the poles of a nearby design ``ctrl_near`` (a warm start)."""
        key = ctrl
        ev = self._cache.get(key)
        if ev is None:
            ev = evaluate_multi(self.bank, ctrl) if z_near is None else \
                evaluate_multi_from(self.bank, ctrl, z_near, ctrl_prev=ctrl_near)
            if len(self._cache) > 256:
                self._cache.clear()
            self._cache[key] = ev
        return ev

    def objective_rows(self, ev: Evaluation) -> np.ndarray:
        """(S, c): w_j ζ_{j,s}."""
        return ev.zeta[:, list(self.targets)] * self.weights[None, :]

    def floor_rows(self, ev: Evaluation) -> np.ndarray:
        """(S, n_modes): ζ − floor (inf where a mode is not constrained)."""
        return np.where(np.isfinite(self.floors)[None, :], ev.zeta - self.floors[None, :], np.inf)

    def channel_forces(self, ctrl: MultiModeController):
        """(F (S, c), dF/dθ (S, c, n_θ)): each channel's command amplitude at its mode, θ =
        ``ctrl.vector()``."""
        S, c = self.omega.shape[0], len(ctrl.channels)
        F = np.zeros((S, c))
        dF = np.zeros((S, c, sum(ctrl.sizes)))
        for j, (ch, o) in enumerate(zip(ctrl.channels, ctrl.offsets)):
            H, dH = channel_amplitude(ctrl, j, self.omega[:, self.targets[j]])
            F[:, j] = ch.gain_Ns_per_m * H * self.design_acc
            dF[:, j, o] = H * self.design_acc
            dF[:, j, o + 2:o + 2 + dH.shape[-1]] = ch.gain_Ns_per_m * dH * self.design_acc
        return F, dF

    def force_ratios(self, ctrl: MultiModeController) -> np.ndarray:
        """(S, pairs): demand over range."""
        F, _ = self.channel_forces(ctrl)
        return F @ np.abs(self.B).T / self.f_avail_N[None, :]

    def score(self, ctrl: MultiModeController, z_near=None) -> Score:
        """The :class:`Score` of ``ctrl``, its poles warm-started from ``z_near`` if given; objective
        and floor margin −inf when a continuation did not converge."""
        ev = self.evaluation(ctrl, z_near)
        fr = float(self.force_ratios(ctrl).max())
        if not ev.converged.all():
            return Score(-np.inf, -np.inf, fr, ev)
        return Score(float(self.objective_rows(ev).min()), float(self.floor_rows(ev).min()), fr, ev)

    def gradient(self, ctrl: MultiModeController, ev: Evaluation):
        """(dz/dθ, dζ/dθ) of ``ctrl`` at its evaluation ``ev``, each (S, n_modes, n_θ)
        (:func:`~ribbonopt.control.multimode.evaluate.multi_gradient`)."""
        return multi_gradient(self.bank, ctrl, ev)
