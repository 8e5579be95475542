"""Property-based tests (Hypothesis) of the readers of user files (issue 14): whatever a
file holds, the problem loader, the record readers, the muscle-data reader and the
tuning reader give a valid result or the project's own ProblemError, never another
exception. The inputs start from real files (the default problem, a lab's CSV and .lvm,
the shipped DMSP-20 points, a tuning file) and are spoiled at random, so most examples
get deep into the parsers rather than failing on the first byte.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import DEFAULT_PROBLEM, ROOT
from ribbonopt.errors import ProblemError

SETTINGS = settings(max_examples=150, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

# any value a TOML or JSON file can hold, small
scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                      st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                      max_leaves=8)


def _paths(d, prefix=()):
    """Every (path, container) of a nested dict/list structure."""
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


@st.composite
def mutated(draw, base):
    """``base`` with one to three random edits: a value replaced, a key deleted or added."""
    d = copy.deepcopy(base)
    paths = _paths(d)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        parent = d
        try:
            for k in path[:-1]:
                parent = parent[k]
            op = draw(st.sampled_from(["replace", "delete", "add"]))
            if op == "replace":
                parent[path[-1]] = draw(values)
            elif op == "delete":
                del parent[path[-1]]
            elif isinstance(parent, dict):
                parent[draw(st.text(min_size=1, max_size=10))] = draw(values)
            else:
                parent.append(draw(values))
        except (KeyError, IndexError, TypeError):
            pass  # an earlier edit removed or replaced the container: fine, the input is still spoiled
    return d


PROBLEM = tomllib.loads(DEFAULT_PROBLEM.read_text())


@SETTINGS
@given(mutated(PROBLEM))
def test_problem_loader_gives_a_problem_or_a_problem_error(data):
    from ribbonopt.problem.loader import parse_problem

    try:
        p = parse_problem(data, file="h.toml")
    except ProblemError as exc:
        assert str(exc).startswith("h.toml")
        return
    assert p.bridge.plate_count >= 2 and all(0 <= a.position_m <= p.bridge.length_m for a in p.actuators)


# ---- records


def _csv(t, y, sep, dec, header):
    rows = [sep.join(f"{v:.6g}".replace(".", dec) for v in row) for row in zip(t, *y.T)]
    return header + "\n" + "\n".join(rows) + "\n"


@st.composite
def record_bytes(draw):
    fs = draw(st.sampled_from([100.0, 500.0, 1651.0]))
    n = draw(st.integers(0, 4000))
    m = draw(st.integers(1, 3))
    t = np.arange(n) / fs
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    y = rng.standard_normal((n, m)) * draw(st.sampled_from([1e-3, 1.0, 1e6]))
    sep, dec = draw(st.sampled_from([(",", "."), (";", ","), ("\t", "."), ("\t", ","), (";", ".")]))
    units = [draw(st.sampled_from(["[g]", "[m/s^2]", "[mg]", "(g)", "", "[V]", "[m/s²]"])) for _ in range(m)]
    names = [draw(st.sampled_from(["acc", "a1", "Kanal 1", "x", "acc"])) + f"{i}" for i in range(m)]
    header = sep.join(["time [s]"] + [f"{a} {u}" for a, u in zip(names, units)])
    text = _csv(t, y, sep, dec, header)
    kind = draw(st.sampled_from(["csv", "lvm", "spoiled", "bytes"]))
    if kind == "lvm":
        text = ("LabVIEW Measurement\t\nSeparator\tTab\nDecimal_Separator\t" + dec + "\nX_Columns\tOne\n"
                "***End_of_Header***\t\n\nChannels\t" + str(m) + "\t\nSamples\t" + str(n) + "\t\nY_Unit_Label\t"
                + "\t".join(draw(st.sampled_from(["g", "m/s^2", "V"])) for _ in range(m)) + "\t\nDelta_X\t"
                + draw(st.sampled_from(["0.002", "abc", "", "-1", "0"])) + "\t\n***End_of_Header***\t\t\n"
                "X_Value\t" + "\t".join(names) + "\tComment\n"
                + "".join("\t".join(f"{v:.6g}".replace(".", dec) for v in row) + "\n" for row in zip(t, *y.T)))
    data = text.encode(draw(st.sampled_from(["utf-8", "utf-8-sig", "cp1252", "utf-16"])), errors="replace")
    if kind == "spoiled" and data:
        for _ in range(draw(st.integers(1, 20))):
            i = draw(st.integers(0, len(data) - 1))
            data = data[:i] + draw(st.binary(min_size=0, max_size=4)) + data[i + 1:]
    if kind == "bytes":
        data = draw(st.binary(max_size=2000))
    return data


@SETTINGS
@given(record_bytes())
def test_record_readers_give_records_or_a_problem_error(tmp_path_factory, data):
    from ribbonopt.identify.records import read_records

    f = tmp_path_factory.mktemp("rec") / "r.csv"
    f.write_bytes(data)
    try:
        recs = read_records(f)
    except ProblemError as exc:
        assert "r.csv" in str(exc)
        return
    for r in recs:
        assert r.data.shape[0] == r.t_s.size >= 2 and np.all(np.isfinite(r.data)) and np.all(np.diff(r.t_s) > 0)


# ---- muscle data

MUSCLE = (ROOT / "ribbonopt" / "data" / "dmsp20_300_600kPa.csv").read_text()


@SETTINGS
@given(st.data())
def test_muscle_data_reader_gives_points_or_a_problem_error(data):
    from ribbonopt.actuator.data import parse_static_map_csv

    text = MUSCLE
    for _ in range(data.draw(st.integers(1, 6))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 8)))
        text = text[:i] + data.draw(st.text(max_size=6)) + text[j:]
    try:
        d = parse_static_map_csv(text, file="m.csv")
    except ProblemError as exc:
        assert str(exc).startswith("m.csv")
        return
    assert len(d) > 0 and np.all(np.isfinite(d.force_N)) and np.all(d.force_N >= 0)


# ---- tuning files


@pytest.fixture(scope="module")
def tuning(default_problem):
    from tuning_files import tuning_json

    from ribbonopt.control.loop.structure import ControllerParams

    params = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
    return json.loads(json.dumps(tuning_json(default_problem, params)))


@settings(max_examples=100, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(st.data())
def test_tuning_reader_gives_a_controller_or_a_problem_error(default_problem, tuning, data):
    """The reader and the content check; the re-verification (which builds plants) is
    exercised by test_fuzz and test_export_reverify."""
    from ribbonopt.control.controller import TunedController

    js = data.draw(mutated(tuning))
    try:
        tc = TunedController.from_json(js, "t.json")
        tc.check_problem(default_problem)
        choice = tc.choice(default_problem)
        tc.checked_design(default_problem)
    except ProblemError as exc:
        assert str(exc).startswith("t.json")
        return
    p = choice.params
    assert 0 < p.highpass_hz < p.lowpass_hz < 0.5 / p.sample_time_s and p.signs[0] in (-1.0, 1.0)
    assert math.isfinite(p.gains_Ns_per_m[0]) and p.gains_Ns_per_m[0] >= 0


# ---- the TOML writer of identified problems


@SETTINGS
@given(st.dictionaries(st.text(min_size=1, max_size=8), st.one_of(st.text(max_size=20), st.integers(-2**60, 2**60),
                                                                    st.floats(allow_nan=False, allow_infinity=False),
                                                                    st.booleans()), max_size=5))
def test_the_toml_writer_round_trips_any_text(d):
    """A description with control characters used to give a file the loader refused."""
    from ribbonopt.io.toml_write import dumps

    assert tomllib.loads(dumps({"description": "x", "section": d})) == {"description": "x", "section": d}
