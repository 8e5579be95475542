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

__all__ = ["ScenarioPlants", "build_plants", "extend_plants", "at_corners", "corner_label"]


@dataclass(frozen=True)
class ScenarioPlants:
    scenarios: tuple[PedestrianScenario, ...]
    sampled: tuple[SampledPlant, ...]
    bank: PlantBank
    open_loop_zeta: np.ndarray  # (S, n_modes)
    open_loop_hz: np.ndarray  # (S, n_modes)
    mode_types: tuple[str, ...]
    #: per scenario, the uncertainty corner it is evaluated at: (extra loop delay in samples,
    #: gain factor); None: every scenario at the nominal loop (0, 1)
    corners: np.ndarray | None = None

    @property
    def corner_of(self) -> np.ndarray:
        """(S, 2): extra delay (samples) and gain factor of every scenario."""
        if self.corners is not None:
            return self.corners
        return np.column_stack([np.zeros(len(self.scenarios)), np.ones(len(self.scenarios))])

    @property
    def nominal_rows(self) -> np.ndarray:
        c = self.corner_of
        return np.nonzero((c[:, 0] == 0) & (c[:, 1] == 1))[0]

    def subset(self, rows) -> "ScenarioPlants":
        rows = np.asarray(rows, int)
        return ScenarioPlants(tuple(self.scenarios[i] for i in rows), tuple(self.sampled[i] for i in rows),
                              self.bank.subset(rows), self.open_loop_zeta[rows], self.open_loop_hz[rows],
                              self.mode_types, None if self.corners is None else self.corners[rows])

    def join(self, other: "ScenarioPlants") -> "ScenarioPlants":
        corners = None if self.corners is None and other.corners is None else \
            np.vstack([self.corner_of, other.corner_of])
        return ScenarioPlants(self.scenarios + other.scenarios, self.sampled + other.sampled,
                              self.bank.concat(other.bank), np.vstack([self.open_loop_zeta, other.open_loop_zeta]),
                              np.vstack([self.open_loop_hz, other.open_loop_hz]), self.mode_types, corners)


def corner_label(shift_samples: int, gain: float, Ts: float) -> str:
    parts = []
    if shift_samples:
        parts.append(f"{1e3 * shift_samples * Ts:+g} ms")
    if gain != 1:
        parts.append(f"gain ×{gain:g}")
    return ", ".join(parts)


def at_corners(plants: ScenarioPlants, rows, corners) -> ScenarioPlants:
    """Nominal rows ``rows`` of ``plants`` again, row i at ``corners[i]`` = (extra loop
    delay in samples, gain factor): the same people, the same plant, the loop shifted.
    Named '<scenario> @ <corner>'."""
    rows = np.asarray(rows, int)
    c = np.asarray(corners, float).reshape(-1, 2)
    base = plants.corner_of[rows]
    if np.any(base[:, 0] != 0) or np.any(base[:, 1] != 1):
        raise ValueError("corners are taken of nominal rows only")
    Ts = plants.bank.Ts
    scs = tuple(PedestrianScenario(f"{plants.scenarios[i].name} @ {corner_label(int(k), g, Ts)}",
                                   plants.scenarios[i].masses_kg, plants.scenarios[i].positions_m)
                for i, (k, g) in zip(rows, c))
    return ScenarioPlants(scs, tuple(plants.sampled[i] for i in rows),
                          plants.bank.at_corners(rows, c[:, 0].astype(int), c[:, 1]),
                          plants.open_loop_zeta[rows], plants.open_loop_hz[rows], plants.mode_types, c.copy())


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
    return plants.join(build_plants(problem, scenarios, loop, Ts, chain=chain, directions=directions))
