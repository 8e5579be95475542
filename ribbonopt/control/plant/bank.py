"""Build the sampled plants of a set of pedestrian scenarios for one loop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.loop.directions import LoopDirections, reduce_continuous
from ribbonopt.control.loop.evaluate import PlantBank
from ribbonopt.control.loop.transfer import residue_plant
from ribbonopt.control.plant.sampled import SampledPlant, continuous_plant, sample_plant
from ribbonopt.control.plant.variants import NOMINAL, PlantVariant
from ribbonopt.model.analysis import analyse_model, build_chain
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["ScenarioPlants", "build_plants", "extend_plants", "at_corners", "corner_label", "MARGIN_ROW_SUFFIX"]


@dataclass(frozen=True)
class ScenarioPlants:
    """The plants of a set of scenarios for one loop: the scenarios, their sampled plants, the
    stacked residue bank, the open-loop damping and frequency (Hz), and per row its
    uncertainty corner and plant variant."""

    scenarios: tuple[PedestrianScenario, ...]
    sampled: tuple[SampledPlant, ...]
    bank: PlantBank
    open_loop_zeta: np.ndarray  # (S, n_modes)
    open_loop_hz: np.ndarray  # (S, n_modes)
    mode_types: tuple[str, ...]
    #: per scenario, the uncertainty corner it is evaluated at: (extra loop delay in samples,
    #: gain factor); None: every scenario at the nominal loop (0, 1)
    corners: np.ndarray | None = None
    #: per scenario, the plant it was built for (control/plant/variants.py); None: all the model
    variants: tuple[PlantVariant, ...] | None = None

    @property
    def variant_of(self) -> tuple[PlantVariant, ...]:
        """Per row, the plant variant it was built for (NOMINAL where none is recorded)."""
        return self.variants if self.variants is not None else (NOMINAL,) * len(self.scenarios)

    @property
    def corner_of(self) -> np.ndarray:
        """(S, 2): extra delay (samples) and gain factor of every scenario."""
        if self.corners is not None:
            return self.corners
        return np.column_stack([np.zeros(len(self.scenarios)), np.ones(len(self.scenarios))])

    @property
    def base_rows(self) -> np.ndarray:
        """Rows at the nominal loop (no corner), whatever plant they were built for."""
        c = self.corner_of
        return np.nonzero((c[:, 0] == 0) & (c[:, 1] == 1))[0]

    @property
    def objective_rows(self) -> np.ndarray:
        """Rows where the objective holds (all but a margin goal's floor-only rows)."""
        return np.nonzero(self.bank.objective_rows)[0]

    @property
    def nominal_rows(self) -> np.ndarray:
        """Rows of the model as it is: the nominal loop and the modelled plant."""
        v = self.variant_of
        return np.array([i for i in self.base_rows if v[i].nominal], int)

    def subset(self, rows) -> "ScenarioPlants":
        """The rows ``rows`` (indices) as a set of their own, corners and variants kept."""
        rows = np.asarray(rows, int)
        return ScenarioPlants(tuple(self.scenarios[i] for i in rows), tuple(self.sampled[i] for i in rows),
                              self.bank.subset(rows), self.open_loop_zeta[rows], self.open_loop_hz[rows],
                              self.mode_types, None if self.corners is None else self.corners[rows],
                              None if self.variants is None else tuple(self.variants[i] for i in rows))

    @staticmethod
    def join_all(parts: list["ScenarioPlants"]) -> "ScenarioPlants":
        """``parts[0].join(parts[1]).join(…)`` in one step."""
        if len(parts) == 1:
            return parts[0]
        corners = None if all(p.corners is None for p in parts) else np.vstack([p.corner_of for p in parts])
        variants = None if all(p.variants is None for p in parts) else sum((p.variant_of for p in parts), ())
        return ScenarioPlants(sum((p.scenarios for p in parts), ()), sum((p.sampled for p in parts), ()),
                              PlantBank.concat_all([p.bank for p in parts]),
                              np.vstack([p.open_loop_zeta for p in parts]), np.vstack([p.open_loop_hz for p in parts]),
                              parts[0].mode_types, corners, variants)

    def join(self, other: "ScenarioPlants") -> "ScenarioPlants":
        """These rows, then ``other``'s, as one set.

        Raises
        ------
        ValueError
            If the two are not the same loop (:meth:`PlantBank.concat`).
        """
        corners = None if self.corners is None and other.corners is None else \
            np.vstack([self.corner_of, other.corner_of])
        variants = None if self.variants is None and other.variants is None else self.variant_of + other.variant_of
        return ScenarioPlants(self.scenarios + other.scenarios, self.sampled + other.sampled,
                              self.bank.concat(other.bank), np.vstack([self.open_loop_zeta, other.open_loop_zeta]),
                              np.vstack([self.open_loop_hz, other.open_loop_hz]), self.mode_types, corners, variants)


def corner_label(shift_samples: int, gain: float, Ts: float) -> str:
    """A corner of the loop box for a reader, e.g. '+2 ms, gain ×0.8'; '' for the nominal (0, 1)."""
    parts = []
    if shift_samples:
        parts.append(f"{1e3 * shift_samples * Ts:+g} ms")
    if gain != 1:
        parts.append(f"gain ×{gain:g}")
    return ", ".join(parts)


#: The name's end of a margin goal's row (floors only, control/plant/uncertainty.py).
MARGIN_ROW_SUFFIX = " (margin goal)"


def at_corners(plants: ScenarioPlants, rows, corners, floor_only=None) -> ScenarioPlants:
    """Base rows ``rows`` of ``plants`` (no corner yet) again, row i at ``corners[i]`` =
    (extra loop delay in samples, gain factor): the same people, the same plant, the loop
    shifted. Named '<scenario> @ <corner>'; ``floor_only`` (per row) marks a margin goal's
    rows, which hold the floors only and are named with :data:`MARGIN_ROW_SUFFIX`."""
    rows = np.asarray(rows, int)
    c = np.asarray(corners, float).reshape(-1, 2)
    fo = np.zeros(len(rows), bool) if floor_only is None else np.broadcast_to(np.asarray(floor_only, bool), len(rows))
    base = plants.corner_of[rows]
    if np.any(base[:, 0] != 0) or np.any(base[:, 1] != 1):
        raise ValueError("corners are taken of base rows only")
    Ts = plants.bank.Ts
    scs = tuple(PedestrianScenario(f"{plants.scenarios[i].name} @ {corner_label(int(k), g, Ts)}"
                                   + (MARGIN_ROW_SUFFIX if f else ""),
                                   plants.scenarios[i].masses_kg, plants.scenarios[i].positions_m)
                for i, (k, g), f in zip(rows, c, fo))
    return ScenarioPlants(scs, tuple(plants.sampled[i] for i in rows),
                          plants.bank.at_corners(rows, c[:, 0].astype(int), c[:, 1], fo),
                          plants.open_loop_zeta[rows], plants.open_loop_hz[rows], plants.mode_types, c.copy(),
                          None if plants.variants is None else tuple(plants.variants[i] for i in rows))


def build_plants(problem: Problem, scenarios, loop: LoopModel, Ts: float, actuator: int = 0,
                 sensor: int = 0, chain=None, directions: LoopDirections | None = None,
                 variants=None) -> ScenarioPlants:
    """With ``directions`` the plants are reduced to that single loop (one input, one
    output; ``actuator``/``sensor`` are then ignored). ``variants`` (one per scenario,
    :class:`~ribbonopt.control.plant.variants.PlantVariant`) builds each at another plant;
    a variant's scenario is named '<scenario> @ <variant>'."""
    chain = chain or build_chain(problem)
    scenarios = tuple(scenarios)
    if variants is not None:
        variants = tuple(variants)
        if len(variants) != len(scenarios):
            raise ValueError("one variant per scenario")
        scenarios = tuple(sc if v.nominal else PedestrianScenario(f"{sc.name} @ {v.label()}", sc.masses_kg,
                                                                    sc.positions_m)
                          for sc, v in zip(scenarios, variants))
    sampled, residues, zeta, hz = [], [], [], []
    for i, sc in enumerate(scenarios):
        v = NOMINAL if variants is None else variants[i]
        res = analyse_model(problem, sc, chain=chain, p=None if v.nominal else v.parameters(problem.bridge))
        cont = continuous_plant(res, loop if v.nominal else v.loop(loop))
        if directions is not None:
            cont = reduce_continuous(cont, directions)
        sp = sample_plant(cont, Ts)
        sampled.append(sp)
        residues.append(residue_plant(sp, 0, 0) if directions is not None else residue_plant(sp, actuator, sensor))
        s = sp.cont.open_loop_poles
        zeta.append(-s.real / np.abs(s))
        hz.append(np.abs(s) / (2 * np.pi))
    return ScenarioPlants(scenarios, tuple(sampled), PlantBank.stack(residues), np.array(zeta),
                          np.array(hz), res.modes.types, None, variants)


def extend_plants(plants: ScenarioPlants, problem: Problem, scenarios, loop: LoopModel, Ts: float, chain=None,
                  directions: LoopDirections | None = None, variants=None) -> ScenarioPlants:
    """``plants`` with more scenarios; only the new ones are built."""
    return plants.join(build_plants(problem, scenarios, loop, Ts, chain=chain, directions=directions,
                                    variants=variants))
