"""Every stage artefact's JSON Schema, written to ``docs/schemas/`` by
``python -m ribbonopt.stages.schemas`` (a test keeps the files equal to these)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ribbonopt.actuator.artefact import RESPONSE_SCHEMA
from ribbonopt.codegen.manifest import MANIFEST_SCHEMA
from ribbonopt.control.controller import TUNING_SCHEMA
from ribbonopt.identify.artefact import IDENTIFICATION_SCHEMA
from ribbonopt.model.artefact import MODEL_SCHEMA
from ribbonopt.simulate.artefact import SIMULATION_SCHEMA, SUMMARY_SCHEMA

__all__ = ["ARTEFACT_SCHEMAS", "INPUT_SCHEMAS", "schema_text", "write_schemas"]

#: file in docs/schemas/ → schema; the artefact's path in a results folder is in its title
ARTEFACT_SCHEMAS = {
    "model.schema.json": MODEL_SCHEMA,
    "actuator-response.schema.json": RESPONSE_SCHEMA,
    "identification.schema.json": IDENTIFICATION_SCHEMA,
    "tuning.schema.json": TUNING_SCHEMA,
    "simulation.schema.json": SIMULATION_SCHEMA,
    "simulation-summary.schema.json": SUMMARY_SCHEMA,
    "manifest.schema.json": MANIFEST_SCHEMA,
}


#: docs/schemas/ also holds the problem files' schema, an input rather than an artefact,
#: written by ``python -m ribbonopt.problem.json_schema`` (it loads problems to be read off)
INPUT_SCHEMAS = ("problem.schema.json",)


def schema_text(schema: dict) -> str:
    return json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def write_schemas(folder: Path) -> list[Path]:
    from ribbonopt.io.atomic import write_text

    out = []
    for name, schema in ARTEFACT_SCHEMAS.items():
        write_text(Path(folder) / name, schema_text(schema))
        out.append(Path(folder) / name)
    return out


if __name__ == "__main__":  # python -m ribbonopt.stages.schemas [docs/schemas]
    if len(sys.argv) > 2 or (len(sys.argv) == 2 and sys.argv[1].startswith("-")):
        print("usage: python -m ribbonopt.stages.schemas [FOLDER]  (writes every artefact schema; "
              "default docs/schemas)", file=sys.stderr)
        sys.exit(0 if sys.argv[1:] in (["-h"], ["--help"]) else 2)
    for p in write_schemas(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/schemas")):
        print(p)
