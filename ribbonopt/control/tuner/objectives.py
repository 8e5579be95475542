"""What the robust tuner maximises: one registry of objectives.

An objective is a smooth function of mode 1's closed-loop pole in every scenario; the
tuner maximises its worst case over the scenarios (an epigraph t ≤ J_s(θ) in the NLP),
while every other mode keeps its damping floor. Each kind is one entry of
:data:`OBJECTIVES`, named in ``problem/schema.py``'s ``TuningSpec.objective``:

* ``worst_zeta1`` — the damping ratio ζ₁ (the paper's measure; it sets the resonant
  amplification 1/(2ζ₁) under walking).
* ``worst_decay_rate`` — the decay rate σ₁ = ζ₁ω₁ of mode 1, divided by the empty
  deck's ω₁ so that it reads as a damping ratio at the empty deck's frequency. A
  crowd lowers ω₁, so at equal ζ₁ its vibration dies away more slowly; this objective
  asks for the same decay time in every scenario (the free-vibration view).

Both act on the pole z (``ln z = s Ts``) through ``value`` and on its derivative
``dz/dθ`` (from :mod:`ribbonopt.control.loop.sensitivity`) through ``gradient``; adding an
objective is one entry here and its name in the schema.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ribbonopt.problem.schema import TuningSpec
from ribbonopt.registry import KindRecipe, recipe, register

__all__ = ["Objective", "BoundObjective", "OBJECTIVES", "objective_for", "register_objective"]


def _zeta_value(z: np.ndarray, zeta: np.ndarray, Ts: float, w_ref: float) -> np.ndarray:
    return zeta


def _zeta_gradient(z, dzeta, dz, Ts, w_ref):
    return dzeta


def _decay_value(z, zeta, Ts, w_ref):
    return -np.log(np.abs(z)) / Ts / w_ref


def _decay_gradient(z, dzeta, dz, Ts, w_ref):
    return -(dz / z[..., None]).real / Ts / w_ref


@dataclass(frozen=True)
class Objective:
    """One objective kind: ``value(z, zeta, Ts, w_ref)`` of mode-1 poles (any shape) and
    ``gradient(z, dzeta, dz, Ts, w_ref)`` with the parameters on the last axis."""

    name: str
    description: str
    value: Callable
    gradient: Callable

    def bind(self, empty_deck_pole, Ts: float) -> "BoundObjective":
        """Fix the reference frequency: the empty deck's open-loop mode-1 pole."""
        return BoundObjective(self, float(np.abs(np.log(complex(empty_deck_pole))) / Ts), Ts)


@dataclass(frozen=True)
class BoundObjective:
    """An objective with its reference ω (rad/s); ``of(ev)`` gives the per-scenario value
    of an Evaluation (its last axis is the mode)."""

    kind: Objective
    w_ref_rad_s: float
    Ts: float

    @property
    def name(self) -> str:
        """The objective's name, its key in :data:`OBJECTIVES`."""
        return self.kind.name

    def of(self, ev) -> np.ndarray:
        """The objective of mode 1 in every row of ``ev`` (shape ``ev.z.shape[:-1]``)."""
        return self.kind.value(ev.z[..., 0], ev.zeta[..., 0], self.Ts, self.w_ref_rad_s)

    def gradient(self, ev, dzeta: np.ndarray, dz: np.ndarray) -> np.ndarray:
        """(S, n_params) from dζ/dθ and dz/dθ, both (S, n_modes, n_params)."""
        return self.kind.gradient(ev.z[:, 0], dzeta[:, 0, :], dz[:, 0, :], self.Ts, self.w_ref_rad_s)


OBJECTIVES: dict[str, Objective] = {o.name: o for o in (
    Objective("worst_zeta1", "worst-case damping ratio of mode 1", _zeta_value, _zeta_gradient),
    Objective("worst_decay_rate", "worst-case decay rate of mode 1, as a damping ratio at the empty deck's ω₁",
              _decay_value, _decay_gradient),
)}


recipe(KindRecipe(
    "tuning objective", "control/tuner/objectives.py: OBJECTIVES",
    "Objective: its value from mode 1's pole and its gradient from dz/dθ",
    ("control/tuner/objectives.py", "problem/schema.py"), ("docs/control.md",),
    "its Objective entry, and its name in TuningSpec.objective's Literal (the problem layer sits below "
    "the tuner, so the loader's choices come from the Literal)",
    "the loader's [tuning] objective, the NLP, the start scan, the re-ranking and the adversary (all ask the "
    "design set's bound objective)",
    evidence="worst_decay_rate was added this way; tests/test_registries.py registers a dummy objective"))


def register_objective(obj: Objective) -> Objective:
    """Add an objective; the tuner takes it from here once its name is in the schema's Literal."""
    return register(OBJECTIVES, obj.name, obj, "tuning objective")

def objective_for(spec: TuningSpec, plants) -> BoundObjective:
    """The problem's objective, referred to the design set's first scenario (the empty deck)."""
    return OBJECTIVES[spec.objective].bind(plants.bank.structural_z[0, 0], spec.sample_time_s)
