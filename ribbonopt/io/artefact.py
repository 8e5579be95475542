"""Stage artefacts on disk: JSON Schema builders and the one way a stage's file is read.

Each stage's file has a schema next to its serialiser (draft 2020-12, top level closed,
so a key the serialiser adds and the schema lacks fails the schema test) and a record
type whose ``from_json`` is the only reader. ``read_artefact`` applies the part of the
schema a reader relies on without a schema library: the document is an object, the
required keys are there, and the top-level values have their declared JSON types.
"""

from __future__ import annotations

from pathlib import Path

from ribbonopt.errors import ProblemError
from ribbonopt.io.read import parse_user_json, read_user_bytes

__all__ = ["NUMBER", "NUMBERS", "STRING", "STRINGS", "nullable", "array", "closed", "open_object", "schema_document",
           "read_artefact", "check_document"]

NUMBER = {"type": "number"}
NUMBERS = {"type": "array", "items": NUMBER}
STRING = {"type": "string"}
STRINGS = {"type": "array", "items": STRING}


def nullable(schema: dict) -> dict:
    return {"anyOf": [{"type": "null"}, schema]}


def array(items: dict) -> dict:
    return {"type": "array", "items": items}


def closed(required: list[str], properties: dict, description: str | None = None) -> dict:
    """An object with exactly these keys (the required ones always present)."""
    out = {"type": "object", "required": list(required), "properties": properties, "additionalProperties": False}
    if description:
        out["description"] = description
    return out


def open_object(description: str | None = None, values: dict | None = None) -> dict:
    out: dict = {"type": "object"}
    if values is not None:
        out["additionalProperties"] = values
    if description:
        out["description"] = description
    return out


def schema_document(file_name: str, title: str, body: dict) -> dict:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": f"https://ribbonopt.invalid/schemas/{file_name.replace('.json', '')}.schema.json",
            "title": title, **body}


_PY_TYPES = {"object": dict, "array": list, "string": str, "number": (int, float), "integer": int,
             "boolean": bool, "null": type(None)}


def _types_of(schema: dict) -> tuple | None:
    if "type" in schema:
        t = schema["type"]
        return tuple(t) if isinstance(t, list) else (t,)
    if "anyOf" in schema and all("type" in s for s in schema["anyOf"]):
        return tuple(s["type"] for s in schema["anyOf"])
    return None


def check_document(doc, schema: dict, source: str, what: str) -> dict:
    """ProblemError naming the file and key when ``doc`` lacks what ``schema`` requires."""
    if not isinstance(doc, dict):
        raise ProblemError(f"not a {what}: the top level is {type(doc).__name__}, not an object", file=source)
    for key in schema.get("required", ()):
        if key not in doc:
            raise ProblemError(f"not a complete {what}: no '{key}'", file=source, key=key)
    for key, sub in schema.get("properties", {}).items():
        types = _types_of(sub)
        if key in doc and types is not None:
            v = doc[key]
            ok = any(isinstance(v, _PY_TYPES[t]) and not (t in ("number", "integer") and isinstance(v, bool))
                     for t in types)
            if not ok:
                raise ProblemError(f"'{key}' is {type(v).__name__}; the {what} has {' or '.join(types)} there",
                                   file=source, key=key)
    return doc


def read_artefact(path: str | Path, schema: dict, what: str, *, missing_ok: bool = False) -> dict | None:
    """The checked JSON document of a stage's file (None if absent and ``missing_ok``)."""
    path = Path(path)
    if missing_ok and not path.is_file():
        return None
    return check_document(parse_user_json(read_user_bytes(path, what), path, what), schema, str(path), what)
