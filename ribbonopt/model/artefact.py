"""``model.json``: its schema and its one reader (written by ``ModelResult.to_json``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ribbonopt.io.artefact import NUMBER, NUMBERS, STRING, STRINGS, array, closed, nullable, open_object, read_artefact, \
    schema_document

__all__ = ["MODEL_FILE", "MODEL_SCHEMA", "ModelRecord", "read_model_record"]

MODEL_FILE = "model.json"

_MATRIX = array(NUMBERS)
MODEL_SCHEMA = schema_document(MODEL_FILE, "ribbonopt model of one pedestrian scenario (model.json)", closed(
    ["problem", "scenario", "frequencies_hz", "mode_types", "modal_masses_kg", "damping_ratios", "midspan_sag_m"],
    {
        "problem": STRING,
        "scenario": {**STRING, "description": "the pedestrian scenario analysed ('empty': the bare deck)"},
        "plate_count": {"type": "integer", "minimum": 1},
        "geometry": {"enum": ["small_angle", "exact"]},
        "parameters": open_object("the model parameters the analysis used", NUMBER),
        "frequencies_hz": {**NUMBERS, "description": "natural frequencies, lowest first (Hz)"},
        "mode_types": {**array({"enum": ["symmetric", "antisymmetric"]})},
        "modal_masses_kg": {**NUMBERS, "description": "per mode, for unit-peak vertical deck shapes (kg)"},
        "damping_ratios": {**NUMBERS, "description": "modal damping ratios (fraction of critical)"},
        "midspan_sag_m": {**nullable(NUMBER), "description": "sag at midspan at the operating point (m); null: a modal "
                                                             "bridge, which has no static model"},
        "bridge_kind": {"enum": ["plate_chain", "modal"]},
        "horizontal_force_N": NUMBER,
        "shortening_m": NUMBER,
        "operating_point_q_m": NUMBERS,
        "actuator_participation": open_object("per actuator pair, its modal force per newton of pair tension", NUMBERS),
        "actuator_participation_unit": STRING,
        "comparison": nullable(open_object("model against a frequency configuration, mode by mode")),
        "state_space": closed(["A", "B", "C", "D"], {"A": _MATRIX, "B": _MATRIX, "C": _MATRIX, "D": _MATRIX,
                                                     "states": STRINGS, "inputs": STRINGS, "outputs": STRINGS},
                              "the linearised bridge: pair tensions (N) in, sensor accelerations (m/s²) out"),
    }))


@dataclass(frozen=True)
class ModelRecord:
    """What later stages and the reports read of a model: per mode, and the sag."""

    problem: str
    scenario: str
    frequencies_hz: tuple[float, ...]
    mode_types: tuple[str, ...]
    modal_masses_kg: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    midspan_sag_m: float | None
    document: dict = field(default_factory=dict, repr=False, compare=False)

    @staticmethod
    def from_json(doc: dict) -> "ModelRecord":
        return ModelRecord(str(doc["problem"]), str(doc["scenario"]), tuple(map(float, doc["frequencies_hz"])),
                           tuple(map(str, doc["mode_types"])), tuple(map(float, doc["modal_masses_kg"])),
                           tuple(map(float, doc["damping_ratios"])), None if doc["midspan_sag_m"] is None else float(doc["midspan_sag_m"]), doc)


def read_model_record(folder: str | Path, *, missing_ok: bool = False) -> ModelRecord | None:
    doc = read_artefact(Path(folder) / MODEL_FILE, MODEL_SCHEMA, "model file (model.json)", missing_ok=missing_ok)
    return None if doc is None else ModelRecord.from_json(doc)
