"""Bad and hostile input, as a new user (or an attacker) would give it, through the CLI
(issue 14): every case ends with its documented exit status and one line on stderr, no
traceback, nothing half-written, nothing outside the results folder, and no injected
text in any generated file.

Families: problem files, measurement records, muscle data, tuning files, command lines,
names that try C, Makefile and path injection, and concurrent runs into one folder
(interrupts are in test_interrupts.py). Each family is built from the shipped default
problem and from files written the way labs write them, then spoiled one way at a time.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import DEFAULT_PROBLEM, undeclared_text
from fuzz_common import BASE, GOOD, GOOD_LINES, ROOT
from fuzz_common import assert_refused as _assert_refused
from fuzz_common import hammer_csv as _hammer_csv
from fuzz_common import rename_in_base as _rename
from fuzz_common import run_cli as _run
from ribbonopt.cli.main import main

# ---------------------------------------------------------------- problem files

NUMERIC_KEYS = ["plate_count", "plate_length_m", "total_mass_kg", "thickness_m", "prestress_N",
                "bearing_stiffness_N_per_m", "gravity_m_per_s2", "height_m", "pretension_N",
                "operating_contraction_pct", "nominal_length_m", "max_pressure_bar", "supply_pressure_bar",
                "valve_conductance_m3_per_s_Pa", "valve_time_constant_s", "sample_time_s", "bandwidth_hz",
                "integral_time_s", "min_force_N", "deck_width_m", "sensor_noise_m_per_s2", "pedestrian_mass_kg"]
BAD_NUMBERS = {"huge": "1e300", "nan": "nan", "inf": "inf", "-inf": "-inf", "string": '"abc"', "bool": "true",
               "list": "[1, 2]", "negative": "-1", "table": "{ a = 1 }"}


def _set_key(text: str, key: str, value: str) -> str:
    new, n = re.subn(rf"^({re.escape(key)}\s*=\s*)[^#\n]+", lambda m: m.group(1) + value + " ", text, count=1,
                     flags=re.M)
    assert n == 1, f"fixture out of date: no {key} in the default problem"
    return new


PROBLEM_CASES = {f"{k}={label}": (lambda k=k, v=v: _set_key(BASE, k, v), k)
                 for k in NUMERIC_KEYS for label, v in BAD_NUMBERS.items()}
PROBLEM_CASES.update({
    "empty file": (lambda: "", "bridge"),
    "not TOML": (lambda: "this is [not toml", "TOML"),
    "binary": (lambda: "\x00\x01\x02PK\x03\x04", None),
    "no bridge": (lambda: BASE.replace("[bridge]", "[bridgex]"), None),
    "plate_count 10000": (lambda: _set_key(BASE, "plate_count", "10000"), "plate_count"),
    "plate_count 2**63-1": (lambda: _set_key(BASE, "plate_count", str(2**63 - 1)), "plate_count"),
    "plate_count 1": (lambda: _set_key(BASE, "plate_count", "1"), "plate_count"),
    "length and plate length": (lambda: BASE.replace("[bridge]\n", "[bridge]\nlength_m = 13.04\n"), "length_m"),
    "two mass keys": (lambda: BASE.replace("[bridge]\n", "[bridge]\nplate_masses_kg = [542.0, 542.0, 542.0, 542.0, "
                                           "542.0, 542.0, 542.0, 542.0]\n"), "plate_masses_kg"),
    "thickness 1e6": (lambda: _set_key(BASE, "thickness_m", "1e6"), "thickness_m"),
    "prestress 1e300": (lambda: _set_key(BASE, "prestress_N", "1e300"), "prestress_N"),
    "prestress 1e-3 on soft bearings": (lambda: _set_key(_set_key(BASE, "prestress_N", "1e-3"),
                                                         "bearing_stiffness_N_per_m", "1000"), "prestress_N"),
    "unknown top key": (lambda: "colour = 'red'\n" + BASE, "colour"),
    "unknown section": (lambda: BASE + "\n[extras]\na = 1\n", "extras"),
    "duplicate key": (lambda: BASE.replace("[bridge]\n", "[bridge]\nprestress_N = 1\n"), "TOML"),
    "scenario name twice": (lambda: BASE + '\n[[scenarios]]\nname = "one_pedestrian_midspan"\nmasses_kg = [75.0]\n'
                            'positions_m = [3.0]\n', "scenarios"),
    "scenario masses vs positions": (lambda: BASE.replace("masses_kg = [75.0]", "masses_kg = [75.0, 75.0]"),
                                     "positions_m"),
    "scenario off the deck": (lambda: BASE.replace("positions_m = [6.52]", "positions_m = [99.0]"), "positions_m"),
    "scenario mass 1e6": (lambda: BASE.replace("masses_kg = [75.0]", "masses_kg = [1e6]"), "masses_kg"),
    "damping 200 %": (lambda: BASE.replace("ratios_percent = [0.22,", "ratios_percent = [200.0,"), "ratios_percent"),
    "frequencies decreasing": (lambda: BASE.replace("[1.33, 2.54,", "[2.54, 1.33,"), "values_hz"),
    "gain bound 1e300": (lambda: undeclared_text() + "\n[tuning]\ngain_bounds_Ns_per_m = [0.0, 1e300]\n", "gain_bounds_Ns_per_m"),
    "delay bound 1e308": (lambda: undeclared_text() + "\n[tuning]\ndelay_bounds_s = [0.0, 1e308]\n", "delay_bounds_s"),
    "lowpass bound 0": (lambda: undeclared_text() + "\n[tuning]\nlowpass_bounds_hz = [0.0, 30.0]\n", "lowpass_bounds_hz"),
    "max_pedestrians 1e9": (lambda: undeclared_text() + "\n[tuning]\nmax_pedestrians = 1000000000\n", "max_pedestrians"),
    "heldout 1e9": (lambda: undeclared_text() + "\n[tuning]\nheldout_scenarios = 1000000000\n", "heldout_scenarios"),
    "controller delay 1e308": (lambda: BASE + "\n[controller]\ngain_Ns_per_m = 5000.0\ndelay_s = 1e308\n", "delay_s"),
    "controller lowpass 0": (lambda: BASE + "\n[controller]\ngain_Ns_per_m = 5000.0\ndelay_s = 0.1\nlowpass_hz = 0.0\n",
                             "lowpass_hz"),
    "controller highpass above lowpass": (lambda: BASE + "\n[controller]\ngain_Ns_per_m = 5000.0\ndelay_s = 0.1\n"
                                          "highpass_hz = 8.0\nlowpass_hz = 5.0\n", "lowpass_hz"),
    "controller sign 2": (lambda: BASE + "\n[controller]\ngain_Ns_per_m = 5000.0\ndelay_s = 0.1\nsign = 2\n", "sign"),
    "runtime stuck 1e12": (lambda: BASE + "\n[runtime]\nstuck_samples = 1000000000000\n", "stuck_samples"),
    "identification band reversed": (lambda: BASE.replace('[identification]\n', '[identification]\nband_hz = [40.0, 1.0]\n'),
                                     "band_hz"),
    "identification method": (lambda: BASE.replace('[identification]\n', '[identification]\nmethod = "magic"\n'),
                              "method"),
    "identification old key": (lambda: BASE.replace('[identification]\n', '[identification]\nmax_frequency_hz = 9.0\n'),
                               "max_frequency_hz"),
    "muscle family": (lambda: BASE.replace('family = "sarosi"', 'family = "mckibben"'), "family"),
    "braid angle 60": (lambda: BASE.replace("[muscle]\n", "[muscle]\nbraid_angle_deg = 60.0\n"), "braid_angle_deg"),
    "supply below max": (lambda: _set_key(BASE, "supply_pressure_bar", "5.0"), "supply_pressure_bar"),
    "description not a string": (lambda: BASE.replace('description = "TU', 'description = 5 #'), "description"),
})


@pytest.mark.parametrize("case", sorted(PROBLEM_CASES))
def test_bad_problem_file(tmp_path, capsys, monkeypatch, case):
    make, key = PROBLEM_CASES[case]
    f = tmp_path / "p.toml"
    f.write_text(make())
    rc, err, _, created = _run(["model", str(f), "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("p.toml",) + ((key,) if key else ()))


def test_missing_and_unreadable_problem_files(tmp_path, capsys, monkeypatch):
    for target in (tmp_path / "nothere.toml", tmp_path):
        rc, err, _, created = _run(["model", str(target), "--results", "results"], tmp_path, capsys, monkeypatch)
        _assert_refused(rc, err, created, tmp_path)


# ---------------------------------------------------------------- names

INJECTIONS = {
    "C comment": "acc */ + 1 /*",
    "newline include": "acc\\n#include <stdio.h>",
    "make shell": "x$(shell touch pwned)",
    "backtick": "a`touch pwned`",
    "path up": "../../etc",
    "absolute": "/tmp/x",
    "space": "a b",
    "empty": "",
    "NUL": "a\\u0000b",
    "escape": "a\\u001b[2Jb",
    "unicode": "Brücke",
    "leading dash": "-rf",
    "long": "a" * 100,
    "semicolon": "a;rm",
    "quote": 'a\\"b',
}



NAME_CASES = {}
for label, payload in INJECTIONS.items():
    NAME_CASES[f"sensor {label}"] = (_rename('name = "acc_midspan"', payload), "sensors[0].name")
    NAME_CASES[f"actuator {label}"] = (_rename('name = "midspan"', payload), "actuators[0].name")
    NAME_CASES[f"problem {label}"] = (_rename('name = "tub_setup_a"', payload), "name")
    NAME_CASES[f"scenario {label}"] = (_rename('name = "one_pedestrian_midspan"', payload), "scenarios[1].name")


@pytest.mark.parametrize("case", sorted(NAME_CASES))
def test_names_that_try_injection(tmp_path, capsys, monkeypatch, case):
    text, key = NAME_CASES[case]
    f = tmp_path / "p.toml"
    f.write_text(text)
    rc, err, _, created = _run(["export", str(f), "--passive", "--results", "results", "--no-compile-check"],
                               tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=(f"[{key}]",))
    assert not (tmp_path / "pwned").exists()


def test_a_clean_package_has_no_text_from_outside_its_names(tmp_path, capsys, monkeypatch):
    """The description is free text; it must not reach the generated C, Makefile or README."""
    f = tmp_path / "p.toml"
    f.write_text(BASE.replace('description = "TU', 'description = "*/ #include <x> $(shell touch pwned) TU'))
    rc, err, _, created = _run(["export", str(f), "--passive", "--results", "results", "--no-compile-check"],
                               tmp_path, capsys, monkeypatch)
    assert rc == 0, err
    pkg = tmp_path / "results" / "tub_setup_a" / "controller"
    for p in pkg.iterdir():
        text = p.read_text()
        assert "$(shell" not in text and "#include <x>" not in text and "*/ #include" not in text, p.name
    assert not (tmp_path / "pwned").exists()


# ---------------------------------------------------------------- records

LVM_HEAD = ("LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\nDecimal_Separator\t.\n"
            "Multiple_Headers\tNo\nX_Columns\tOne\nTime_Pref\tRelative\n***End_of_Header***\t\n\n")


def _lvm(delta="0.002", units="g", samples=5000, body=None):
    t = np.arange(samples) * 0.002
    y = 0.01 * np.exp(-0.05 * t) * np.sin(2 * np.pi * 1.33 * t)
    seg = (f"Channels\t1\t\nSamples\t{samples}\t\nDate\t2024/01/01\t\nTime\t00:00:00\t\nY_Unit_Label\t{units}\t\n"
           f"X_Dimension\tTime\t\nX0\t0\t\nDelta_X\t{delta}\t\n***End_of_Header***\t\t\nX_Value\tacc_midspan\tComment\n")
    body = body if body is not None else "".join(f"{a:.4f}\t{b:.6f}\n" for a, b in zip(t, y))
    return LVM_HEAD + seg + body


RECORD_CASES = {
    "empty": b"",
    "only header": (GOOD_LINES[0] + "\n").encode(),
    "one column": ("acc [g]\n" + "\n".join(ln.split(",")[1] for ln in GOOD_LINES[1:])).encode(),
    "no units": GOOD.replace("time [s],acc_midspan [g]", "time,acc").encode(),
    "unknown unit": GOOD.replace("[g]", "[furlong]").encode(),
    "time not increasing": ("\n".join(GOOD_LINES[:100] + GOOD_LINES[50:]) + "\n").encode(),
    "text in a cell": ("\n".join(GOOD_LINES[:500] + ["0.999,abc"] + GOOD_LINES[501:]) + "\n").encode(),
    "short row": ("\n".join(GOOD_LINES[:500] + ["0.998000"] + GOOD_LINES[501:]) + "\n").encode(),
    "too short a record": _hammer_csv(n=200).encode(),
    "binary garbage": bytes(range(256)) * 20,
    "zip file": b"PK\x03\x04" + b"\x00" * 400,
    "escape in header": GOOD.replace("acc_midspan", "\x1b[31macc\x1b[0m").replace("[g]", "[furlong]").encode(),
    "huge values": GOOD.replace(",0.0", ",1e300").encode(),
    "lvm Delta_X abc": _lvm(delta="abc").encode(),
    "lvm no unit": _lvm().replace("Y_Unit_Label\tg\t\n", "").encode(),
    "lvm unknown unit": _lvm(units="bananas").encode(),
    "lvm no data": _lvm(body="").encode(),
    "lvm header only": LVM_HEAD.encode(),
    "lvm text body": _lvm(body="a\tb\nc\td\n" * 100).encode(),
    "lvm decimal comma mixed": _lvm(body="0,000\t0.1\n0,002\t0,2\n" * 1000).encode(),
    "uff frf": ("    -1\n    58\nfrf\nNONE\nNONE\nNONE\nNONE\n    4         0    0         0 name          1   1 name"
                "          1   1\n" + "x\n" * 8 + "    -1\n").encode(),
    "uff truncated": b"    -1\n    58\nheader\n",
    "tab with text": ("time [s]\tacc [g]\n" + "a\tb\n" * 3000).encode(),
    "all zeros": ("time [s],acc_midspan [g]\n" + "".join(f"{i / 500:.6f},0\n" for i in range(5000))).encode(),
    "constant time": ("time [s],acc_midspan [g]\n" + "".join(f"0.0,{i}\n" for i in range(3000))).encode(),
    "two time columns": GOOD.replace("time [s],acc_midspan [g]", "time [s],time [s]").encode(),
    "duplicate channels": ("time [s],a [g],a [g]\n" + "".join(f"{i / 500:.6f},0.1,0.2\n" for i in range(5000))).encode(),
    "sample rate 1e9": ("time [s],acc_midspan [g]\n" + "".join(f"{i * 1e-9:.12f},{np.sin(i)}\n"
                                                               for i in range(3000))).encode(),
}


@pytest.mark.parametrize("case", sorted(RECORD_CASES))
def test_bad_record(tmp_path, capsys, monkeypatch, case):
    f = tmp_path / "rec.csv"
    f.write_bytes(RECORD_CASES[case])
    rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv",))


#: What a lab writes that is not wrong: each is read (the note says what was done) and
#: analysed; identify then exits 0, or 1 naming the modes the record does not hold.
ACCEPTED_RECORDS = {
    "one NaN sample": (("\n".join(GOOD_LINES[:500] + ["0.998000,nan"] + GOOD_LINES[501:]) + "\n").encode(),
                       "1 NaN/Inf samples interpolated"),
    "semicolon and decimal comma": (_hammer_csv(sep=";", dec=",").encode(), None),
    # a logger that wrote a row twice (the same stamp, the same sample): dropped and said (issue 33)
    "a row written twice": (("\n".join(GOOD_LINES[:100] + [GOOD_LINES[99]] + GOOD_LINES[100:]) + "\n").encode(),
                            "rows written twice"),
    "UTF-16 with BOM (Excel Unicode text)": (GOOD.encode("utf-16"), None),
    "CRLF and BOM": (("\ufeff" + GOOD.replace("\n", "\r\n")).encode(), None),
    "lvm Delta_X 0 (the X column rules)": (_lvm(delta="0").encode(), "not a positive step"),
    "lvm Delta_X negative": (_lvm(delta="-0.002").encode(), "not a positive step"),
    "lvm Delta_X 5 % off the X column": (_lvm(delta="0.0021").encode(), "off the step of the time column"),
}


@pytest.mark.parametrize("case", sorted(ACCEPTED_RECORDS))
def test_messy_but_valid_record(tmp_path, capsys, monkeypatch, case):
    data, note = ACCEPTED_RECORDS[case]
    f = tmp_path / "rec.csv"
    f.write_bytes(data)
    rc, err, out, _ = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures", "--json",
                            "--results", "results"], tmp_path, capsys, monkeypatch)
    assert rc in (0, 1), err
    js = json.loads(out)
    rec = js["records"][0]
    assert rec["channels"] == ["acc_midspan"] and rec["duration_s"] == pytest.approx(10.0, abs=0.01)
    if note:
        assert any(note in n for n in rec["cleaning"]), rec["cleaning"]
    f1 = [m["frequency_hz"] for m in rec["analysis"]["modes"]]
    assert any(abs(f - 1.33) < 0.01 for f in f1), f1  # the one mode in the record is found


def test_record_paths_that_are_not_records(tmp_path, capsys, monkeypatch):
    for target in (tmp_path / "missing.csv", tmp_path, Path("/dev/null")):
        rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(target), "--no-figures",
                                    "--results", "results"], tmp_path, capsys, monkeypatch)
        _assert_refused(rc, err, created, tmp_path)


def test_an_unreadable_record(tmp_path, capsys, monkeypatch):
    """Root reads anything, so the permission error is planted where the file is read."""
    f = tmp_path / "rec.csv"
    f.write_text(GOOD)

    real_open = os.open

    def denied(path, *args, **kw):
        if str(path) == str(f):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kw)

    monkeypatch.setattr(os, "open", denied)
    rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("permission denied",))


# ---------------------------------------------------------------- muscle data

MUSCLE = (ROOT / "ribbonopt" / "data" / "dmsp20_300_600kPa.csv").read_text()
M_LINES = MUSCLE.splitlines()
M_HEAD = [ln for ln in M_LINES if ln.startswith("pressure")][0]
M_DATA = [ln for ln in M_LINES if ln[:1].isdigit()]


def _muscle(rows, head=M_HEAD, comment="# nominal_length_m = 0.300"):
    return comment + "\n" + head + "\n" + "\n".join(rows) + "\n"


def _col(i, value):
    return [",".join(value if j == i else c for j, c in enumerate(r.split(","))) for r in M_DATA]


MUSCLE_CASES = {
    "empty": "",
    "header only": _muscle([]),
    "one point": _muscle(M_DATA[:1]),
    "two points": _muscle(M_DATA[:2]),
    "zero forces": _muscle(_col(2, "0")),
    "forces 1e303": _muscle(_col(2, "1e303")),
    "negative force": _muscle(_col(2, "-5")),
    "force text": _muscle(_col(2, "abc")),
    "force nan": _muscle(_col(2, "nan")),
    "force inf": _muscle(_col(2, "inf")),
    "pressure 1e6 kPa": _muscle(_col(0, "1e6")),
    "pressure negative": _muscle(_col(0, "-100")),
    "length beyond": _muscle(_col(1, "5.0")),
    "no nominal length": _muscle(M_DATA, comment="# no length"),
    "nominal length dot": _muscle(M_DATA, comment="# nominal_length_m = ."),
    "nominal length zero": _muscle(M_DATA, comment="# nominal_length_m = 0"),
    "nominal length inf": _muscle(M_DATA, comment="# nominal_length_m = inf"),
    "nominal length text": _muscle(M_DATA, comment="# nominal_length_m = thirty"),
    "no pressure column": _muscle(M_DATA, head="p,length_m,force_N"),
    "no force column": _muscle(M_DATA, head="pressure_kPa,length_m,F"),
    "no contraction column": _muscle(M_DATA, head="pressure_kPa,l,force_N"),
    "short row": _muscle(M_DATA[:3] + ["600,0.29"] + M_DATA[3:]),
    "duplicate point": _muscle(M_DATA + M_DATA[:1]),
    "rising force": _muscle([",".join(r.split(",")[:2] + [str(100 + 10 * i)]) for i, r in enumerate(M_DATA)]),
    "binary": "\x00\x01\x02\x03" * 50,
    "escape in header": _muscle(M_DATA, head="pressure_kPa,length_m,\x1b[2Jforce"),
}


@pytest.mark.parametrize("case", sorted(MUSCLE_CASES))
def test_bad_muscle_data(tmp_path, capsys, monkeypatch, case):
    f = tmp_path / "m.csv"
    f.write_text(MUSCLE_CASES[case])
    rc, err, _, created = _run(["actuator", "fit", str(f), "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("m.csv",))


# ---------------------------------------------------------------- tuning files

@pytest.fixture(scope="module")
def good_tuning(default_problem):
    from tuning_files import tuning_json

    from ribbonopt.control.loop.structure import ControllerParams

    params = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
    return tuning_json(default_problem, params)


def _del(key):
    return lambda js: {k: v for k, v in js.items() if k != key}


def _put(path, value):
    def f(js):
        js = json.loads(json.dumps(js))
        d = js
        *head, last = path.split(".")
        for k in head:
            d = d[k]
        d[last] = value(d[last]) if callable(value) else value
        return js
    return f


TUNING_CASES = {f"missing {k}": (_del(k), k) for k in
                ("gain_Ns_per_m", "sign", "delay_s", "filter", "sample_time_s", "problem_sha256", "actuator", "sensor",
                 "worst_scenario", "worst_case_zeta1", "force_loop_model")}
for key in ("gain_Ns_per_m", "delay_s", "sign", "filter.lowpass_hz", "filter.highpass_hz", "filter.reference_hz",
            "worst_case_zeta1", "force_loop_model.b_s"):
    for label, bad in (("true", True), ("string", "1"), ("null", None), ("list", [1.0]), ("nan", float("nan")),
                       ("inf", float("inf"))):
        TUNING_CASES[f"{key} {label}"] = (_put(key, bad), key.split(".")[-1] if "." not in key else key.split(".")[0])
TUNING_CASES.update({
    "gain 1e300": (_put("gain_Ns_per_m", 1e300), "gain_Ns_per_m"),
    "gain negative": (_put("gain_Ns_per_m", -1.0), "gain_Ns_per_m"),
    "gain doubled": (_put("gain_Ns_per_m", lambda v: 2 * v), "re-verification"),
    "sign flipped": (_put("sign", lambda v: -v), "unstable"),
    "sign 0": (_put("sign", 0), "sign"),
    "delay 1e308": (_put("delay_s", 1e308), "delay_s"),
    "delay out of bounds": (_put("delay_s", 0.9), "delay_s"),
    "lowpass 0": (_put("filter.lowpass_hz", 0.0), "filter"),
    "lowpass above Nyquist": (_put("filter.lowpass_hz", 900.0), "filter"),
    "highpass above lowpass": (_put("filter.highpass_hz", 5.0), "filter"),
    "reference 0": (_put("filter.reference_hz", 0.0), "reference_hz"),
    "reference negated": (_put("filter.reference_hz", lambda v: -v), "reference_hz"),
    "variant unknown": (_put("filter.variant", "jerk"), "variant"),
    "sample time": (_put("sample_time_s", 2e-3), "sample_time_s"),
    "problem hash": (_put("problem_sha256", "0" * 64), "problem_sha256"),
    "actuator unknown": (_put("actuator", "nowhere"), "actuator"),
    "sensor unknown": (_put("sensor", "acc */ + 1 /*"), "sensor"),
    "loop string": (lambda js: {**js, "loop": "modal"}, "loop"),
    "loop modal without weights": (lambda js: {**js, "loop": {"kind": "modal"}}, "loop"),
    "loop kind unknown": (lambda js: {**js, "loop": {"kind": "star"}}, "loop"),
    "worst scenario off deck": (_put("worst_scenario.positions_m", [99.0]), "worst_scenario"),
    "worst scenario lengths": (_put("worst_scenario.masses_kg", [75.0, 75.0]), "worst_scenario"),
    "worst scenario mass huge": (_put("worst_scenario.masses_kg", [1e9]), "worst_scenario"),
    "worst record pasted": (_put("worst_case_zeta1", lambda v: 1.2 * v), "worst_case_zeta1"),
    "empty record changed": (_put("zeta_per_scenario", lambda v: [[1.1 * v[0][0]] + v[0][1:]] + v[1:]),
                             "zeta_per_scenario"),
    "design scenarios not a list": (lambda js: {**js, "design_scenarios": "all"}, "design_scenarios"),
    "design scenarios empty": (lambda js: {**js, "design_scenarios": []}, "design_scenarios"),
    "design scenarios rows": (lambda js: {**js, "design_scenarios": [{"masses_kg": [], "positions_m": []}] * 3},
                              "zeta_per_scenario"),
    "force-loop delay 5 s": (_put("force_loop_model.delay_s", 5.0), "force_loop_model"),
    "force-loop b negative": (_put("force_loop_model.b_s", -0.01), "force_loop_model"),
})
TUNING_TEXT_CASES = {"not JSON": "{gain: 1}", "empty": "", "array": "[1, 2, 3]", "string": '"tuning"',
                     "NaN literal": '{"gain_Ns_per_m": NaN}', "deep nesting": "[" * 100000 + "]" * 100000,
                     "binary": "\x00\xff\xfe"}


def _export(tmp_path, capsys, monkeypatch, text):
    f = tmp_path / "t.json"
    f.write_text(text)
    return _run(["export", str(DEFAULT_PROBLEM), "--tuning", str(f), "--results", "results", "--no-compile-check"],
                tmp_path, capsys, monkeypatch)


@pytest.mark.parametrize("case", sorted(TUNING_CASES))
def test_tampered_tuning(tmp_path, capsys, monkeypatch, good_tuning, case):
    change, words = TUNING_CASES[case]
    rc, err, _, created = _export(tmp_path, capsys, monkeypatch, json.dumps(change(good_tuning)))
    _assert_refused(rc, err, created, tmp_path, words=("t.json", words))


@pytest.mark.parametrize("case", sorted(TUNING_TEXT_CASES))
def test_tuning_that_is_not_a_tuning(tmp_path, capsys, monkeypatch, case):
    rc, err, _, created = _export(tmp_path, capsys, monkeypatch, TUNING_TEXT_CASES[case])
    _assert_refused(rc, err, created, tmp_path, words=("t.json",))


def test_the_untouched_tuning_exports(tmp_path, capsys, monkeypatch, good_tuning):
    rc, err, _, created = _export(tmp_path, capsys, monkeypatch, json.dumps(good_tuning))
    assert rc == 0, err
    assert (tmp_path / "results" / "tub_setup_a" / "controller" / "manifest.json").is_file()
    assert not [p for p in created if p.name.endswith(".tmp") or ".new." in p.name or ".old." in p.name]


# ---------------------------------------------------------------- command lines

P = str(DEFAULT_PROBLEM)
CLI_CASES = {
    "no command": [],
    "unknown command": ["fly"],
    "unknown option": ["model", P, "--colour"],
    "model no problem": ["model"],
    "scenario unknown": ["model", P, "--scenario", "nobody"],
    "results empty": ["model", P, "--results", ""],
    "results is a file": ["model", P, "--results", P],
    "synth seed -1": ["actuator", "synth", "--seed", "-1", "--out", "s.csv"],
    "synth seed text": ["actuator", "synth", "--seed", "one", "--out", "s.csv"],
    "synth noise inf": ["actuator", "synth", "--noise-N", "inf", "--out", "s.csv"],
    "synth noise negative": ["actuator", "synth", "--noise-N", "-1", "--out", "s.csv"],
    "synth out is a folder": ["actuator", "synth", "--out", "."],
    "synth out unwritable": ["actuator", "synth", "--out", "/proc/nope/s.csv"],
    "fit nominal inf": ["actuator", "fit", str(ROOT / "ribbonopt" / "data" / "dmsp20_300_600kPa.csv"),
                        "--nominal-length-m", "inf"],
    "fit nominal 0": ["actuator", "fit", str(ROOT / "ribbonopt" / "data" / "dmsp20_300_600kPa.csv"),
                      "--nominal-length-m", "0"],
    "fit model unknown": ["actuator", "fit", "x.csv", "--model", "spline"],
    "identify band junk": ["identify", P, "--band", "low:high"],
    "identify band reversed": ["identify", P, "--band", "40:1"],
    "identify band one number": ["identify", P, "--band", "5"],
    "identify method": ["identify", P, "--method", "guess"],
    "identify snr inf": ["identify", P, "--synthetic-decay", "o.csv", "--snr", "inf"],
    "identify seed -1": ["identify", P, "--synthetic-decay", "o.csv", "--seed", "-1"],
    "simulate load unknown": ["simulate", P, "--load", "dance"],
    "simulate duration 0": ["simulate", P, "--load", "free", "--duration", "0"],
    "simulate duration inf": ["simulate", P, "--load", "free", "--duration", "inf"],
    "simulate duration 1e-4 (under a sample)": ["simulate", P, "--load", "free", "--duration", "1e-4"],
    "simulate duration 0.5 (under the 1 s rms)": ["simulate", P, "--load", "free", "--duration", "0.5"],
    "sweep simulate duration 1e-4": ["sweep", P, "--over", "bridge.prestress_N=3e5", "--stage", "simulate",
                                     "--controller", "t.json", "--duration", "1e-4"],
    "simulate duration nan": ["simulate", P, "--load", "free", "--duration", "nan"],
    "simulate position off deck": ["simulate", P, "--load", "jump", "--position", "1e9"],
    "simulate amplitude huge": ["simulate", P, "--load", "free", "--amplitude", "1e300"],
    "simulate class": ["simulate", P, "--load", "crowd", "--class", "TC0"],
    "simulate controller missing": ["simulate", P, "--load", "free", "--controller", "missing.json"],
    "export tuning missing": ["export", P, "--tuning", "missing.json"],
    "export out is a file": ["export", P, "--passive", "--out", P, "--no-compile-check"],
    "export check nothing": ["export", P, "--passive", "--check", "--out", "nothing_here"],
    "sweep name up": ["sweep", P, "--over", "bridge.prestress_N=3e5", "--name", "../../x"],
    "sweep name absolute": ["sweep", P, "--over", "bridge.prestress_N=3e5", "--name", "/tmp/x"],
    "sweep name newline": ["sweep", P, "--over", "bridge.prestress_N=3e5", "--name", "a\nb"],
    "sweep over junk": ["sweep", P, "--over", "nonsense"],
    "sweep workers 0": ["sweep", P, "--over", "bridge.prestress_N=3e5", "--workers", "0"],
    "sweep empty range": ["sweep", P, "--over", "bridge.plate_count=5:5"],
    "sweep range of 10^8": ["sweep", P, "--over", "bridge.prestress_N=1:100000000"],
    "sweep range of 10^23": ["sweep", P, "--over", "bridge.prestress_N=-99999999999999999999999:99999999999999999999999"],
    "sweep product of 4e5": ["sweep", P, "--over", "bridge.plate_count=2:400", "--over", "bridge.prestress_N=1:1000"],
    "tune no such file": ["tune", "nothere.toml"],
}


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_bad_command_line(tmp_path, capsys, monkeypatch, case):
    argv = CLI_CASES[case]
    monkeypatch.chdir(tmp_path)
    before = set(tmp_path.rglob("*"))
    outside = Path("/tmp/x").exists()
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own refusals
        rc = exc.code
    _, err = capsys.readouterr()
    created = sorted(p for p in tmp_path.rglob("*") if p not in before)
    _assert_refused(rc, [ln for ln in err.strip().splitlines() if ln], created, tmp_path)
    assert Path("/tmp/x").exists() == outside  # nothing written outside (an absolute --name)


def test_tune_without_sensors_is_bad_input(tmp_path, capsys, monkeypatch):
    f = tmp_path / "p.toml"
    f.write_text(BASE.replace('[[sensors]]\nname = "acc_midspan"\nposition_m = 6.52\nkind = "acceleration"\n', ""))
    rc, err, _, created = _run(["tune", str(f), "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("sensor",))


# ---------------------------------------------------------------- concurrent runs

def test_two_runs_into_one_folder_leave_complete_files(tmp_path):
    """Two model runs write the same results at once: each file is one run's, whole."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "ribbonopt.cli.main", "model", str(DEFAULT_PROBLEM), "--results", str(tmp_path)]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env) for _ in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err.decode()[-2000:]
    out = tmp_path / "tub_setup_a"
    model = json.loads((out / "model.json").read_text())
    assert model["frequencies_hz"][0] == pytest.approx(1.33, abs=0.05)
    assert (out / "mode_shapes.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith(".tmp")]


def test_control_characters_in_the_description_survive_identification(tmp_path, capsys, monkeypatch):
    """The identified problem file used to copy them raw (TOML forbids that), so 'model'
    then refused the file identify had written."""
    from ribbonopt.problem.loader import load_problem

    f = tmp_path / "p.toml"
    f.write_text(BASE.replace('description = "TU', 'description = "\\u001b[2J\\u0007 TU'))
    # no record: a ten-second single-channel record matches no three modes of the model,
    # and then no identified problem is written at all
    rc, err, _, _ = _run(["identify", str(f), "--no-figures", "--results", "results"],
                         tmp_path, capsys, monkeypatch)
    assert rc == 0, err
    ident = load_problem(tmp_path / "results" / "tub_setup_a" / "identification" / "tub_setup_a_identified.toml")
    assert ident.description.startswith("\x1b[2J\x07 TU")  # kept exactly, escaped in the file


# ---------------------------------------------------------------- Unicode controls (issue 34)
