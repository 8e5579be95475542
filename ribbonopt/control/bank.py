"""Build the sampled plants of a set of pedestrian scenarios for one loop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.directions import LoopDirections, reduce_continuous
from ribbonopt.control.evaluate import PlantBank
from ribbonopt.control.loop_tf import residue_plant
from ribbonopt.control.plant import SampledPlant, continuous_plant, sample_plant
from ribbonopt.model.analysis import analyse_model, build_chain
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["ScenarioPlants", "build_plants", "extend_plants"]


@dataclass(frozen=True)
class ScenarioPlants:
    scenarios: tuple[PedestrianScenario, ...]
    sampled: tuple[SampledPlant, ...]
    bank: PlantBank
    open_loop_zeta: np.ndarray  # (S, n_modes)
    open_loop_hz: np.ndarray  # (S, n_modes)
    mode_types: tuple[str, ...]


def build_plants(problem: Problem, scenarios, loop: LoopModel, Ts: float, actuator: int = 0,
                 sensor: int = 0, chain=None, directions: LoopDirections | None = None) -> ScenarioPlants:
    """With ``directions`` the plants are reduced to that single loop (one input, one
    output; ``actuator``/``sensor`` are then ignored)."""
    chain = chain or build_chain(problem)
    sampled, residues, zeta, hz = [], [], [], []
    for sc in scenarios:
        res = analyse_model(problem, sc, chain=chain)
        cont = continuous_plant(res, loop)
        if directions is not None:
            cont = reduce_continuous(cont, directions)
        sp = sample_plant(cont, Ts)
        sampled.append(sp)
        residues.append(residue_plant(sp, 0, 0) if directions is not None else residue_plant(sp, actuator, sensor))
        s = sp.cont.open_loop_poles
        zeta.append(-s.real / np.abs(s))
        hz.append(np.abs(s) / (2 * np.pi))
    return ScenarioPlants(tuple(scenarios), tuple(sampled), PlantBank.stack(residues), np.array(zeta),
                          np.array(hz), res.modes.types)


def extend_plants(plants: ScenarioPlants, problem: Problem, scenarios, loop: LoopModel, Ts: float, chain=None,
                  directions: LoopDirections | None = None) -> ScenarioPlants:
    """``plants`` with more scenarios; only the new ones are built."""
    new = build_plants(problem, scenarios, loop, Ts, chain=chain, directions=directions)
    return ScenarioPlants(plants.scenarios + new.scenarios, plants.sampled + new.sampled, plants.bank.concat(new.bank),
                          np.vstack([plants.open_loop_zeta, new.open_loop_zeta]),
                          np.vstack([plants.open_loop_hz, new.open_loop_hz]), plants.mode_types)
