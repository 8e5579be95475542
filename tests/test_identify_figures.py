"""``identify`` as a user runs it, with its figures (the default), on every kind of record:
a hammer test, a release, an ambient record and a forced (roller-like) record (issue 34).

The rest of the suite runs ``identify`` with ``--no-figures`` for speed, which is how an
ambient record's report could crash unseen (it quoted the release time of a record that
has none). Each record is short and has two channels, so the four runs stay fast.
"""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest

from ribbonopt.cli.main import main
from ribbonopt.labdata import Mess, add_mess, ambient_record, hammer_record, system_from_problem
from ribbonopt.labdata.files import write_record

POSITIONS_M = (3.26, 6.52)
PNG = b"\x89PNG\r\n\x1a\n"


def _hammer(problem):
    a = hammer_record(system_from_problem(problem, POSITIONS_M), fs=200.0, duration_s=12.0, impacts_s=(1.0,),
                      force_N=500.0)
    return a.t_s, a.data, a.channels


def _forced(problem):
    """A roller: an impulse every 0.37 s for the whole record, so it never rings freely."""
    a = hammer_record(system_from_problem(problem, POSITIONS_M), fs=200.0, duration_s=20.0,
                      impacts_s=tuple(np.arange(0.5, 19.5, 0.37)), force_N=200.0)
    return a.t_s, a.data, a.channels


def _release(problem):
    """The model's modes released from a small deflection at t = 0: each mode's free decay
    e^(-ζωt) cos(ω_d t) (60 s, since a release is told from a hammer test by its decay over
    the record)."""
    s = system_from_problem(problem, POSITIONS_M)
    t = np.arange(int(60.0 * 200.0)) / 200.0
    w = 2 * np.pi * np.asarray(s.frequencies_hz)
    z = np.asarray(s.damping_ratios)
    amp_m = 1e-3 / (1 + np.arange(s.n_modes))  # deflection per mode, the higher modes less
    q = -(w**2 * amp_m) * np.exp(-np.outer(t, z * w)) * np.cos(np.outer(t, w * np.sqrt(1 - z**2)))
    return t, q @ s.shapes.T / np.abs(s.shapes).max(), s.channels


def _ambient(problem, positions_m=POSITIONS_M):
    a = ambient_record(system_from_problem(problem, positions_m), fs=50.0, duration_s=120.0, seed=1)
    return a.t_s, a.data, a.channels


RECORDS = {"hammer": (_hammer, "hammer"), "release": (_release, "release"), "ambient": (_ambient, "ambient"),
           "ambient_one_channel": (lambda p: _ambient(p, (6.52,)), "ambient"),  # the real record was one
           "forced": (_forced, None)}  # what a forced record is taken for is the classifier's business


# the release (a 60 s record, the costliest of the five: 7.6 CPU s) runs in the slow set;
# the default run has a release with every figure in test_identify.py
# (test_identify_cli_writes_report_and_updated_problem, six or more images in the report)
@pytest.mark.parametrize("kind", [pytest.param(k, marks=pytest.mark.slow) if k == "release" else k
                                  for k in sorted(RECORDS)])
def test_identify_with_figures_writes_the_report_and_every_figure(default_problem, tmp_path, capsys, kind):
    make, expected_kind = RECORDS[kind]
    t, y, channels = make(default_problem)
    y = add_mess(t, y, Mess(snr_db=30, seed=1))
    f = write_record(tmp_path / f"{kind}.csv", t, y, channels, "csv-comma", unit="m/s^2")
    rc = main(["identify", str(default_problem.source_file), "--record", str(f), "--results", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc in (0, 1), err
    assert "internal error" not in err and "Traceback" not in err, err
    out = tmp_path / "out" / default_problem.name / "identification"
    js = json.loads((out / "identification.json").read_text())
    an = js["records"][0]["analysis"]
    if expected_kind is not None:
        assert an["kind"] == expected_kind
    html = (out / "report.html").read_text()
    assert f"{kind}.csv" in html
    pngs = sorted(out.glob("*.png"))
    names = {p.name for p in pngs}
    assert {"record1_spectrum.png", "record1_stabilisation.png"} <= names
    if an["method"] == "decay" and any(m.get("method") == "decay" for m in an["modes"]):
        assert "record1_decays.png" in names
    for p in pngs:
        assert p.read_bytes()[:8] == PNG, p.name
    embedded = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    # the report shows exactly the figures written beside it, drawn once: the same bytes
    assert sorted(base64.b64decode(e) for e in embedded) == sorted(p.read_bytes() for p in pngs)
