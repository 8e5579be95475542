"""``identification/identification.json``: its schema and its one reader (written by
``IdentificationResult.to_json``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ribbonopt.io.artefact import NUMBER, NUMBERS, STRING, STRINGS, array, closed, nullable, open_object, read_artefact, \
    schema_document

__all__ = ["IDENTIFICATION_FILE", "IDENTIFICATION_SCHEMA", "IdentificationRecord", "read_identification_record"]

IDENTIFICATION_FILE = "identification.json"  # in the stage's folder identification/

_FIT_MODE = closed(["mode", "measured_hz", "fitted_hz", "residual_percent"], {
    "mode": {"type": "integer"}, "type": STRING, "model_mode": {"type": "integer"},
    "measured_hz": NUMBER, "initial_hz": NUMBER, "fitted_hz": NUMBER,
    "initial_residual_percent": NUMBER, "residual_percent": NUMBER})

_FREQUENCY_FIT = closed(
    ["configuration", "parameters", "values", "ci95"],
    {"configuration": STRING, "parameters": STRINGS,
     "values": open_object("fitted value per parameter (SI units of the problem key)", NUMBER),
     "start": open_object("the problem's value per parameter", NUMBER),
     "ci95": open_object("95 % interval per parameter", {"type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2}),
     "std": open_object("standard deviation per parameter", NUMBER),
     "correlation": array(NUMBERS), "condition_number": NUMBER, "modes": array(_FIT_MODE),
     "warnings": STRINGS, "iterations": {"type": "integer"}, "converged": {"type": "boolean"},
     "prior_sd": nullable(open_object("prior standard deviation per parameter (SI units; null: none)", nullable(NUMBER))),
     "frequency_sd": nullable(NUMBER), "covariance_scale": NUMBER},
    "stiffness (and mass) fitted to measured natural frequencies")

_DAMPING = closed(["zeta"], {
    "zeta": NUMBER, "ci95": nullable({"type": "array", "items": NUMBER}), "frequency_hz": nullable(NUMBER),
    "frequency_ci95_hz": nullable({"type": "array", "items": NUMBER}), "estimates": {"type": "integer", "minimum": 1},
    "spread": nullable(NUMBER), "methods": STRINGS}, "combined estimate of one model mode over records")

IDENTIFICATION_SCHEMA = schema_document(
    "identification.json", "ribbonopt parameter identification (identification/identification.json)", closed(
        ["problem", "frequency_fit", "records", "modal_damping", "warnings", "missing"],
        {"problem": STRING,
         "frequency_fit": nullable(_FREQUENCY_FIT),
         "records": array(open_object("one record: provenance, cleaning, analysis and pairing")),
         "parameters": array(closed(["name", "prior", "posterior", "ci95", "identified", "written"], {
             "name": STRING, "prior": NUMBER, "prior_sd": nullable(NUMBER), "posterior": NUMBER,
             "ci95": {"type": "array", "items": nullable(NUMBER)}, "identified": {"type": "boolean"},
             "why_not_identified": STRING, "written": NUMBER},
             "a fitted parameter: prior, posterior, whether the data identify it, the value written")),
         "declared_uncertainty": open_object("[tuning] range key → the identified parameters' 95 % interval",
                                             {"type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2}),
         "refused": {"type": "boolean", "description": "a record does not match the model: no identified problem"},
         "asked_modes": nullable({"type": "array", "items": {"type": "integer"}}),
         "modal_damping": open_object("per model mode (1-based, as a string)", _DAMPING),
         "rejected_damping": open_object("per model mode: an estimate not written (interval too wide)", {"type": "object"}),
         "unpaired_modes": array(open_object("a mode found in a record that pairs with no model mode")),
         "model_frequencies_hz": NUMBERS, "model_mode_types": STRINGS,
         "warnings": STRINGS, "missing": {**STRINGS, "description": "what was asked for and not estimated"}}))


@dataclass(frozen=True)
class IdentificationRecord:
    """What the reports and the study read of an identification."""

    problem: str
    fitted: dict  # parameter → value
    ci95: dict  # parameter → (lo, hi)
    configuration: str | None
    fit_modes: tuple[dict, ...]
    modal_damping: dict  # model mode (int) → combined estimate
    warnings: tuple[str, ...]
    missing: tuple[str, ...]
    document: dict = field(default_factory=dict, repr=False, compare=False)

    @staticmethod
    def from_json(doc: dict) -> "IdentificationRecord":
        ff = doc.get("frequency_fit") or {}
        return IdentificationRecord(
            str(doc["problem"]), dict(ff.get("values") or {}), {k: tuple(v) for k, v in (ff.get("ci95") or {}).items()},
            ff.get("configuration"), tuple(ff.get("modes") or ()),
            {int(k): v for k, v in (doc.get("modal_damping") or {}).items()},
            tuple(doc.get("warnings") or ()), tuple(doc.get("missing") or ()), doc)


def read_identification_record(folder: str | Path, *, missing_ok: bool = False) -> IdentificationRecord | None:
    """From a results folder (the file is ``identification/identification.json`` in it)."""
    doc = read_artefact(Path(folder) / "identification" / IDENTIFICATION_FILE, IDENTIFICATION_SCHEMA,
                        "identification file (identification.json)", missing_ok=missing_ok)
    return None if doc is None else IdentificationRecord.from_json(doc)
