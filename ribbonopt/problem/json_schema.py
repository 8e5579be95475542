"""A JSON Schema of problem files, read off the loader itself.

Editors check and complete TOML against a JSON Schema (Taplo and "Even Better TOML" in
VS Code take a ``#:schema PATH`` line at the top of the file). The schema is not written
by hand, so it cannot drift from what :mod:`ribbonopt.problem.loader` accepts: loading the
shipped problems with every :class:`~ribbonopt.problem.reader.TableReader` read recorded
gives each table's keys with their type, default, bounds and choices. A key the loader
reads only when it is present (``has``, or ``raw`` with no default) is probed: put into a
shipped problem with a value of each kind in turn, the first kind the loader reads it as
is its type. Keys the probes cannot type are left open (``{}``). Each table refuses keys
it does not list, as the loader does.

``python -m ribbonopt.problem.json_schema`` writes ``ribbonopt/data/problem.schema.json``
(shipped in the package) and ``docs/schemas/problem.schema.json``; a test keeps both
equal to what this module builds.
"""

from __future__ import annotations

import copy
import json
import re
import tomllib
from contextlib import contextmanager
from pathlib import Path

from ribbonopt.problem import reader as _reader

__all__ = ["problem_schema", "SCHEMA_PATHS", "recorded_keys", "BY_HAND", "REFUSED", "schema_text"]

ROOT = Path(__file__).resolve().parents[2]
#: where the schema is written (the first ships in the package)
SCHEMA_PATHS = (Path(__file__).resolve().parents[1] / "data" / "problem.schema.json",
                ROOT / "docs" / "schemas" / "problem.schema.json")
_SHIPPED = ("tub_setup_a.toml", "tub_setup_b.toml", "generic_steel_footbridge.toml")
_TYPED = ("number", "integer", "string", "numbers", "number_or_list", "sub", "tables")
_PROBES = (1.0, [1.0, 1.0], "x", True, 1, {}, [{}])


def _norm(path: str) -> str:
    return re.sub(r"\[\d+\]", "[]", path)


@contextmanager
def _recording():
    """Every read of every TableReader, as {table path: {key: (method, kwargs)}}."""
    seen: dict[str, dict[str, tuple]] = {}
    cls = _reader.TableReader
    originals = {m: getattr(cls, m) for m in _TYPED + ("raw", "has")}

    def wrap(method):
        orig = originals[method]

        def f(self, name, *args, **kw):
            table = seen.setdefault(_norm(self.path), {})
            old = table.get(name)
            if method in _TYPED or old is None:
                takes_default = method in ("number", "integer", "string", "numbers", "raw")
                default = (args[0] if args else kw.get("default")) if takes_default else None
                if default is _reader._MISSING:
                    default = None
                table[name] = (method, {k: v for k, v in kw.items() if k != "default"}, default)
            return orig(self, name, *args, **kw)

        return f

    for m in originals:
        setattr(cls, m, wrap(m))
    try:
        yield seen
    finally:
        for m, orig in originals.items():
            setattr(cls, m, orig)


def _load(raw: dict, seen_into: dict) -> None:
    from ribbonopt.problem.loader import parse_problem

    with _recording() as seen:
        try:
            parse_problem(raw, file="<schema probe>", default_name="probe")
        except Exception:  # noqa: BLE001 - a probe may well be refused; what was read counts
            pass
    for path, keys in seen.items():
        table = seen_into.setdefault(path, {})
        for k, v in keys.items():
            if k not in table or (table[k][0] not in _TYPED and v[0] in _TYPED):
                table[k] = v


def _put(raw: dict, path: str, key: str, value) -> dict:
    out = copy.deepcopy(raw)
    node = out
    for part in [p for p in path.split(".") if p]:
        if part.endswith("[]"):
            lst = node.setdefault(part[:-2], [])
            if not lst:
                lst.append({})
            node = lst[0]
        else:
            node = node.setdefault(part, {})
    node[key] = value
    return out


def shipped_bases() -> list[dict]:
    return [tomllib.loads((ROOT / "problems" / f).read_text(encoding="utf-8")) for f in _SHIPPED]


def recorded_keys(bases: list[dict] | None = None) -> dict[str, dict[str, tuple]]:
    """{table path: {key: (method, limits, default)}} of everything the loader reads,
    loading ``bases`` (default: the shipped problems) and probes of them."""
    bases = copy.deepcopy(bases) if bases is not None else shipped_bases()
    bases.append(dict(copy.deepcopy(bases[0]), controller=dict(_CONTROLLER)))
    bases.append(copy.deepcopy(_UFF_PROBE))
    bases.append(copy.deepcopy(_IDENTIFIED_PROBE))
    seen: dict[str, dict] = {}
    for raw in bases:
        _load(raw, seen)
    for _ in range(3):  # a probed sub-table can reveal keys of its own
        untyped = [(p, k) for p, t in seen.items() for k, v in t.items() if v[0] not in _TYPED]
        for path, key in untyped:
            for probe in _PROBES:
                got: dict[str, dict] = {}
                _load(_put(bases[0], path, key, probe), got)
                v = got.get(path, {}).get(key)
                if v is not None and v[0] in _TYPED:
                    seen[path][key] = v
                    for p2, t2 in got.items():
                        for k2, v2 in t2.items():
                            seen.setdefault(p2, {}).setdefault(k2, v2)
                    break
    return seen


_POSITIVE = {"type": "number", "exclusiveMinimum": 0}
_MODE_NUMBERS = {"type": "array", "items": {"type": "integer", "minimum": 1}, "minItems": 1}
#: Keys the loader reads only beside others (one of two alternatives, or a free-form
#: table), which probing one at a time cannot type, and keys whose allowed values are
#: names from the problem itself: typed here, each still read by the loader (tested),
#: with what the loader checks them for.
BY_HAND = {
    "bridge": {"plate_lengths_m": {"type": "array", "items": _POSITIVE, "description": "one per plate (m)"},
               "length_m": _POSITIVE | {"description": "the bridge length (m): a plate chain's with plate_count; a modal bridge's deck"},
               "plate_masses_kg": {"anyOf": [_POSITIVE, {"type": "array", "items": _POSITIVE}],
                                   "description": "one for all plates, or one per plate; or total_mass_kg"},
               "ribbon_EA_N": _POSITIVE | {"description": "instead of bearing_stiffness_N_per_m"},
               "weight_stiffening_N_per_m_per_kg": {
                   "type": "array", "items": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
                   "description": "kind = 'modal': per station an n × n symmetric matrix, the modal stiffness a kg "
                                  "standing there adds (N/m per kg)"},
               "uff_modes": {"type": "array", "minItems": 1, "items": {"type": "integer", "minimum": 1},
                             "description": "kind = 'modal', uff_file: the file's modes to retain (default all)"},
               "damping_percent": {"type": "array", "items": {"type": "number", "minimum": 0, "maximum": 100},
                                   "description": "kind = 'modal', uff_file: per retained mode, instead of the "
                                                  "file's damping"},
               "shapes_csv": {"type": "string", "description": "kind = 'modal': a CSV of stations × modes beside "
                                                               "the problem file, instead of stations_m and shape"},
               "stations_m": {"type": "array", "items": {"type": "number", "minimum": 0},
                              "description": "kind = 'modal': deck positions of the shapes (m), 0 … length_m"},
               # a modal bridge from identify's result (problem/identified_reader.py)
               "identification": {"type": "string", "description": "kind = 'modal': an identification.json of "
                                                                   "'ribbonopt identify', instead of the modes table"},
               "identification_record": {"type": "string", "description": "kind = 'modal', identification: which "
                                                                          "record (default: the only one)"},
               "channel_positions_m": {"type": "object", "additionalProperties": {"type": "number", "minimum": 0},
                                       "description": "kind = 'modal', identification: channel name = its deck "
                                                      "position (m); channels not given are left out"},
               "identified_modes": {"type": "array", "minItems": 1, "items": {"type": "integer", "minimum": 1},
                                    "description": "kind = 'modal', identification: the record's modes to retain"},
               "supported_ends": {"type": "boolean", "default": True,
                                  "description": "kind = 'modal', identification: the shapes are 0 at both ends"},
               "modal_mass_kg": {"type": "array", "items": _POSITIVE,
                                 "description": "kind = 'modal', identification: per retained mode, of the unit-peak "
                                                "shape (or added_mass)"},
               "added_mass": {"type": "object", "description": "kind = 'modal', identification: an added-mass test "
                                                               "scales the shapes",
                              "properties": {"mass_kg": _POSITIVE, "position_m": {"type": "number", "minimum": 0},
                                             "identification": {"type": "string"},
                                             "identification_record": {"type": "string"}},
                              "required": ["mass_kg", "position_m", "identification"], "additionalProperties": False}},
    "force_control": {"feedforward": {"type": "boolean", "default": True}},
    "actuator": {"stroke_limiter": {"type": "boolean", "default": True,
                                    "description": "kind = 'inertial': the controller's stroke limiter "
                                                   "(docs/modal-bridge.md)"}},
    "bridge.modes[]": {"shape": {"type": "array", "items": {"type": "number"},
                                 "description": "a modal bridge's shape at stations_m (any scaling); or shapes_csv"}},
    "identification": {"configuration": {"type": "string", "description": "a [[measurements.frequencies]] "
                                                                           "configuration"},
                       "fit": {"type": "array", "minItems": 1, "items": {"enum": [
                           "prestress_N", "bearing_stiffness_N_per_m", "mass_scale", "railing_stiffness_Nm_per_rad"]},
                               "default": ["prestress_N", "bearing_stiffness_N_per_m"]},
                       "modes": _MODE_NUMBERS, "damping_modes": _MODE_NUMBERS,
                       "resample": {"type": "boolean", "default": False,
                                    "description": "interpolate jittered record time stamps onto a uniform grid"},
                       "mode_types": {"type": "array", "items": {"enum": ["symmetric", "antisymmetric"]}},
                       "channel_positions_m": {"type": "object", "additionalProperties": {"type": "number",
                                                                                          "minimum": 0}}},
    "tuning": {"actuator": {"type": "string", "description": "one of the problem's [[actuators]] names"},
               "sensor": {"type": "string", "description": "one of the problem's [[sensors]] names"},
               "target_modes": {"type": "array", "minItems": 1, "maxItems": 6, "uniqueItems": True,
                                "items": {"type": "integer", "minimum": 1}, "default": [1],
                                "description": "the modes to damp, one channel each (docs/multimode.md)"},
               "shared_delay": {"type": "boolean", "default": False,
                                "description": "one delay for every channel of a multimode tuning"},
               "structure": {"anyOf": [{"type": "string"}, {"type": "array", "minItems": 1,
                                                             "items": {"type": "string"}}],
                             "default": "first_order",
                             "description": "the filter structure, e.g. 'butterworth3+notch@5', a list of them "
                                            "or 'auto': the tuner keeps the best (docs/control.md); with "
                                            "target_modes one for every channel or a list of one per target "
                                            "mode (docs/multimode.md)"}},
    "controller": {"actuator": {"type": "string", "description": "one of the problem's [[actuators]] names"},
                   "sensor": {"type": "string", "description": "one of the problem's [[sensors]] names"}},
    "measurements": {"compare_with": {"type": "string", "description": "a [[measurements.frequencies]] configuration"}},
    "study": {"comfort_goal": {"anyOf": [{"type": "string", "description": "a class of the design code: CL1-CL3 "
                                                                          "(bachmann_ammann, hivoss), maximum/mean/"
                                                                          "minimum (setra)"},
                                         {"type": "number", "exclusiveMinimum": 0, "maximum": 10,
                                          "description": "a peak acceleration limit (m/s²)"}],
                               "description": "what the controlled bridge must meet in every load case; default the "
                                              "design code's own requirement"}},
    "muscle": {"coefficients": {"type": "object", "additionalProperties": {"type": "number"},
                                "description": "the force map's coefficients, the family's keys"}},
}
#: Keys the loader reads only to refuse them with a message (an older spelling).
REFUSED = {("identification", "max_frequency_hz")}
#: A modal bridge from a universal file (absent: the keys before the file are read all the same).
_UFF_PROBE = {"bridge": {"kind": "modal", "length_m": 30.0, "uff_file": "<schema probe>.unv"}}
#: A modal bridge from identify's result (its keys are read before the file is opened).
_IDENTIFIED_PROBE = {"bridge": {"kind": "modal", "length_m": 30.0, "identification": "<schema probe>.json",
                                "channel_positions_m": {}}}
#: A shipped problem with a [controller] table, so that table's keys are read too.
_CONTROLLER = {"gain_Ns_per_m": 1000.0, "delay_s": 0.1}


def _number(limits: dict, integer: bool = False) -> dict:
    s = {"type": "integer" if integer else "number"}
    if limits.get("minimum") is not None:
        s["minimum"] = limits["minimum"]
    if limits.get("maximum") is not None:
        s["maximum"] = limits["maximum"]
    if limits.get("positive"):
        s["exclusiveMinimum"] = 0
    return s


def _json_default(v):
    if isinstance(v, (tuple, list)):
        return [_json_default(x) for x in v]
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return None


def _key_schema(method: str, limits: dict, default, tables: dict, path: str) -> dict:
    if method == "number":
        s = _number(limits)
    elif method == "integer":
        s = _number(limits, integer=True)
    elif method == "string":
        s = {"type": "string"}
        if limits.get("choices"):
            s["enum"] = list(limits["choices"])
    elif method == "numbers":
        s = {"type": "array", "items": _number({k: v for k, v in limits.items() if k != "length"})}
        if limits.get("length") is not None:
            s["minItems"] = s["maxItems"] = limits["length"]
    elif method == "number_or_list":
        one = _number(limits)
        s = {"anyOf": [one, {"type": "array", "items": one}]}
    elif method == "sub":
        s = _table(tables, path)
    elif method == "tables":
        s = {"type": "array", "items": _table(tables, path + "[]")}
    else:
        s = {}
    d = _json_default(default)
    if d is not None and method not in ("sub", "tables"):
        s["default"] = d
    return s


def _table(tables: dict, path: str) -> dict:
    keys = tables.get(path, {})
    hand = BY_HAND.get(path, {})
    props = {}
    for k, (m, lim, d) in sorted(keys.items()):
        if (path, k) in REFUSED:
            continue
        props[k] = hand[k] if k in hand else _key_schema(m, lim, d, tables, f"{path}.{k}" if path else k)
    return {"type": "object", "properties": props, "additionalProperties": False}


def problem_schema(bases: list[dict] | None = None) -> dict:
    """The JSON Schema (draft 2020-12) of a ribbonopt problem file."""
    from ribbonopt.version import __version__

    tables = recorded_keys(bases)
    s = _table(tables, "")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            "$id": "https://ribbonopt.invalid/schemas/problem.schema.json",
            "title": f"ribbonopt problem file (ribbonopt {__version__})",
            "description": "Read off ribbonopt.problem.loader (python -m ribbonopt.problem.json_schema); "
                           "docs/problem-format.md explains every key. Bounds that depend on other keys "
                           "(a position on the deck, a list per plate) are checked by the loader only.",
            **s}


def schema_text() -> str:
    return json.dumps(problem_schema(), indent=1, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    from ribbonopt.io.atomic import write_text

    text = schema_text()
    for p in SCHEMA_PATHS:
        write_text(p, text)
        print(p)
