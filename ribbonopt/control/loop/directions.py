"""Loops over several sensors and actuator pairs: a modal filter and a force distribution.

With ``tuning.loop = "modal"`` the controller reads a mode-1 estimate
y = Σ_s w_s a_s (a modal filter: w extracts mode 1 and nulls the next S − 1 modes at the
sensors) and drives every pair with δF_a = b_a u, b ∝ the pairs' mode-1 participation
(largest |b_a| = 1, so that pair carries the whole command). The loop the tuner sees is
again single-input single-output: the plant reduced to (w·C, B·b) is exact, so every
tool of the single loop (root continuation, eigenvalue verification, the LMI, the
continuous-time check) applies unchanged. The runtime gain matrix is K = σ g b wᵀ.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ribbonopt.control.plant.sampled import ContinuousPlant, SampledPlant
from ribbonopt.errors import DesignGoalError
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["LoopDirections", "single_loop", "modal_loop", "loop_directions", "reduce_continuous", "reduce_sampled"]


@dataclass(frozen=True)
class LoopDirections:
    """How the one loop spreads over the pairs and sensors: the force distribution b (a weight
    per pair) and the sensor weights w (one per sensor) that reduce the plant to one input and one output."""

    kind: str  # "single" | "modal"
    input_weights: tuple[float, ...]  # b, one per actuator pair
    output_weights: tuple[float, ...]  # w, one per sensor

    def to_json(self) -> dict:
        """The directions as ``tuning.json``'s ``loop`` table."""
        return {"kind": self.kind, "input_weights": list(self.input_weights), "output_weights": list(self.output_weights)}


def single_loop(n_actuators: int, n_sensors: int, actuator: int, sensor: int) -> LoopDirections:
    """Pair ``actuator`` driven from sensor ``sensor`` (0-based): unit rows b and w.

    Raises
    ------
    IndexError
        If either index is out of range (numpy's rules: −1 is the last).
    """
    b = np.zeros(n_actuators)
    w = np.zeros(n_sensors)
    b[actuator], w[sensor] = 1.0, 1.0
    return LoopDirections("single", tuple(b), tuple(w))


def modal_loop(model) -> LoopDirections:
    """Directions from the empty bridge's model (a :class:`ModelResult`)."""
    shapes = model.modes.shapes
    rows = np.asarray(model.linear.sensor_rows)
    S = rows.shape[0]
    Phi = rows @ shapes[:, :S]  # sensors × the S lowest modes
    if np.linalg.matrix_rank(Phi) < S:
        raise ValueError("the sensors cannot tell the lowest modes apart (singular modal matrix); "
                         "move a sensor or use tuning.loop = 'single'")
    w = np.linalg.inv(Phi)[0]  # w · φ_j = δ_1j
    gamma = model.modes.participation[0]
    if np.max(np.abs(gamma)) == 0:
        raise ValueError("no actuator pair reaches mode 1")
    b = gamma / np.max(np.abs(gamma))
    return LoopDirections("modal", tuple(float(x) for x in b), tuple(float(x) for x in w))


def reduce_continuous(cont: ContinuousPlant, d: LoopDirections) -> ContinuousPlant:
    """The continuous plant seen through ``d``: input B b, output w C (exact: the reduction is linear)."""
    b, w = np.asarray(d.input_weights)[:, None], np.asarray(d.output_weights)[None, :]
    return replace(cont, B=cont.B @ b, C=w @ cont.C, D=w @ cont.D @ b)


def reduce_sampled(sp: SampledPlant, d: LoopDirections) -> SampledPlant:
    """The sampled plant seen through ``d``, its continuous plant reduced alike (exact: the
    reduction is linear)."""
    b, w = np.asarray(d.input_weights)[:, None], np.asarray(d.output_weights)[None, :]
    return replace(sp, G0=sp.G0 @ b, G1=sp.G1 @ b, C=w @ sp.C, D=w @ sp.D @ b, cont=reduce_continuous(sp.cont, d))


def loop_directions(problem: Problem, chain, ia: int, isen: int) -> LoopDirections:
    """The problem's loop (``tuning.loop``): pair ``ia`` ← sensor ``isen`` alone, or the modal
    loop over every pair and sensor from the empty deck's modes (DesignGoalError when the
    sensors cannot separate them)."""
    if problem.tuning.loop == "single":
        return single_loop(len(problem.actuators), len(problem.sensors), ia, isen)
    try:
        return modal_loop(analyse_model(problem, PedestrianScenario("empty"), chain=chain))
    except ValueError as exc:
        raise DesignGoalError(f"tuning.loop = 'modal': {exc}") from None
