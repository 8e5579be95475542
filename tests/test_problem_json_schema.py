"""The problem files' JSON Schema is what the loader accepts: read off it, written where
editors and the package find it, valid for the shipped problems, refusing what the
loader refuses (unknown keys, values past a bound), and free of any one problem's names."""

from __future__ import annotations

import copy

import jsonschema
import pytest

from conftest import ROOT
from ribbonopt.errors import ProblemError
from ribbonopt.problem.json_schema import (BY_HAND, REFUSED, SCHEMA_PATHS, problem_schema, recorded_keys,
                                           schema_text, shipped_bases)
from ribbonopt.problem.loader import parse_problem


@pytest.fixture(scope="module")
def schema():
    return problem_schema()


def test_the_written_schemas_are_current(schema):
    jsonschema.Draft202012Validator.check_schema(schema)
    text = schema_text()
    for p in SCHEMA_PATHS:
        assert p.read_text(encoding="utf-8") == text, f"{p} is stale: python -m ribbonopt.problem.json_schema"
    for name in ("tub_setup_a.toml", "tub_setup_b.toml"):  # and the shipped problems point editors at it
        assert (ROOT / "problems" / name).read_text().splitlines()[0] == "#:schema ../docs/schemas/problem.schema.json"


def test_the_shipped_problems_are_valid_and_a_typo_is_refused_by_both(schema):
    for raw in shipped_bases():
        jsonschema.validate(raw, schema)
    raw = shipped_bases()[0]
    raw.setdefault("tuning", {})["sampel_time_s"] = 1e-3
    with pytest.raises(jsonschema.ValidationError, match="sampel_time_s"):
        jsonschema.validate(raw, schema)
    with pytest.raises(ProblemError, match="unknown key") as e:
        parse_problem(raw, file="t.toml", default_name="t")
    assert "sampel_time_s" in str(e.value)


def test_every_key_is_typed_from_the_loader_or_by_hand_and_the_hand_ones_are_still_read():
    seen = recorded_keys()
    untyped = {(p, k) for p, t in seen.items() for k, v in t.items()
               if v[0] not in ("number", "integer", "string", "numbers", "number_or_list", "sub", "tables")}
    hand = {(p, k) for p, t in BY_HAND.items() for k in t}
    assert untyped <= hand | REFUSED, f"type these in BY_HAND: {sorted(untyped - hand - REFUSED)}"
    assert hand | REFUSED <= {(p, k) for p, t in seen.items() for k in t}, "BY_HAND names a key the loader no longer reads"


def _numeric_bounds(schema):
    for section, sub in schema["properties"].items():
        for key, s in sub.get("properties", {}).items() if sub.get("type") == "object" else ():
            if s.get("type") in ("number", "integer") and ("maximum" in s or "exclusiveMinimum" in s or "minimum" in s):
                yield section, key, s


def test_a_value_past_a_bound_of_the_schema_is_refused_by_the_loader_naming_the_key(schema):
    base = shipped_bases()[0]
    validator = jsonschema.Draft202012Validator(schema)  # checked once (jsonschema.validate checks it every call)
    checked = 0
    for section, key, s in _numeric_bounds(schema):
        bad = []
        if "maximum" in s:
            bad.append(s["maximum"] * 2 + 1)
        if "exclusiveMinimum" in s:
            bad.append(s["exclusiveMinimum"] - 1)
        elif "minimum" in s:
            bad.append(s["minimum"] - 1)
        for v in bad:
            raw = copy.deepcopy(base)
            raw.setdefault(section, {})[key] = int(v) if s["type"] == "integer" else float(v)
            if section == "controller":
                raw["controller"] = {"gain_Ns_per_m": 1000.0, "delay_s": 0.1, key: raw["controller"][key]}
            with pytest.raises(jsonschema.ValidationError):
                validator.validate(raw)
            with pytest.raises(ProblemError) as e:
                parse_problem(raw, file="t.toml", default_name="t")
            assert key in str(e.value), (section, key, v, str(e.value))
            checked += 1
    assert checked == 154, checked  # docs/problem-format.md gives this count


def test_no_enum_holds_a_name_of_the_shipped_problems(schema):
    names = set()
    for raw in shipped_bases():
        names |= {a["name"] for a in raw.get("actuators", [])} | {s["name"] for s in raw.get("sensors", [])}
        names |= {m["configuration"] for m in raw.get("measurements", {}).get("frequencies", [])}
    enums = [v for v in _walk(schema) if isinstance(v, dict) and "enum" in v]
    assert enums and not names & {x for e in enums for x in e["enum"]}


def _walk(node):
    yield node
    if isinstance(node, dict):
        for v in node.values():
            yield from _walk(v)
    elif isinstance(node, list):
        for v in node:
            yield from _walk(v)
