"""``simulation/<case>/simulation.json`` and ``simulation/summary.json``: their schemas and
their one reader (written by ``CaseResult.to_json`` through the simulate stage)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ribbonopt.io.artefact import NUMBER, NUMBERS, STRING, closed, open_object, read_artefact, schema_document

__all__ = ["SIMULATION_FILE", "SUMMARY_FILE", "SIMULATION_SCHEMA", "SUMMARY_SCHEMA", "RUN_SCHEMA",
           "SimulationSummary", "read_simulation_summary"]

SIMULATION_FILE = "simulation.json"  # in simulation/<case>/
SUMMARY_FILE = "summary.json"  # in simulation/, when more than one case ran

RUN_SCHEMA = {
    "type": "object", "description": "one run (uncontrolled or controlled) of a load case",
    "required": ["peak_acceleration_m_per_s2", "max_rms_1s_m_per_s2", "comfort_class", "within_model_range"],
    "properties": {
        "peak_acceleration_m_per_s2": {**NUMBER, "minimum": 0, "description": "peak |a| at midspan (m/s²)"},
        "max_rms_1s_m_per_s2": {**NUMBER, "minimum": 0},
        "comfort_class": {"enum": ["CL1", "CL2", "CL3", "CL4"], "description": "HiVoSS class, under every code"},
        "verdict": {"type": "object", "description": "the problem's design code on the peak",
                    "required": ["design_code", "class", "required", "limit_m_per_s2", "passes"],
                    "properties": {"design_code": STRING, "class": STRING, "required": STRING,
                                   "limit_m_per_s2": NUMBER, "passes": {"type": "boolean"}},
                    "additionalProperties": False},
        "time_above_threshold_s": NUMBER, "threshold_m_per_s2": NUMBER,
        "within_model_range": {"type": "boolean"}, "valid_until_s": NUMBER,
        "muscle_force_min_N": NUMBER, "muscle_force_max_N": NUMBER, "muscle_force_limit_N": NUMBER,
        "min_force_N": NUMBER, "pressure_max_bar": NUMBER, "pressure_limit_bar": NUMBER,
        "contraction_range_pct": NUMBERS, "valve_saturated_s": NUMBER, "force_limited_s": NUMBER,
        "safe_state_s": NUMBER, "final_pair_tension_N": NUMBERS,
        "peak_by_sensor_m_per_s2": open_object("peak |a| at each sensor, by its name (m/s²): a mode with a node at "
                                               "midspan peaks elsewhere", {**NUMBER, "minimum": 0}),
        # an inertial actuator's (a modal bridge, ribbonopt/simulate/modal_case.py)
        "actuator_kind": {"enum": ["inertial"], "description": "absent: the muscle pairs' keys above"},
        "peak_stroke_m": {**NUMBER, "minimum": 0, "description": "the proof mass's peak travel relative to the deck"},
        "stroke_limit_m": NUMBER, "stroke_saturated_s": {**NUMBER, "description": "time beyond the stroke (on the "
                                                                                   "end stops)"},
        "stroke_limited_s": {**NUMBER, "description": "time the controller's stroke limiter changed the command"},
        "peak_command_N": {**NUMBER, "description": "the controller's peak output, before the coil's limit"},
        "force_limit_N": NUMBER, "force_saturated_s": {**NUMBER, "description": "time the command was clipped"},
        "peak_coil_force_N": NUMBER,
        "peak_stroke_by_actuator_m": open_object("peak travel of each actuator, by its name (m)", NUMBER)},
    "additionalProperties": False,
}

_CASE_BODY = {
    "problem": STRING, "controller": {**STRING, "description": "where the controller came from"},
    "load": open_object("the load as generated: kind, pacing, speed, weight, load factors …"),
    "sample_time_s": NUMBER, "wall_time_s": NUMBER, "backend": {"enum": ["c", "python"]},
    "runs": open_object("per run label", RUN_SCHEMA),
    "reduction_peak_percent": NUMBER, "reduction_rms_percent": NUMBER,
    "reduction_peak_by_sensor_percent": open_object("per sensor, by its name", NUMBER),
    "reduction_peak_over_sensors_percent": {**NUMBER, "description": "of the largest peak of any sensor"},
    "uncertainty": {
        "type": "object", "description": "the case at every vertex of the bridge's declared uncertainty "
                                         "(ribbonopt/simulate/uncertainty.py): peaks, their range over the model "
                                         "and the vertices, the controlled muscles' envelope",
        "required": ["covers", "vertices", "not_simulated"],
        "properties": {
            "covers": {**STRING, "description": "the declared intervals simulated, in words ('' : none)"},
            "vertices": {"type": "array", "items": open_object("one vertex: its parameters, f1 and peaks")},
            "peak_range_uncontrolled_m_per_s2": NUMBERS, "peak_range_controlled_m_per_s2": NUMBERS,
            "worst_vertex": {"type": ["string", "null"]},
            "controlled_actuator_envelope": open_object("the muscles' extremes over the model and every vertex"),
            "within_model_range": {"type": "boolean"},
            "skipped": {**STRING, "description": "the bridge's declared box, not simulated on request (--nominal-only)"},
            "not_simulated": {"type": "array", "items": STRING,
                              "description": "declared uncertainty left to the tuner's linear certificates"}},
        "additionalProperties": False},
}
_REQUIRED = ["problem", "controller", "case", "load", "runs"]

SIMULATION_SCHEMA = schema_document(SIMULATION_FILE, "ribbonopt simulation of one load case (simulation.json)", closed(
    _REQUIRED, {**_CASE_BODY, "case": open_object("the load case's settings (LoadCase fields)")}))

SUMMARY_SCHEMA = schema_document(SUMMARY_FILE, "ribbonopt simulations of several load cases (simulation/summary.json)",
                                 closed(["problem", "cases"], {
                                     "problem": STRING,
                                     "cases": {"type": "array", "items": closed(
                                         _REQUIRED, {**_CASE_BODY, "case": {**STRING, "description": "the case's label"}})}}))


@dataclass(frozen=True)
class SimulationSummary:
    """Per load case (by label): the runs' metrics and the reductions."""

    problem: str
    cases: dict  # label → {"runs": {label: metrics}, "reduction_peak_percent": …}
    document: dict = field(default_factory=dict, repr=False, compare=False)

    @staticmethod
    def from_json(doc: dict) -> "SimulationSummary":
        return SimulationSummary(str(doc["problem"]), {str(c["case"]): c for c in doc["cases"]}, doc)

    def peak(self, case: str, run: str) -> float:
        return float(self.cases[case]["runs"][run]["peak_acceleration_m_per_s2"])

    def comfort_class(self, case: str, run: str) -> str:
        return str(self.cases[case]["runs"][run]["comfort_class"])


def read_simulation_summary(folder: str | Path, *, missing_ok: bool = False) -> SimulationSummary | None:
    """From a results folder (the file is ``simulation/summary.json`` in it)."""
    doc = read_artefact(Path(folder) / "simulation" / SUMMARY_FILE, SUMMARY_SCHEMA,
                        "simulation summary (summary.json)", missing_ok=missing_ok)
    return None if doc is None else SimulationSummary.from_json(doc)
