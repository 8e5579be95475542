"""Every stage artefact has a published JSON Schema, its files follow it, and its one
reader refuses a file that lacks what it needs."""

from __future__ import annotations

import json

import pytest

from conftest import ROOT
from ribbonopt.errors import ProblemError
from ribbonopt.stages.schemas import ARTEFACT_SCHEMAS, INPUT_SCHEMAS, schema_text

jsonschema = pytest.importorskip("jsonschema")


def test_docs_hold_the_current_schemas_and_each_is_a_valid_schema():
    folder = ROOT / "docs" / "schemas"
    assert sorted(p.name for p in folder.glob("*.schema.json")) == sorted([*ARTEFACT_SCHEMAS, *INPUT_SCHEMAS])
    for name, schema in ARTEFACT_SCHEMAS.items():
        assert (folder / name).read_text(encoding="utf-8") == schema_text(schema), \
            f"regenerate docs/schemas/{name}: python -m ribbonopt.stages.schemas"
        jsonschema.Draft202012Validator.check_schema(schema)


@pytest.fixture(scope="module")
def artefacts(default_problem, tmp_path_factory):
    """Each stage run once on the shipped problem (half-second loads: the files, not the
    peaks, are under test here; no figures)."""
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.control.loop.structure import ControllerParams
    from ribbonopt.control.controller import Controller
    from ribbonopt.simulate.loads import LoadCase
    from ribbonopt.stages.actuator import write_force_loop_response
    from ribbonopt.stages.identify import write_identification
    from ribbonopt.stages.model import write_model
    from ribbonopt.stages.simulate import write_simulations

    d = tmp_path_factory.mktemp("artefacts")
    p = default_problem
    write_model(p, d, figures=False)
    write_force_loop_response(p, d, figures=False)
    write_identification(p, d, figures=False)
    design = ControllerParams((6403.053,), 0.15774, 0.2, 1.0, variant="acceleration", signs=(-1.0,), sample_time_s=1e-3)
    write_simulations(p, d, [LoadCase("free", 0.5), LoadCase("walk", 0.5)], Controller.single_loop(design, p, source="test"),
                      "test", backend="python", figures=False)
    (d / "controller").mkdir()
    (d / "controller" / "manifest.json").write_text(export_controller(p, None, None).files["manifest.json"])
    return d


FILES = {"model.schema.json": "model.json", "actuator-response.schema.json": "actuator/response.json",
         "identification.schema.json": "identification/identification.json",
         "simulation.schema.json": "simulation/walk/simulation.json",
         "simulation-summary.schema.json": "simulation/summary.json",
         "manifest.schema.json": "controller/manifest.json"}


@pytest.mark.parametrize("schema_name", sorted(FILES))
def test_each_stage_writes_what_its_schema_says(artefacts, schema_name):
    schema = ARTEFACT_SCHEMAS[schema_name]
    doc = json.loads((artefacts / FILES[schema_name]).read_text())
    jsonschema.validate(doc, schema)
    # the top level is closed: a key the serialiser adds must be added to the schema too
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**doc, "not_in_the_schema": 1}, schema)


def _undescribed(doc, schema: dict, path: str = "") -> list[str]:
    """Keys of ``doc`` its schema does not name: an object's keys must be among its
    ``properties``, unless the schema types its values as a map (``additionalProperties``
    a schema: the keys are data, mode numbers or parameter names)."""
    alts = [a for a in schema.get("anyOf", [schema]) if a.get("type") != "null"]
    if isinstance(doc, dict):
        sub = next((a for a in alts if a.get("type") == "object"), {})
        props, extra = sub.get("properties", {}), sub.get("additionalProperties")
        out = []
        for k, v in doc.items():
            if k in props:
                out += _undescribed(v, props[k], f"{path}/{k}")
            elif isinstance(extra, dict) and extra:
                out += _undescribed(v, extra, f"{path}/{k}")
            else:
                out.append(f"{path}/{k}")
        return out
    if isinstance(doc, list):
        sub = next((a for a in alts if a.get("type") == "array"), {})
        return [x for v in doc for x in _undescribed(v, sub.get("items", {}), f"{path}[]")]
    return []


def test_an_identification_of_records_is_described_key_by_key(tmp_path, default_problem):
    """identification.json of a hammer record, a shaker record with a free tail and a
    monitoring export split at a gap: valid, and every key of every record (kind and its
    figures, per mode the method, the other method and the reason, the pairing table,
    the match, warnings, the time base) is one the schema names, not one an open object
    lets through."""
    import numpy as np

    from ribbonopt.labdata.files import write_record
    from ribbonopt.labdata.hard import shaker, short_hammer
    from ribbonopt.labdata.monitoring import MonitoringRecord, monitoring_record, write_monitoring
    from ribbonopt.stages.identify import write_identification

    def written(name, rec):
        return write_record(tmp_path / name, rec.t_s, np.column_stack([rec.channel(c) for c in rec.channels]),
                            rec.channels, "csv-comma")

    hammer = written("hammer.csv", short_hammer(20, 0).record)
    forced = written("shaker.csv", shaker(20, 0, duration_s=60.0).record)  # its free tail's figures
    mon = monitoring_record(duration_s=120.0, fs=100.0, seed=4)
    keep = (mon.t_s < 40.0) | (mon.t_s >= 42.5)
    mon = MonitoringRecord(mon.t_s[keep], tuple((n, u, v[keep]) for n, u, v in mon.columns), mon.frequencies_hz,
                           mon.damping_ratios)
    export = write_monitoring(tmp_path / "export.csv", mon, time="iso-z", dialect="excel")
    write_identification(default_problem, tmp_path, [hammer, forced, export], figures=False)
    doc = json.loads((tmp_path / "identification" / "identification.json").read_text())
    jsonschema.validate(doc, ARTEFACT_SCHEMAS["identification.schema.json"])
    assert _undescribed(doc, ARTEFACT_SCHEMAS["identification.schema.json"]) == []
    recs = doc["records"]
    assert len(recs) == 4 and recs[0]["analysis"]["kind"] == "hammer" and recs[0]["analysis"]["modes"]
    assert recs[1]["analysis"]["kind"] == "forced" and "free_tail_s" in recs[1]["analysis"]["kind_from"]["figures"]
    assert recs[2]["time_base"]["gaps"] and recs[2]["time_base"]["start"] and recs[2]["skipped_channels"]
    assert all(r["pairing"] and "match" in r for r in recs)
    assert any(m["other_method"] for r in recs for m in r["analysis"]["modes"])
    assert any(d["damped_sine_fit"] for m in recs[0]["analysis"]["modes"] for d in m["decays"])
    # the check itself: a key the serialiser might add inside a record is caught
    recs[0]["analysis"]["modes"][0]["not_described"] = 1
    assert _undescribed(doc, ARTEFACT_SCHEMAS["identification.schema.json"]) == \
        ["/records[]/analysis/modes[]/not_described"]


def test_the_readers_give_the_numbers_the_stages_computed(artefacts, default_problem):
    from ribbonopt.codegen.manifest import read_manifest
    from ribbonopt.identify.artefact import read_identification_record
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.model.artefact import read_model_record
    from ribbonopt.simulate.artefact import read_simulation_summary

    m = read_model_record(artefacts)
    res = analyse_model(default_problem)
    assert m.frequencies_hz == tuple(res.modes.frequencies_hz.tolist())
    assert m.midspan_sag_m == res.op.midspan_sag_m
    i = read_identification_record(artefacts)
    assert set(i.fitted) == set(default_problem.identification.fit) and all(lo < i.fitted[k] < hi for k, (lo, hi) in i.ci95.items())
    s = read_simulation_summary(artefacts)
    assert set(s.cases) == {"free", "walk"}
    walk = json.loads((artefacts / "simulation" / "walk" / "simulation.json").read_text())
    assert s.peak("walk", "controlled") == walk["runs"]["controlled"]["peak_acceleration_m_per_s2"]
    assert s.comfort_class("walk", "uncontrolled") == walk["runs"]["uncontrolled"]["comfort_class"]
    man = read_manifest(artefacts / "controller")
    assert man.runtime().n_sensors == len(default_problem.sensors)


@pytest.mark.parametrize("damage, message", [
    (lambda d: {k: v for k, v in d.items() if k != "frequencies_hz"}, "no 'frequencies_hz'"),
    (lambda d: {**d, "midspan_sag_m": "0.21"}, "'midspan_sag_m' is str"),
    (lambda d: [d], "top level is list"),
])
def test_a_damaged_model_file_is_refused_naming_the_key(artefacts, tmp_path, damage, message):
    from ribbonopt.model.artefact import read_model_record

    doc = json.loads((artefacts / "model.json").read_text())
    (tmp_path / "model.json").write_text(json.dumps(damage(doc)))
    with pytest.raises(ProblemError) as err:
        read_model_record(tmp_path)
    assert message in str(err.value) and "model.json" in str(err.value)
    assert read_model_record(tmp_path / "absent", missing_ok=True) is None
