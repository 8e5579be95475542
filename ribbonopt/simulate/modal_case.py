"""The simulate stage's load cases on a modal bridge with inertial actuators.

The role :class:`ribbonopt.simulate.case.Simulator` plays for the plate chain and its
muscles: one load case of the design code, uncontrolled (the proof masses installed, no
feedback) and controlled (the designed loop), each a
:func:`ribbonopt.simulate.modal.simulate_modal` run with the actuators' stroke and force
limits, assessed like the plate chain's (peak, 1 s rms, the code's class) and with the
actuators' own check: peak stroke and command against their limits and the time spent
beyond each.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ribbonopt.control.controller import Controller
from ribbonopt.errors import ProblemError
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario
from ribbonopt.simulate.assess import assess
from ribbonopt.simulate.case import CaseRun, SimulationResult
from ribbonopt.simulate.loads import LoadCase, validate
from ribbonopt.simulate.modal import ModalRun, simulate_modal
from ribbonopt.simulate.modal_loads import modal_load

__all__ = ["ModalSeries", "ModalSimulator", "inertial_metrics"]


@dataclass(frozen=True)
class ModalSeries:
    """A run's time series in the columns ``slices`` names (the figures read ``midspan``)."""

    t_s: np.ndarray
    y: np.ndarray


def inertial_metrics(run: ModalRun, names: list[str]) -> dict:
    """The proof-mass actuators' extremes in one run (``simulation.json``'s run keys)."""
    s = run.summary()
    return {"actuator_kind": "inertial", "peak_stroke_m": s["peak_stroke_m"], "stroke_limit_m": s["stroke_limit_m"],
            "stroke_saturated_s": s["stroke_saturated_s"],
            "stroke_limited_s": s["stroke_limited_s"], "peak_command_N": s["peak_command_N"],
            "force_limit_N": s["force_limit_N"], "force_saturated_s": s["force_saturated_s"],
            "peak_coil_force_N": float(np.max(np.abs(run.coil_force_N))) if run.coil_force_N.size else 0.0,
            "peak_stroke_by_actuator_m": {nm: float(np.max(np.abs(r))) if r.size else 0.0
                                          for nm, r in zip(names, run.stroke_m.T)}}


class ModalSimulator:
    """Everything that does not change between load cases of one modal problem and controller."""

    backend = "python"

    def __init__(self, problem, choice: Controller | None, *, noise_rms_m_per_s2: float = 0.0, seed: int = 0):
        if problem.inertial is None:
            raise ProblemError("simulating a modal bridge needs inertial actuators ([actuator] kind = \"inertial\"); "
                               f"{problem.actuator_kind!r} is simulated on the plate chain only",
                               file=problem.source_file, key="actuator.kind")
        if not problem.actuators or not problem.sensors:
            raise ProblemError("simulation needs at least one actuator and one sensor", file=problem.source_file)
        if choice is not None and len(choice.channels) != 1:
            raise ProblemError(f"the modal bridge's simulation runs one loop; the controller has "
                               f"{len(choice.channels)} channels (several target modes)", file=choice.source)
        self.problem, self.choice = problem, choice
        self.params = None if choice is None else choice.params
        self.noise_rms, self.seed = noise_rms_m_per_s2, seed
        self.model = analyse_model(problem, PedestrianScenario("empty"))
        self.Ts = problem.tuning.sample_time_s if self.params is None else self.params.sample_time_s
        self.labels = ("uncontrolled",) + (("controlled",) if choice is not None else ())
        na, ns = len(problem.actuators), len(problem.sensors)
        self.slices = {"midspan": (0, 1), "acc": (1, 1 + ns), "stroke": (1 + ns, 1 + ns + na),
                       "command": (1 + ns + na, 1 + ns + 2 * na), "coil_force": (1 + ns + 2 * na, 1 + ns + 3 * na)}

    def initial_modes(self, case: LoadCase) -> np.ndarray | None:
        """A free decay's initial modal amplitudes: the mode at ``initial_amplitude_m`` at midspan."""
        if case.kind != "free":
            return None
        shapes = self.model.modes.shapes
        k = case.initial_mode - 1
        if k >= shapes.shape[1]:
            raise ProblemError(f"value {case.initial_mode} exceeds the model's {shapes.shape[1]} modes",
                               key="initial_mode")
        at_mid = float(self.model.chain.midspan_row @ shapes[:, k])
        if abs(at_mid) < 1e-9:  # a node at midspan: the amplitude is the shape's peak's
            at_mid = 1.0
        return case.initial_amplitude_m * shapes[:, k] / at_mid

    def simulate(self, case: LoadCase, *, progress=None) -> SimulationResult:
        say = progress or (lambda s: None)
        t0 = time.perf_counter()
        validate(case, self.problem.bridge.length_m, source="load", min_duration_s=self.Ts)
        load = modal_load(case, self.problem, self.Ts)
        eta0 = self.initial_modes(case)
        rng = np.random.default_rng(self.seed)
        noise = self.noise_rms * rng.standard_normal((load.force_N.shape[0], len(self.problem.sensors)))
        runs = []
        names = [a.name for a in self.problem.actuators]
        for label in self.labels:
            say(f"{case.label}: {label}")
            run = simulate_modal(self.problem, self.params if label == "controlled" else None, case.duration_s,
                                 modal_force_N=load.force_N, moving=load.moving, scenario=load.standing,
                                 eta0_m=eta0, noise=noise)
            m = assess(run.t_s, run.midspan_acceleration_m_per_s2, self.Ts, code=self.problem.simulation.code_options())
            m.update({"within_model_range": True, "valid_until_s": float(run.t_s.size * self.Ts),
                      "peak_by_sensor_m_per_s2": {sn.name: float(np.max(np.abs(a))) if a.size else 0.0
                                                  for sn, a in zip(self.problem.sensors, run.sensors.T)
                                                  if sn.kind == "acceleration"},
                      **inertial_metrics(run, names)})
            y = np.column_stack([run.midspan_acceleration_m_per_s2, run.sensors, run.stroke_m, run.command_N,
                                 run.coil_force_N])
            runs.append(CaseRun(label, ModalSeries(run.t_s, y), m))
        return SimulationResult(case, load.description, tuple(runs), self.Ts, time.perf_counter() - t0, self.backend,
                                self.slices)
