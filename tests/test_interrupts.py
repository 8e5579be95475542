"""Ctrl-C is honoured inside IPOPT and ends a tune with exit 130, writing nothing (issue 14, part 4)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ribbonopt import interrupt

ROOT = Path(__file__).resolve().parents[1]


def test_an_interrupt_inside_ipopt_ends_the_tune(default_problem, monkeypatch):
    """The flag is raised from inside IPOPT's constraint evaluation (as the signal handler
    does); the tune must end with KeyboardInterrupt after at most a few more evaluations,
    not carry on to a result."""
    from ribbonopt.actuator.pneumatics import LoopModel
    from ribbonopt.control.tuner import nlp
    from ribbonopt.control.tuner.tuning import tune

    calls = {"n": 0, "after": 0}
    real = nlp._Constraints.compute

    def counting(self, x):
        calls["n"] += 1
        if interrupt.requested.is_set():
            calls["after"] += 1
        if calls["n"] == 6:  # inside the first IPOPT solve
            interrupt.request()
        return real(self, x)

    monkeypatch.setattr(nlp._Constraints, "compute", counting)
    interrupt.clear()
    try:
        with pytest.raises(KeyboardInterrupt):
            tune(default_problem, LoopModel(0.008, 0.008, 2.4e-5, 0.002), compare_nominal=False, certify=False)
    finally:
        interrupt.clear()
    assert calls["after"] <= 2, calls


@pytest.mark.slow
def test_ctrl_c_during_tune_exits_130_and_writes_no_tuning(tmp_path):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "ribbonopt.cli.main", "tune", str(ROOT / "problems" / "tub_setup_a.toml"),
                          "--results", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    time.sleep(6.0)  # past the imports and the model, inside the scan or IPOPT
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert time.perf_counter() - t0 < 2.0
    assert p.returncode == 130, err.decode()[-2000:]
    assert not list(tmp_path.rglob("tuning.json"))


@pytest.mark.slow
def test_ctrl_c_on_a_sweep_cancels_the_rest_and_keeps_the_finished_rows(tmp_path):
    """Ctrl-C at the terminal reaches the whole process group: the workers leave it to the
    parent, which cancels the pending cases, writes the finished rows and exits 130."""
    import csv
    import json

    env = dict(os.environ, PYTHONUNBUFFERED="1")
    values = ",".join(str(3.0e5 + 10.0 * i) for i in range(4000))  # inside the declared 300–432 kN; minutes of work
    p = subprocess.Popen([sys.executable, "-m", "ribbonopt.cli.main", "sweep", str(ROOT / "problems" / "tub_setup_a.toml"),
                          "--over", f"bridge.prestress_N={values}", "--stage", "model", "--workers", "1",
                          "--name", "s", "--results", str(tmp_path)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True)
    folder = tmp_path / "tub_setup_a" / "sweep" / "s"
    time.sleep(15.0)  # past the imports of parent and worker: some cases are done, most are not
    t0 = time.perf_counter()
    os.killpg(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=60)
    waited = time.perf_counter() - t0
    assert p.returncode == 130, err.decode()[-2000:]
    assert waited < 5.0  # not after the remaining cases
    summary = json.loads((folder / "sweep.json").read_text())
    rows = list(csv.reader((folder / "table.csv").open()))[1:]
    assert summary["interrupted"] and summary["total"] == 4000
    assert 0 < summary["finished"] < 4000 and len(rows) == summary["finished"]
    assert all(r["ok"] for r in summary["rows"])  # the finished ones are complete, not marked failed
    assert "cancelled" in err.decode() and len(err.decode().strip().splitlines()) == 1
