"""The simulation stage: one load case, uncontrolled and controlled, assessed.

"Uncontrolled" is the bridge with its muscles installed and the passive controller
(force loop holding the pre-tension, no vibration feedback); "controlled" runs the
designed feedback. Both are the same compiled loop with different gains.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from ribbonopt.actuator.force_control import equilibrium_pressure
from ribbonopt.control.controller import Controller
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.errors import ProblemError
from ribbonopt.model.analysis import analyse_model, structural_damping
from ribbonopt.problem.schema import PedestrianScenario
from ribbonopt.simulate.assess import assess
from ribbonopt.simulate.engine import CompiledLoop, TimeSeries, prebuild, run_python
from ribbonopt.simulate.loads import LoadCase, LoadHistory, load_history, validate
from ribbonopt.simulate.plant import bridge_plant

__all__ = ["SimulationResult", "CaseRun", "Simulator", "prebuild_simulator"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CaseRun:
    label: str  # "uncontrolled" | "controlled"
    series: TimeSeries
    metrics: dict


@dataclass(frozen=True)
class SimulationResult:
    case: LoadCase
    load: dict
    runs: tuple[CaseRun, ...]
    sample_time_s: float
    wall_time_s: float
    backend: str
    slices: dict = field(default_factory=dict)

    def run(self, label: str) -> CaseRun:
        return next(r for r in self.runs if r.label == label)

    def to_json(self) -> dict:
        js = {"case": {k: getattr(self.case, k) for k in self.case.__dataclass_fields__}, "load": self.load,
              "sample_time_s": self.sample_time_s, "wall_time_s": self.wall_time_s, "backend": self.backend,
              "runs": {r.label: r.metrics for r in self.runs}}
        if len(self.runs) == 2:
            u, c = self.run("uncontrolled").metrics, self.run("controlled").metrics
            pu, pc = u["peak_acceleration_m_per_s2"], c["peak_acceleration_m_per_s2"]
            js["reduction_peak_percent"] = _reduction(pu, pc)
            js["reduction_rms_percent"] = _reduction(u["max_rms_1s_m_per_s2"], c["max_rms_1s_m_per_s2"])
            su, sc = u.get("peak_by_sensor_m_per_s2"), c.get("peak_by_sensor_m_per_s2")
            if su and sc:
                js["reduction_peak_by_sensor_percent"] = {k: _reduction(su[k], sc[k]) for k in su}
                js["reduction_peak_over_sensors_percent"] = _reduction(max(su.values()), max(sc.values()))
        return js


def _reduction(before: float, after: float) -> float:
    return 100 * (1 - after / before) if before > 0 else 0.0


class Simulator:
    """Everything that does not change between load cases of one problem and controller."""

    def __init__(self, problem, choice: Controller | None, *, backend: str = "c", noise_rms_m_per_s2: float = 0.0,
                 seed: int = 0):
        problem.require_plate_chain("the simulator of the design codes' load cases")
        if problem.muscle is None:
            raise ProblemError("simulation needs the [muscle] section (the actuators are muscles)", file=problem.source_file)
        if not problem.actuators or not problem.sensors:
            raise ProblemError("simulation needs at least one actuator and one sensor", file=problem.source_file)
        if backend == "c":
            from ribbonopt.codegen.build import NO_COMPILER_HINT, find_compiler

            if find_compiler() is None:
                log.warning("no C compiler: simulating with the Python back end (the same numbers, slower; %s)",
                            NO_COMPILER_HINT)
                backend = "python"
        self.problem, self.choice, self.backend = problem, choice, backend
        self.noise_rms, self.seed = noise_rms_m_per_s2, seed
        self.variant = None  # the bridge as modelled (at_variant: a PlantVariant of its parameters)
        self.model = analyse_model(problem, PedestrianScenario("empty"))
        self.Ts = problem.muscle.control.sample_time_s
        self.plant = bridge_plant(problem, self.model.chain, self.model.C, self.model.p, self.model.op.q)
        exports = {"uncontrolled": export_controller(problem, None, None)}
        if choice is not None:
            exports["controlled"] = export_controller(problem, choice, None)
        self.configs = {k: e.config for k, e in exports.items()}
        self.packages = {k: e.files for k, e in exports.items()}
        self._loops: dict[tuple, CompiledLoop] = {}
        self._plants: dict[bytes, object] = {}

    def at_variant(self, variant) -> "Simulator":
        """The same controllers on the bridge at ``variant`` (a
        :class:`~ribbonopt.control.plant.variants.PlantVariant`): its equilibrium, sag,
        modes and damping matrix solved afresh at the variant's parameters, the loads
        placed on it as on the model (a resonant pacing follows its f1)."""
        other = Simulator.__new__(Simulator)
        other.__dict__.update(self.__dict__)
        other.variant = variant
        other.model = analyse_model(self.problem, PedestrianScenario("empty"), chain=self.model.chain,
                                    p=variant.parameters(self.problem.bridge))
        other.plant = bridge_plant(self.problem, other.model.chain, other.model.C, other.model.p, other.model.op.q)
        other._plants = {}  # the compiled loops stay shared: the variant's plant lifts to the same functions
        return other

    def loop(self, label: str, plant=None) -> CompiledLoop:
        """The compiled loop of controller ``label`` for ``plant`` (default: the model's):
        one for every plant that lifts to the same functions, which the bridges of this
        simulator (its variants, its damping matrices) do."""
        plant = plant or self.plant
        key = (label, plant.lifted.key)
        if key not in self._loops:
            self._loops[key] = CompiledLoop(plant, self.packages[label])
        return self._loops[key]

    def plant_for(self, load: LoadHistory):
        """The plant damped as ``[damping] pedestrians`` says for the case's pedestrians.

        People who stay where they are (a free decay with people standing, a jumping
        group, a crowd) under ``keep_ratios`` get the damping matrix of the deck loaded by
        them, as the tuner's scenarios do. A single walker or runner moves, and keeps the
        empty deck's matrix: their ≤ 80 kg on mode 1's 2083 kg changes ζ₁ by at most
        m/(2 M₁) ≈ 2 % (docs/model.md).
        """
        m = load.m_ped
        if m.shape[0] != 1 or not np.any(m) or self.problem.damping.pedestrians == "mass_only":
            return self.plant
        key = m.tobytes()
        if key not in self._plants:
            md = self.model
            u0 = np.array([a.pretension_N for a in self.problem.actuators])
            C = structural_damping(self.problem, md.chain, md.p, m[0], u0)
            self._plants[key] = bridge_plant(self.problem, md.chain, C, md.p, md.op.q)
        return self._plants[key]

    def initial_state(self, case: LoadCase, load: LoadHistory) -> np.ndarray:
        """Static equilibrium with the people on the deck at t = 0 (plus the free-vibration deflection)."""
        from ribbonopt.model.equilibrium import operating_point

        pr, ch = self.problem, self.model.chain
        u0 = np.array([a.pretension_N for a in pr.actuators])
        op = operating_point(ch, self.model.p, load.m_ped_at(0), u0)
        q = op.q.copy()
        if case.kind == "free":
            k = case.initial_mode - 1
            shapes = self.model.modes.shapes
            if k >= shapes.shape[1]:
                raise ProblemError(f"value {case.initial_mode} exceeds the model's {shapes.shape[1]} modes", key="initial_mode")
            q = q + case.initial_amplitude_m * shapes[:, k] * np.sign(float(ch.midspan_row @ shapes[:, k]) or 1.0)
        ms = pr.muscle
        kap0 = ms.operating_contraction_pct + 100 * (np.asarray(ch.handrail_length(self.model.op.q)).ravel()
                                                     - np.asarray(ch.handrail_length(q)).ravel()) / ms.muscle.nominal_length_m
        kap = np.repeat(kap0, 2)
        F0 = np.repeat(u0 / 2, 2)
        p0 = equilibrium_pressure(ms.force_map, ms.muscle, F0, kap)
        return np.concatenate([q, np.zeros(ch.n_dof), p0, np.zeros(2 * len(u0))])

    def load(self, case: LoadCase) -> LoadHistory:
        validate(case, self.model.chain.layout.length_m, source="load", min_duration_s=self.Ts)
        md = self.model
        width = self.problem.simulation.deck_width_m or self.problem.bridge.deck_width_m
        phi = md.modes.shapes[:, 0]
        layout = md.chain.layout
        return load_history(case, layout, self.Ts, f1_hz=float(md.modes.frequencies_hz[0]),
                            mode1_deck=lambda xs: layout.interpolation_matrix(xs) @ phi,
                            zeta1=float(md.damping_ratios[0]), deck_width_m=width, gravity=self.problem.bridge.gravity_m_per_s2,
                            code=self.problem.simulation.code_options(), loaded_f1_hz=self.loaded_f1_hz)

    def loaded_f1_hz(self, m_ped: np.ndarray) -> float:
        """Mode 1's frequency (Hz) with the people ``m_ped`` standing on the deck."""
        from ribbonopt.model.equilibrium import operating_point
        from ribbonopt.model.linear import linearise, modal_analysis

        md = self.model
        u0 = np.array([a.pretension_N for a in self.problem.actuators])
        return float(modal_analysis(linearise(md.chain, operating_point(md.chain, md.p, m_ped, u0))).frequencies_hz[0])

    def run_one(self, label: str, x0, load: LoadHistory) -> TimeSeries:
        rng = np.random.default_rng(self.seed)
        noise = self.noise_rms * rng.standard_normal((load.force.shape[0], self.plant.n_sensors))
        plant = self.plant_for(load)
        if self.backend == "python":
            return run_python(plant, ControllerTwin(self.configs[label], self.problem.muscle), x0, load, noise)
        return self.loop(label, plant).run(x0, load, noise, plant=plant)

    def simulate(self, case: LoadCase, *, controlled_only: bool = False, progress=None) -> SimulationResult:
        say = progress or (lambda s: None)
        t0 = time.perf_counter()
        load = self.load(case)
        x0 = self.initial_state(case, load)
        labels = [k for k in self.configs if not (controlled_only and k == "uncontrolled")]
        runs = []
        sl = self.plant.y_slices()
        for label in labels:
            say(f"{case.label}: {label}")
            ts = self.run_one(label, x0, load)
            runs.append(CaseRun(label, ts, self.metrics(ts)))
        return SimulationResult(case, load.description, tuple(runs), self.Ts, time.perf_counter() - t0, self.backend,
                                {k: (v.start, v.stop) for k, v in sl.items()})

    def metrics(self, ts: TimeSeries) -> dict:
        sl = self.plant.y_slices()
        ok = np.isfinite(ts.y).all(axis=1)
        kap_all = ts.y[:, sl["kappa"]]
        lo, hi = self.configs["uncontrolled"].contraction_range_pct
        inside = ok & ((kap_all >= lo) & (kap_all <= hi)).all(axis=1)
        valid = int(np.argmin(inside)) if not inside.all() else ts.t_s.size
        if valid < ts.t_s.size or not ts.completed:
            log.warning("the response left the model's range (muscle contraction %s–%s %%) at t = %.2f s", lo, hi,
                        valid * self.Ts)
        ts = TimeSeries(ts.t_s[:max(valid, 1)], ts.y[:max(valid, 1)], ts.spool[:max(valid, 1)],
                        ts.force_ref_N[:max(valid, 1)], ts.status[:max(valid, 1)], ts.x_final,
                        ts.acc_measured[:max(valid, 1)], ts.completed)
        a_mid = ts.y[:, sl["midspan"]][:, 0]
        m = assess(ts.t_s, a_mid, self.Ts, code=self.problem.simulation.code_options())
        m["within_model_range"] = bool(valid == inside.size and ts.completed)
        m["valid_until_s"] = float(valid * self.Ts)
        ms = self.problem.muscle
        F, p, k = ts.y[:, sl["force"]], ts.y[:, sl["pressure"]], ts.y[:, sl["kappa"]]
        fmax = float(ms.force_map.force(ms.muscle.max_pressure_bar, ms.operating_contraction_pct))
        from ribbonopt.codegen.config import STATUS_BITS as B

        m.update({
            "muscle_force_min_N": float(F.min()), "muscle_force_max_N": float(F.max()),
            "muscle_force_limit_N": fmax, "min_force_N": ms.control.min_force_N,
            "pressure_max_bar": float((p.max() - ms.muscle.atmosphere_Pa) * 1e-5),
            "pressure_limit_bar": ms.muscle.max_pressure_bar,
            "contraction_range_pct": [float(k.min()), float(k.max())],
            "valve_saturated_s": float(np.sum((ts.status & B["VALVE_SATURATED"]) != 0) * self.Ts),
            "force_limited_s": float(np.sum((ts.status & B["FORCE_LIMITED"]) != 0) * self.Ts),
            "safe_state_s": float(np.sum((ts.status & B["SAFE_STATE"]) != 0) * self.Ts),
            "final_pair_tension_N": [float(F[-1, 2 * i] + F[-1, 2 * i + 1]) for i in range(F.shape[1] // 2)],
            "peak_by_sensor_m_per_s2": {sn.name: float(np.max(np.abs(a))) if a.size else 0.0
                                        for sn, a in zip(self.problem.sensors, ts.y[:, sl["acc"]].T)},
        })
        return m



def prebuild_simulator(problem):
    """Start compiling the simulator of ``problem`` (its plant, which every bridge of the
    problem shares, and the passive loop) on a thread of its own
    (:func:`~ribbonopt.simulate.engine.prebuild`), before the controller is known; None
    where nothing would be compiled (no compiler, a bridge or actuator the simulator does
    not take)."""
    from ribbonopt.codegen.build import find_compiler

    if problem.bridge.kind != "plate_chain" or problem.muscle is None or find_compiler() is None:
        return None
    try:
        sim = Simulator(problem, None)
    except ProblemError:
        return None  # the simulate stage says why
    return prebuild(sim.plant, sim.packages.values())
