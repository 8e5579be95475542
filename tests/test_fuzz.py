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

from conftest import DEFAULT_PROBLEM
from ribbonopt.cli.main import main

BASE = DEFAULT_PROBLEM.read_text()
ROOT = Path(__file__).resolve().parents[1]


def _run(argv, tmp_path, capsys, monkeypatch):
    """Run the CLI in ``tmp_path`` with results under tmp_path/results; (rc, stderr lines,
    stdout, files created anywhere in tmp_path)."""
    monkeypatch.chdir(tmp_path)
    before = {p for p in tmp_path.rglob("*")}
    rc = main([*argv])
    out, err = capsys.readouterr()
    created = sorted(p for p in tmp_path.rglob("*") if p not in before)
    return rc, [ln for ln in err.strip().splitlines() if ln], out, created


def _hidden(line: str) -> list[str]:
    """Characters of ``line`` that can hide or reorder text (controls, bidi and other format
    characters, line separators), found by category independently of the escaping code."""
    import unicodedata

    return [c for c in line if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp", "Cs")]


#: A stage announced to a non-terminal (cli/common.py): progress, not part of the refusal.
_PROGRESS_LINE = re.compile(r"^[a-z]+: stage \d+ of \d+: ")


def _assert_refused(rc, err, created, tmp_path, *, status=2, words=()):
    assert rc == status, err
    err = [e for e in err if not _PROGRESS_LINE.match(e)]
    assert len(err) == 1, err  # one line
    assert "Traceback" not in err[0]
    assert not _hidden(err[0]), repr(err[0])  # nothing echoed that could hide or reorder the line
    for w in words:
        assert w in err[0], (w, err[0])
    stray = [p for p in created if p.is_file()]
    assert not stray, stray  # a refused input writes nothing (not even a half file)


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
    "gain bound 1e300": (lambda: BASE + "\n[tuning]\ngain_bounds_Ns_per_m = [0.0, 1e300]\n", "gain_bounds_Ns_per_m"),
    "delay bound 1e308": (lambda: BASE + "\n[tuning]\ndelay_bounds_s = [0.0, 1e308]\n", "delay_bounds_s"),
    "lowpass bound 0": (lambda: BASE + "\n[tuning]\nlowpass_bounds_hz = [0.0, 30.0]\n", "lowpass_bounds_hz"),
    "max_pedestrians 1e9": (lambda: BASE + "\n[tuning]\nmax_pedestrians = 1000000000\n", "max_pedestrians"),
    "heldout 1e9": (lambda: BASE + "\n[tuning]\nheldout_scenarios = 1000000000\n", "heldout_scenarios"),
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


def _rename(section_line: str, value: str) -> str:
    old = section_line
    assert old in BASE
    key, _ = old.split(" = ", 1)
    return BASE.replace(old, f'{key} = "{value}"', 1)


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

def _hammer_csv(sep=",", dec=".", header="time [s],acc_midspan [g]", n=5000, fs=500.0):
    t = np.arange(n) / fs
    y = 0.01 * np.exp(-0.05 * t) * np.sin(2 * np.pi * 1.33 * t)
    rows = [f"{a:.6f}{sep}{b:.8f}".replace(".", dec) if dec != "." else f"{a:.6f}{sep}{b:.8f}" for a, b in zip(t, y)]
    return header.replace(",", sep) + "\n" + "\n".join(rows) + "\n"


GOOD = _hammer_csv()
GOOD_LINES = GOOD.splitlines()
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

    from ribbonopt.control.structure import ControllerParams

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

#: Every class of character that can reorder or hide text: a bidi override, embedding,
#: isolate and mark, the Arabic letter mark, zero-width space/joiner, word joiner, BOM,
#: a tag character, a line separator, a C1 control, and a Hangul filler (renders blank).
HIDING = {"RLO U+202E": "\u202e", "LRE U+202A": "\u202a", "PDF U+202C": "\u202c", "RLI U+2067": "\u2067",
          "PDI U+2069": "\u2069", "RLM U+200F": "\u200f", "LRM U+200E": "\u200e", "ALM U+061C": "\u061c",
          "ZWSP U+200B": "\u200b", "ZWJ U+200D": "\u200d", "WJ U+2060": "\u2060", "BOM U+FEFF": "\ufeff",
          "tag U+E0041": "\U000e0041", "LS U+2028": "\u2028", "CSI U+009B": "\u009b", "filler U+3164": "\u3164"}


@pytest.mark.parametrize("label", sorted(HIDING))
def test_a_hiding_character_in_a_channel_header_is_escaped(tmp_path, capsys, monkeypatch, label):
    """The issue's case: a header without a unit is echoed as the message's [key]."""
    c = HIDING[label]
    f = tmp_path / "rec.csv"
    f.write_text(GOOD.replace("acc_midspan [g]", f"acc{c}_mid{c}span"))
    rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv", "has no unit"))
    shown = f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"
    assert f"[acc{shown}_mid{shown}span]" in err[0].replace("\\x9b", "\\u009b")  # escaped, not dropped


@pytest.mark.parametrize("label", ["RLO U+202E", "RLI U+2067", "ZWSP U+200B", "LS U+2028"])
def test_a_hiding_character_in_a_problem_key_or_name_is_escaped(tmp_path, capsys, monkeypatch, label):
    c = HIDING[label]
    for text, key in ((f'"colour{c}" = 1\n' + BASE, "colour"),
                      (_rename('name = "acc_midspan"', f"acc{c}"), "sensors[0].name")):
        f = tmp_path / "p.toml"
        f.write_text(text)
        rc, err, _, created = _run(["model", str(f), "--results", "results"], tmp_path, capsys, monkeypatch)
        _assert_refused(rc, err, created, tmp_path, words=("p.toml", key))


def test_the_report_escapes_hiding_characters():
    from ribbonopt.report.html import esc

    assert esc("a\u202eb\nc<") == "a\\u202eb\nc&lt;"  # line breaks kept in a report, the override shown


# ---------------------------------------------------------------- non-physical magnitudes (issue 34)

@pytest.mark.parametrize("value", ["1e306", "-1.7e308", "1e7"])
def test_a_record_beyond_any_accelerometer_is_refused_without_warnings(tmp_path, capsys, monkeypatch, value):
    """Values near 1e306 overflowed the unit conversion, the spectra and the SVD: fourteen
    RuntimeWarnings, then exit 3. Refused where the record is cleaned, before any arithmetic."""
    import warnings

    f = tmp_path / "rec.csv"
    f.write_text("\n".join(GOOD_LINES[:700] + [f"1.398000,{value}"] + GOOD_LINES[701:]) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning on the way fails the test
        rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                    "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv", "[acc_midspan]", "sample 700", "1e+06 m/s²"))


# ---------------------------------------------------------------- special, huge and sparse files (issue 34)

def _special_files(tmp_path) -> dict:
    """Every kind of path that is not a regular file: each must be refused before a byte
    is read (a FIFO with no writer blocked the open for ever; /dev/zero was read until
    memory ran out)."""
    import socket

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    sock = tmp_path / "sock"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(sock))
    s.close()
    folder = tmp_path / "folder.csv"
    folder.mkdir()
    return {"FIFO": fifo, "/dev/zero": Path("/dev/zero"), "/dev/null": Path("/dev/null"),
            "/dev/urandom": Path("/dev/urandom"), "socket": sock, "folder": folder}


SPECIAL_KINDS = ["FIFO", "/dev/zero", "/dev/null", "/dev/urandom", "socket", "folder"]
SPECIAL_ROLES = {
    "problem": lambda f: ["model", str(f)],
    "record": lambda f: ["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures"],
    "tuning": lambda f: ["export", str(DEFAULT_PROBLEM), "--tuning", str(f), "--no-compile-check"],
    "controller": lambda f: ["simulate", str(DEFAULT_PROBLEM), "--load", "free", "--controller", str(f)],
    "muscle data": lambda f: ["actuator", "fit", str(f)],
    "study record": lambda f: ["study", str(DEFAULT_PROBLEM), "--decay", str(f)],
}


@pytest.fixture
def no_hang():
    """A read that blocks fails the test instead of hanging the suite (SIGALRM in 30 s)."""
    import signal

    def fire(signum, frame):
        raise TimeoutError("blocked reading a special file")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(30)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("role", sorted(SPECIAL_ROLES))
@pytest.mark.parametrize("kind", SPECIAL_KINDS)
def test_a_special_file_is_refused_before_it_is_read(tmp_path, capsys, monkeypatch, no_hang, role, kind):
    target = _special_files(tmp_path)[kind]
    rc, err, _, created = _run(SPECIAL_ROLES[role](target) + ["--results", "results"], tmp_path, capsys, monkeypatch)
    words = {"FIFO": "FIFO", "socket": "is a socket", "folder": "is a folder"}.get(kind, "character device")
    _assert_refused(rc, err, created, tmp_path, words=(str(target), words))


def _sparse(path: Path, head: bytes, size: int) -> Path:
    """``head``, then zeros to ``size`` bytes without writing them (a sparse file)."""
    path.write_bytes(head)
    os.truncate(path, size)
    return path


def test_a_2_gib_record_whose_first_rows_are_valid_is_refused_by_its_size(tmp_path, capsys, monkeypatch):
    """The issue's case took 64 s and 14.8 GB before it was refused; the size is read from
    the open file, so nothing of it is read (it is sparse here: no disk is used)."""
    from ribbonopt.io.read import MAX_RECORD_BYTES

    f = _sparse(tmp_path / "rec.csv", GOOD.encode(), 2 << 30)
    rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv", "2 GiB", f"{MAX_RECORD_BYTES >> 20} MiB"))


def test_valid_rows_then_zeros_are_refused_at_the_first_zero_byte(tmp_path, capsys, monkeypatch):
    """A preallocated or truncated logger file under the cap: valid rows, then NUL bytes."""
    f = _sparse(tmp_path / "rec.csv", GOOD.encode(), 64 << 20)
    rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv", f"NUL bytes from byte {len(GOOD.encode())}",
                                                       f"line {len(GOOD_LINES) + 1}"))


@pytest.mark.parametrize("role", ["problem", "tuning", "muscle data"])
def test_a_document_above_its_cap_is_refused_by_its_size(tmp_path, capsys, monkeypatch, role):
    from ribbonopt.io.read import MAX_DOCUMENT_BYTES

    f = _sparse(tmp_path / "doc.txt", BASE.encode(), MAX_DOCUMENT_BYTES + 1)
    rc, err, _, created = _run(SPECIAL_ROLES[role](f) + ["--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("doc.txt", f"above the {MAX_DOCUMENT_BYTES >> 20} MiB"))


def test_a_file_that_grows_while_it_is_read_stops_at_the_cap(tmp_path, monkeypatch):
    """fstat gave the size; the read goes on to the cap, not beyond (a log still written)."""
    from ribbonopt.errors import ProblemError
    from ribbonopt.io import read

    f = tmp_path / "log.csv"
    f.write_bytes(b"x" * 1000)
    real_fstat = os.fstat

    def stale(fd):  # the size of the file when it was smaller
        st = real_fstat(fd)
        return os.stat_result((st.st_mode, *tuple(st)[1:6], 10, *tuple(st)[7:]))

    monkeypatch.setattr(read.os, "fstat", stale)
    assert read.read_user_bytes(f, "record", max_bytes=1000) == b"x" * 1000
    with pytest.raises(ProblemError, match="grew above"):
        read.read_user_bytes(f, "record", max_bytes=999)


def test_a_sweep_is_checked_for_its_size_before_it_is_built():
    """At the limit the cases are built; one past it, the range or the product is refused
    naming the limit (a range of 10⁸ was built in memory first, exit 3)."""
    from ribbonopt.errors import ProblemError
    from ribbonopt.study.sweep import MAX_CASES, expand_cases, parse_override

    assert len(expand_cases([parse_override(f"bridge.plate_count=0:{MAX_CASES}")])) == MAX_CASES
    with pytest.raises(ProblemError, match=f"at most {MAX_CASES}"):
        parse_override(f"bridge.plate_count=0:{MAX_CASES + 1}")
    with pytest.raises(ProblemError, match=f"make {2 * (MAX_CASES // 2 + 1)} cases"):
        expand_cases([parse_override("bridge.plate_count=2,3"), parse_override(f"x=0:{MAX_CASES // 2 + 1}")])


def test_five_thousand_scenarios_load_and_a_repeated_name_among_them_is_found(tmp_path):
    """The duplicate-name check is one pass (it was list.count per name: 30 000 scenarios
    took 13.5 s); the last of 5000 repeating the first is still refused (the speed is
    measured, not timed here: docs/testing.md)."""
    from ribbonopt.errors import ProblemError
    from ribbonopt.problem.loader import load_problem

    many = "".join(f'\n[[scenarios]]\nname = "s{i}"\nmasses_kg = [75.0]\npositions_m = [{1 + i % 11}.0]\n'
                   for i in range(5000))
    f = tmp_path / "p.toml"
    f.write_text(BASE + many)
    assert len(load_problem(f).scenarios) == 5000 + BASE.count("[[scenarios]]")
    f.write_text(BASE + many + '\n[[scenarios]]\nname = "s0"\nmasses_kg = [75.0]\npositions_m = [2.0]\n')
    with pytest.raises(ProblemError, match="'s0' is used twice"):
        load_problem(f)


# ---------------------------------------------------------------- non-finite blocks (issue 34)

def _decay_record(tmp_path, name, gap=None, *, fs=500.0, duration_s=24.0):
    """A hammer test of the default bridge at midspan (40 dB), optionally with samples
    ``gap`` = (start, count) missing (NaN)."""
    from ribbonopt.labdata import Mess, add_mess, hammer_record, system_from_problem
    from ribbonopt.labdata.files import write_record
    from ribbonopt.problem.loader import load_problem

    s = system_from_problem(load_problem(DEFAULT_PROBLEM), (6.52,))
    a = hammer_record(s, fs=fs, duration_s=duration_s, impacts_s=(1.0,), force_N=500.0)
    y = add_mess(a.t_s, a.data, Mess(snr_db=40, seed=2))
    if gap is not None:
        y[gap[0]:gap[0] + gap[1]] = np.nan
    return write_record(tmp_path / name, a.t_s, y, s.channels, "csv-comma", unit="m/s^2"), s


def _mode1(out):
    js = json.loads(out)
    rec = js["records"][0]
    m = min(rec["analysis"]["modes"], key=lambda m: abs(m["frequency_hz"] - 1.334))
    assert abs(m["frequency_hz"] - 1.334) < 0.01, rec["analysis"]["modes"]
    return m, rec["cleaning"]


def test_a_block_of_missing_samples_splits_the_record_instead_of_damping_it(tmp_path, capsys, monkeypatch):
    """The issue's case: 108 NaN samples (0.9 % of the record) in the decay were interpolated,
    and ζ₁ came out 1.340 % against the clean record's 0.176 %. The block is longer than a
    tenth of the shortest period analysed (2.5 ms at 40 Hz), so the record is split and its
    longer piece analysed: the clean record's ζ₁ lies in that piece's 95 % interval."""
    clean, s = _decay_record(tmp_path, "clean.csv")
    gapped, _ = _decay_record(tmp_path, "gap.csv", gap=(6000, 108))
    runs = {}
    for f in (clean, gapped):
        rc, err, out, _ = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures", "--json",
                                "--results", f"results_{f.stem}"], tmp_path, capsys, monkeypatch)
        assert rc in (0, 1), err
        runs[f.stem] = _mode1(out)
    (m_clean, _), (m_gap, notes) = runs["clean"], runs["gap"]
    assert m_clean["zeta"] == pytest.approx(s.damping_ratios[0], rel=0.05)  # the clean record is right to begin with
    lo, hi = m_gap["zeta_ci95"]
    assert lo <= m_clean["zeta"] <= hi, (lo, m_clean["zeta"], hi)
    assert hi - lo < 0.5 * m_clean["zeta"]  # an interval that says something
    note = next(n for n in notes if n.startswith("missing samples"))
    assert "108 samples" in note and "split" in note and "0–11.998 s" in note
    assert not any("interpolated" in n and "NaN" in n for n in notes)


def test_a_short_block_of_missing_samples_is_still_interpolated_with_a_note(tmp_path, capsys, monkeypatch):
    """At 5 kHz a tenth of the 40 Hz period is 12 samples: a block of 12 is interpolated."""
    f, s = _decay_record(tmp_path, "rec.csv", gap=(30000, 12), fs=5000.0, duration_s=12.0)
    rc, err, out, _ = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures", "--json",
                            "--results", "results"], tmp_path, capsys, monkeypatch)
    assert rc in (0, 1), err
    m, notes = _mode1(out)
    assert any("12 NaN/Inf samples interpolated" in n for n in notes), notes
    assert not any(n.startswith("missing samples") for n in notes)
    lo, hi = m["zeta_ci95"]
    assert lo <= s.damping_ratios[0] <= hi


def test_the_longest_clean_piece():
    from ribbonopt.identify.gaps import longest_clean_piece

    miss = np.zeros((100, 2), bool)
    miss[10, 0] = True  # a single sample: interpolated
    miss[30:34, 1] = True  # 4 samples in one channel: a long gap with limit 3
    miss[50:60, 0] = True
    assert longest_clean_piece(miss, 3) == ((60, 100), [(30, 34), (50, 60)])
    assert longest_clean_piece(miss, 10) == ((0, 100), [])
    assert longest_clean_piece(np.zeros((5, 1), bool), 1) == ((0, 5), [])


def test_log_lines_escape_hiding_characters():
    """A warning that quotes a channel name or a path is escaped like an error line."""
    import logging

    from ribbonopt.cli.main import _EscapingFormatter

    rec = logging.LogRecord("ribbonopt.identify", logging.WARNING, __file__, 1, "channel %s: %s", ("a\u202eb", "x\u2066y"),
                            None)
    line = _EscapingFormatter("%(levelname)s %(name)s: %(message)s").format(rec)
    assert line == "WARNING ribbonopt.identify: channel a\\u202eb: x\\u2066y" and not _hidden(line)
