"""The design set the tuner's inner solves share: plants, floors, force range, scores."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ribbonopt.control.plant.bank import ScenarioPlants
from ribbonopt.control.loop.directions import LoopDirections
from ribbonopt.control.loop.evaluate import Evaluation, evaluate
from ribbonopt.control.tuner.nlp import force_amplitude_N
from ribbonopt.control.tuner.objectives import BoundObjective, objective_for
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.tuner.stroke import StrokeDemand
from ribbonopt.control.tuner.structures import StructureBase, structure_base
from ribbonopt.problem.schema import TuningSpec

__all__ = ["DesignSet"]


@dataclass(frozen=True)
class DesignSet:
    """Everything the inner solves share: the design scenarios' plants, the floors the
    other modes must keep, ω₁ per scenario and the force range; and the full scores of
    the designs seen so far. A grown set is a new one (:meth:`grown`)."""

    spec: TuningSpec
    plants: ScenarioPlants
    floors: np.ndarray
    omega1: np.ndarray
    f_avail: float
    actuator: int = 0
    sensor: int = 0
    directions: LoopDirections | None = None
    #: what is maximised (default: the problem's ``tuning.objective``)
    objective: BoundObjective | None = None
    #: inertial actuators: the proof mass's stroke at the design response (control/tuner/stroke.py)
    stroke: StrokeDemand | None = None

    _evaluations: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.objective is None:
            object.__setattr__(self, "objective", objective_for(self.spec, self.plants))

    @cached_property
    def structure(self) -> StructureBase:
        """The filter structure every design of this set has (``spec.structure``'s one),
        its stages placed at the first scenario's open-loop modes."""
        return structure_base(self.spec.structure[0], self.plants.open_loop_hz[0])

    def bounds(self) -> dict:
        """The bounds of every tuned parameter (the NLP's, control/tuner/nlp.py)."""
        sp = self.spec
        out = {"gain": sp.gain_bounds_Ns_per_m, "delay_samples": tuple(b / sp.sample_time_s for b in sp.delay_bounds_s),
               "lowpass_hz": sp.lowpass_bounds_hz}
        if self.structure.filter_bounds:
            out["filter_values"] = self.structure.filter_bounds
        return out

    def grown(self, plants: ScenarioPlants, floors: np.ndarray) -> "DesignSet":
        """The set on ``plants`` (this set's rows with more appended) and its design
        ``floors``; ω₁ follows the plants, and the scores seen so far carry over (the
        rows they cover are unchanged)."""
        return replace(self, plants=plants, floors=floors, omega1=2 * np.pi * plants.open_loop_hz[:, 0],
                       _evaluations=self._evaluations)

    def evaluation(self, params: ControllerParams) -> Evaluation:
        """Full continuation on the design set. Scenarios are only ever appended and each is
        evaluated on its own, so a design seen before is evaluated on the new ones only."""
        n = len(self.plants.bank)
        old = self._evaluations.get(params)
        if old is not None and len(old.z) == n:
            return old
        n0 = 0 if old is None else len(old.z)
        ev = evaluate(self.plants.bank.subset(np.arange(n0, n)), params)
        if old is not None:
            ev = Evaluation(*(np.concatenate([getattr(old, k), getattr(ev, k)])
                              for k in ("z", "zeta", "frequency_hz", "converged")))
        self._evaluations[params] = ev
        return ev

    def evaluations_seen(self) -> dict:
        """{design: rows evaluated} of the scores kept so far (for :meth:`evaluations_since`)."""
        return {k: len(v.z) for k, v in self._evaluations.items()}

    def evaluations_since(self, seen: dict) -> list:
        """The (design, evaluation) pairs kept since :meth:`evaluations_seen` gave ``seen``
        (new designs, or designs evaluated on more rows): what a solve in a child process
        (control/tuner/starts.py) hands back with its answer."""
        return [(k, v) for k, v in self._evaluations.items() if seen.get(k) != len(v.z)]

    def adopt_evaluations(self, pairs) -> None:
        """Keep the scores of ``pairs`` (:meth:`evaluations_since` of a child), but where this
        set has evaluated a design on as many rows already: the first evaluation is kept,
        as in one process. Each is the one :meth:`evaluation` would give here."""
        for k, v in pairs:
            old = self._evaluations.get(k)
            if old is None or len(old.z) < len(v.z):
                self._evaluations[k] = v

    def floor_margins(self, ev: Evaluation, bank=None) -> np.ndarray:
        """Per row of ``ev``, the least margin of another mode to its floor (inf where no
        other mode is constrained; mode 1 too on a margin goal's floor-only rows);
        ``bank`` the rows ``ev`` is of (default: the set's)."""
        live = (self.plants.bank if bank is None else bank).floor_modes
        return np.where(live, ev.zeta - self.floors[None, :], np.inf).min(axis=1)

    def objective_values(self, ev: Evaluation, bank=None) -> np.ndarray:
        """Per row of ``ev``, the objective; +inf on a margin goal's floor-only rows, which
        hold the floors only. ``bank`` the rows ``ev`` is of (default: the set's)."""
        obj = (self.plants.bank if bank is None else bank).objective_rows
        return np.where(obj, self.objective.of(ev), np.inf)

    def force_ratios(self, params: ControllerParams) -> np.ndarray:
        """Per row, the force demand at the design response over the force range."""
        return force_amplitude_N(params, self.omega1, self.spec.design_acceleration_m_per_s2) / self.f_avail

    def stroke_ratios(self, params: ControllerParams) -> np.ndarray:
        """Per row, the proof mass's stroke at the design response over its limit (zero
        without inertial actuators)."""
        if self.stroke is None:
            return np.zeros(len(self.omega1))
        return self.stroke.ratios(params, self.omega1)

    def actuator_ratios(self, params: ControllerParams) -> np.ndarray:
        """Per row, the larger of the force and the stroke ratio: what the actuator's limits allow."""
        return np.maximum(self.force_ratios(params), self.stroke_ratios(params))

    def score(self, params: ControllerParams):
        """(worst objective, worst margin of the other modes, actuator ratio, evaluation) on
        the set; the objective is ζ₁ unless the problem names another; the actuator ratio is
        the force ratio, or the stroke's where that is larger (inertial actuators)."""
        ev = self.evaluation(params)
        marg = self.floor_margins(ev).min()
        fr = float(np.max(self.actuator_ratios(params)))
        if not ev.converged.all():
            return -np.inf, -np.inf, fr, ev
        return float(self.objective_values(ev).min()), float(marg), fr, ev

    def worst_zeta1(self, ev: Evaluation) -> float:
        """Worst ζ₁ of an evaluation of the set (−inf when a pole was lost), whatever the
        objective, over the rows the objective holds on."""
        if not ev.converged.all():
            return -np.inf
        return float(self.zeta1_over_objective_rows(ev).min())

    def zeta1_over_objective_rows(self, ev: Evaluation) -> np.ndarray:
        """ζ₁ per row of the set's evaluation ``ev``, +inf on the floor-only rows."""
        return np.where(self.plants.bank.objective_rows, ev.zeta[:, 0], np.inf)
