"""What the single loop's tuning phases share (control/tuner/tuning.py, rounds.py): the
setting every phase reads and none changes, and a design with what reached it."""

from __future__ import annotations

from dataclasses import dataclass

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.loop.directions import LoopDirections
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.plant.bank import ScenarioPlants, build_plants
from ribbonopt.control.plant.uncertainty import VariantPool
from ribbonopt.control.tuner.nlp import NlpSolution
from ribbonopt.problem.schema import Problem, TuningSpec

__all__ = ["TuningSetting", "Solved"]


@dataclass(frozen=True)
class TuningSetting:
    """What every phase of the single loop's tuning reads and none changes: the problem,
    its loop, the spec with a realisable delay, the declared boxes and the plant builder."""

    problem: Problem
    loop: LoopModel
    spec: TuningSpec
    actuator: int
    sensor: int
    chain: object
    directions: LoopDirections
    space: object
    box: tuple
    plant_box: tuple
    plant_pool: VariantPool
    variants: tuple[str, ...]
    #: the margin goal's loop shifts (floors only; control/plant/uncertainty.py)
    margin_box: tuple = ()

    def plants(self, scenarios, variants=None) -> ScenarioPlants:
        """The sampled plants of ``scenarios`` on this setting's chain, loop and directions."""
        return build_plants(self.problem, scenarios, self.loop, self.spec.sample_time_s, chain=self.chain,
                            directions=self.directions, variants=variants)


@dataclass(frozen=True)
class Solved:
    """A design and what reached it: its worst objective and every IPOPT answer so far."""

    params: ControllerParams | None
    objective: float
    solutions: tuple[NlpSolution, ...]
