"""End to end: ribbonopt study, its cache, interruption, and sweeps (process pool and Dask)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ribbonopt.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def _study(problem, results, capsys=None):
    rc = main(["study", str(problem), "--results", str(results), "--json"])
    out = capsys.readouterr().out if capsys else ""
    return rc, (json.loads(out) if out else None)


@pytest.fixture(scope="module")
def study_a(tmp_path_factory):
    base = tmp_path_factory.mktemp("study")
    prob = base / "tub_setup_a.toml"
    shutil.copy(ROOT / "problems" / "tub_setup_a.toml", prob)
    rc = main(["study", str(prob), "--results", str(base / "results")])
    assert rc == 1  # walking and running stay above HiVoSS CL2's 1 m/s² (test below)
    return prob, base / "results", base / "results" / "tub_setup_a"


def _design(folder: Path) -> Path:
    """The study's design folder beside its own (results/<name>_study/: it identified the bridge)."""
    return folder.parent / f"{folder.name}_study"


@pytest.mark.slow  # a whole study (about four minutes on two cores)
def test_study_produces_report_and_c_code_that_passes_its_twin(study_a, tmp_path):
    from report_check import check_report, section_headings

    prob, results, folder = study_a
    html = (folder / "report.html").read_text()
    assert section_headings(html) == ["Verdict: is the bridge comfortable?", "The bridge and its model",
                                      "Identification", "The actuator", "The tuned controller and its certificates",
                                      "Simulation and comfort", "Generated code"]
    assert html.count("data:image/png;base64,") >= 8
    assert check_report(html, folder) == []
    check = json.loads((_design(folder) / "host_check.json").read_text())
    assert check["max_spool_difference"] == 0.0 and check["twin_steps"] >= 20000
    pkg = tmp_path / "pkg"
    shutil.copytree(_design(folder) / "controller", pkg)
    r = subprocess.run(["make", "-C", str(pkg), "all", "float"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = json.loads((folder / "study" / "summary.json").read_text())
    assert set(summary["stages"]) == {"model", "identify", "actuator", "tune", "simulate", "export", "report"}
    sim = summary["summary"]["simulate"]["cases"]
    # the shipped design bears its declared box (0.89 % worst-case ζ1, docs/control.md): it
    # takes the resonant walker down, by less than the model-alone design did
    assert sim["walk"]["peak_controlled"] < 0.9 * sim["walk"]["peak_uncontrolled"]


@pytest.mark.slow  # a whole study (about four minutes on two cores)
def test_second_run_recomputes_nothing_and_a_change_only_downstream(study_a, capsys):
    prob, results, folder = study_a
    rc, js = _study(prob, results, capsys)
    assert rc == 1 and all(v["status"] == "cached" for v in js["stages"].values())
    text = prob.read_text().replace("sensor_noise_m_per_s2 = 0.002", "sensor_noise_m_per_s2 = 0.003")
    assert text != prob.read_text()
    prob.write_text(text)
    rc, js = _study(prob, results, capsys)
    status = {k: v["status"] for k, v in js["stages"].items()}
    assert status == {"model": "cached", "identify": "cached", "actuator": "cached", "tune": "cached",
                      "simulate": "computed", "export": "cached", "report": "computed"}


@pytest.mark.slow  # a whole study (about four minutes on two cores)
def test_the_study_exits_1_because_walking_is_above_1_m_per_s2_with_every_file_written(study_a, capsys):
    """The numbers docs/study.md quotes, at its two decimals."""
    prob, results, folder = study_a
    rc, js = _study(prob, results, capsys)
    assert rc == 1 and list(js)[0] == "verdict"
    v = js["verdict"]
    assert v["design_code"] == "bachmann_ammann" and v["goal"]["name"] == "HiVoSS CL2"
    assert v["goal"]["limit_m_per_s2"] == 1.0 and v["passes"] is False
    cases = {c["case"]: c for c in v["cases"]}
    assert list(cases) == ["free", "walk", "run", "jump", "crowd_TC3"]  # every kind Bachmann & Ammann defines
    assert list(v["failures"]) == ["walk", "run", "jump", "crowd_TC3"]
    walk, run, jump = cases["walk"], cases["run"], cases["jump"]
    assert walk["peak_uncontrolled_m_per_s2"] == pytest.approx(4.46, abs=0.01)
    assert walk["peak_controlled_m_per_s2"] == pytest.approx(3.89, abs=0.01)
    assert (walk["class_uncontrolled"], walk["class_controlled"]) == ("CL4", "CL4")
    assert run["peak_uncontrolled_m_per_s2"] == pytest.approx(3.02, abs=0.01)
    assert run["peak_controlled_m_per_s2"] == pytest.approx(3.03, abs=0.01)
    a = jump["actuator"]
    assert a["force_max_N"] == pytest.approx(2131, abs=10) and a["force_limit_N"] == pytest.approx(934, abs=1)
    assert a["pressure_max_bar"] == pytest.approx(6.22, abs=0.01) and not a["within_stroke"]
    assert a["contraction_range_pct"][1] == pytest.approx(29.3, abs=0.1)
    crowd = cases["crowd_TC3"]
    assert crowd["peak_controlled_m_per_s2"] == pytest.approx(0.56, abs=0.01) and not crowd["passes"]
    assert crowd["peak_range_controlled_m_per_s2"][1] == pytest.approx(1.54, abs=0.01)
    assert cases["free"]["meets_goal"] is None
    # each peak over the declared bridge intervals' vertices, the goal held to the worst
    # (docs/study.md and docs/getting-started.md quote the walk's)
    assert v["uncertainty"].startswith("prestress 300–432.2 kN, bearing stiffness 4.95–11.3 MN/m (4 vertices and "
                                       "the model)")
    assert v["judged_on"] == "the worst of the model and every vertex of the declared uncertainty"
    assert walk["peak_range_uncontrolled_m_per_s2"] == pytest.approx([4.22, 5.08], abs=0.01)
    assert walk["peak_range_controlled_m_per_s2"] == pytest.approx([2.95, 3.89], abs=0.01)
    assert v["failures"]["walk"] == ["controlled peak 3.89 m/s² not below 1 m/s² (HiVoSS CL2)"]
    guide = " ".join((ROOT / "docs" / "getting-started.md").read_text().split())
    (ru, rc) = walk["peak_range_uncontrolled_m_per_s2"], walk["peak_range_controlled_m_per_s2"]
    assert (f"from {walk['peak_uncontrolled_m_per_s2']:.2f} to {walk['peak_controlled_m_per_s2']:.2f} m/s² (CL4 → CL4; "
            f"{rc[0]:.2f}–{rc[1]:.2f} m/s²") in guide
    # every file written: the report, the package, each case's results
    assert json.loads((folder / "study" / "summary.json").read_text())["verdict"] == v
    assert (folder / "report.html").is_file()
    for f in ("tuning.json", "controller/manifest.json", "host_check.json"):
        assert (_design(folder) / f).is_file(), f
    for c in cases:
        assert (_design(folder) / "simulation" / c / "simulation.json").is_file()
    html = (folder / "report.html").read_text()
    verdict = html[:html.index("<h2>The bridge")]
    assert "bachmann_ammann" in verdict and "below 1 m/s²" in verdict and verdict.count("<td>FAIL</td>") == len(v["failures"])
    assert f"<td>{ru[0]:.2f}–{ru[1]:.2f} → {rc[0]:.2f}–{rc[1]:.2f}</td>" in verdict
    assert "prestress 300–432.2 kN" in verdict and "no declared uncertainty" not in verdict


@pytest.mark.slow  # a whole study, then a tuning of the original problem (about a minute)
def test_after_a_study_the_stage_commands_on_the_original_work_and_leave_its_design_intact(study_a, capsys):
    prob, results, folder = study_a
    design = _design(folder)
    kept = {p: p.read_bytes() for p in design.rglob("*") if p.is_file()}
    design_file = folder / "study" / "tub_setup_a.design.toml"
    base = ["--results", str(results)]
    # pointed at the study's design, the stage commands find its tuning and package
    assert main(["export", str(design_file), "--check", *base]) == 0
    # the original has no tuning of its own yet: the refusal points at the design, not at re-tuning over it
    assert main(["simulate", str(prob), "--load", "free", "--duration", "1", "--no-figures", *base]) == 2
    assert str(design_file) in capsys.readouterr().err
    assert main(["tune", str(prob), *base, "--json"]) == 0
    assert main(["export", str(prob), *base]) == 0
    assert main(["export", str(prob), "--check", *base]) == 0
    capsys.readouterr()
    rc = main(["simulate", str(prob), "--load", "free", "--duration", "2", "--no-figures", *base, "--json"])
    assert rc in (0, 1) and json.loads(capsys.readouterr().out)["runs"]["controlled"]
    assert (folder / "tuning.json").is_file() and (folder / "controller" / "manifest.json").is_file()
    assert {p: p.read_bytes() for p in design.rglob("*") if p.is_file()} == kept
    # and the study still finds everything cached
    rc, js = _study(prob, results, capsys)
    assert rc == 1 and {v["status"] for v in js["stages"].values()} == {"cached"}


@pytest.mark.slow  # a whole study in SVG (about three minutes on two cores)
def test_a_study_in_svg_embeds_every_figure_as_xml_that_parses(tmp_path, capsys):
    import xml.etree.ElementTree as ET

    from report_check import check_report

    prob = tmp_path / "tub_setup_a.toml"
    shutil.copy(ROOT / "problems" / "tub_setup_a.toml", prob)
    argv = ["study", str(prob), "--results", str(tmp_path / "results"), "--figure-format", "svg", "--json"]
    rc = main(argv)
    capsys.readouterr()
    assert rc == 1
    folder = tmp_path / "results" / "tub_setup_a"
    html = (folder / "report.html").read_text()
    assert check_report(html, folder) == [] and "data:image/png" not in html
    assert html.count("data:image/svg+xml;base64,") >= 8
    assert not list(tmp_path.rglob("*.png"))
    svgs = list(folder.rglob("*.svg")) + list(_design(folder).rglob("*.svg"))
    assert len(svgs) >= 20
    for p in svgs:
        assert ET.parse(p).getroot().tag == "{http://www.w3.org/2000/svg}svg", p
    # and the same format again is taken from the cache
    rc = main(argv)
    assert rc == 1 and {v["status"] for v in json.loads(capsys.readouterr().out)["stages"].values()} == {"cached"}


def _complete(path: Path) -> bool:
    data = path.read_bytes()
    if path.suffix == ".json":
        json.loads(data)
    elif path.suffix == ".png":
        return data.startswith(b"\x89PNG") and data.rstrip().endswith(b"\xaeB`\x82")
    elif path.suffix == ".npz":
        import numpy as np

        with np.load(path) as z:
            list(z.keys())
    return True


@pytest.mark.slow  # a whole study (about four minutes on two cores)
def test_ctrl_c_leaves_only_complete_files(tmp_path):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "ribbonopt.cli.main", "study", str(ROOT / "problems" / "tub_setup_a.toml"),
                             "--results", str(tmp_path)], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and not (tmp_path / "tub_setup_a_study" / "actuator").exists():
        time.sleep(0.2)
    time.sleep(1.5)  # now inside the actuator or tuning stage
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()[-2000:]
    assert b"interrupted" in err
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert files
    assert not [p for p in files if p.name.endswith(".tmp")]
    for p in files:
        assert _complete(p), p
    # and it resumes: the stages that finished are not recomputed
    cache = json.loads((tmp_path / "tub_setup_a" / "study_cache.json").read_text())
    assert "model" in cache


@pytest.mark.slow
def test_study_of_setup_b(tmp_path):
    rc = main(["study", str(ROOT / "problems" / "tub_setup_b.toml"), "--results", str(tmp_path)])
    folder = tmp_path / "tub_setup_b"
    assert rc == (0 if json.loads((folder / "study" / "summary.json").read_text())["verdict"]["passes"] else 1)
    assert (folder / "report.html").exists()
    tun = json.loads((_design(folder) / "tuning.json").read_text())
    assert tun["loop"]["kind"] == "modal" and len(tun["loop"]["output_weights"]) == 3
    check = json.loads((_design(folder) / "host_check.json").read_text())
    assert check["max_spool_difference"] == 0.0
    # the loop's figures are in the report, and the margins they mark (tuning.json's
    # loop_margins, read off the frequency response) are the eigenvalue scans' first
    # crossings (margins.per_scenario), as on set-up A (tests/test_tuning_stage.py)
    html = (folder / "report.html").read_text()
    for caption in ("Bode plot with its margins", "root locus across", "worst damping against extra loop delay"):
        assert caption in html
    per = tun["margins"]["per_scenario"]
    for label, lm in tun["loop_margins"].items():
        s = per["scenarios"].index(label.removeprefix("worst: "))
        to_zero = min(v for v in per["extra_delay_to_zero_ms"][s] if v is not None)
        assert abs(lm["delay_margin_ms"] - to_zero) < 1.0
        gains = [v for v in per["gain_up_to_zero"][s] if v is not None]
        if lm["gain_margin_up"] is not None and gains:
            assert lm["gain_margin_up"] == pytest.approx(min(gains), rel=0.01)


SWEEP = ["--over", "bridge.prestress_N=3e5,-1,3.2e5,3.4e5", "--stage", "model", "--name", "t", "--json"]


def test_sweep_contains_a_failing_case_and_dask_agrees(tmp_path, capsys):
    rc = main(["sweep", str(ROOT / "problems" / "tub_setup_a.toml"), *SWEEP, "--workers", "2", "--results", str(tmp_path / "pool")])
    out = capsys.readouterr()
    pool = json.loads(out.out)
    # a failed case makes the sweep exit 1, naming the case, and keeps the others
    assert rc == 1 and pool["total"] == 4 and pool["failed"] == 1
    assert "1 of 4 cases failed" in out.err and '"bridge.prestress_N": -1' in out.err
    bad = [r for r in pool["rows"] if not r["ok"]][0]
    assert bad["case"]["bridge.prestress_N"] == -1 and "must be > 0" in bad["error"]
    f1 = [r["metrics"]["f1_hz"] for r in pool["rows"] if r["ok"]]
    assert f1 == sorted(f1)  # more prestress, higher frequency
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        rc = main(["sweep", str(ROOT / "problems" / "tub_setup_a.toml"), *SWEEP, "--scheduler", cluster.scheduler_address,
                   "--results", str(tmp_path / "dask")])
    dask_js = json.loads(capsys.readouterr().out)
    assert rc == 1
    table_pool = (tmp_path / "pool" / "tub_setup_a" / "sweep" / "t" / "table.csv").read_text()
    table_dask = (tmp_path / "dask" / "tub_setup_a" / "sweep" / "t" / "table.csv").read_text()
    assert table_pool == table_dask
    assert dask_js["engine"].startswith("dask")


@pytest.mark.parametrize("argv, words", [
    (["study", "problems/missing.toml"], "not found"),
    (["study", "problems/tub_setup_a.toml", "--decay", "nowhere.csv"], "decay record not found"),
    (["sweep", "problems/tub_setup_a.toml", "--over", "bridge.prestress_N"], "not key=values"),
    (["sweep", "problems/tub_setup_a.toml", "--over", "bridge..x=1"], "is not a name"),
    (["sweep", "problems/tub_setup_a.toml", "--over", "bridge.prestress_N=1", "--scheduler", "tcp://127.0.0.1:9"],
     "cannot reach the Dask scheduler"),
    (["sweep", "problems/tub_setup_a.toml", "--over", "bridge.prestress_N=3e5", "--name", "../../x"], "plain name"),
    (["sweep", "problems/tub_setup_a.toml", "--over", "bridge.prestress_N=3e5", "--name", "/tmp/x"], "plain name"),
])
def test_study_and_sweep_errors_are_one_line(tmp_path, capsys, argv, words):
    rc = main([*argv, "--results", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err and len(err.strip().splitlines()) <= 2, err


def test_unwritable_output_folder(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")  # even root cannot make a folder inside a file
    for argv in (["model", "problems/tub_setup_a.toml"], ["study", "problems/tub_setup_a.toml"]):
        rc = main([*argv, "--results", str(blocker / "results")])
        err = capsys.readouterr().err
        assert rc == 2 and "cannot create" in err and "Traceback" not in err, err


def test_a_sweep_journals_each_row_and_resume_runs_only_what_is_missing(tmp_path, capsys, monkeypatch):
    import ribbonopt.study.sweep as sweep_mod

    args = ["sweep", str(ROOT / "problems" / "tub_setup_a.toml"), "--over", "bridge.prestress_N=3e5,-1,3.4e5",
            "--stage", "model", "--name", "j", "--workers", "1", "--results", str(tmp_path), "--json"]
    assert main(args) == 1  # the -1 case fails
    first = json.loads(capsys.readouterr().out)
    folder = tmp_path / "tub_setup_a" / "sweep" / "j"
    lines = (folder / "rows.jsonl").read_text().splitlines()
    assert json.loads(lines[0])["header"]["stage"] == "model" and len(lines) == 1 + 3
    # a run killed while writing its last line: the torn line is skipped, the rest kept
    with open(folder / "rows.jsonl", "a") as fh:
        fh.write('{"case": {"bridge.prestress_N": 3')
    ran = []
    real = sweep_mod.run_case

    def counting(raw, source, case, stage, options):
        ran.append(case["bridge.prestress_N"])
        return real(raw, source, case, stage, options)

    import concurrent.futures as cf

    class Inline:  # the cases run in this process, so the test sees which were run
        def __init__(self, *a, **k):
            pass

        def submit(self, fn, *a):
            f = cf.Future()
            f.set_result(counting(*a))
            return f

        def shutdown(self, **k):
            pass

    monkeypatch.setattr(cf, "ProcessPoolExecutor", Inline)
    assert main([*args, "--resume"]) == 1
    again = json.loads(capsys.readouterr().out)
    assert ran == [-1]  # the two that succeeded were kept, only the failed one ran again
    assert [r["metrics"] for r in again["rows"] if r["ok"]] == [r["metrics"] for r in first["rows"] if r["ok"]]
    assert (folder / "table.csv").read_text().count("\n") == 1 + 3
    # another sweep's journal is refused for --resume, naming the file
    other = [a if a != "model" else "tune" for a in args]
    assert main([*other, "--resume"]) == 2
    assert "rows.jsonl was written by another sweep" in capsys.readouterr().err


def test_workers_without_ribbonopt_or_with_another_version_are_refused_in_one_line():
    from ribbonopt.errors import ProblemError
    from ribbonopt.study.sweep import check_worker_versions
    from ribbonopt.version import __version__

    check_worker_versions({"tcp://a:1": __version__, "tcp://b:1": __version__})  # the same everywhere: fine
    with pytest.raises(ProblemError, match=r"1 of 2 Dask workers .* tcp://b:1 has ribbonopt 0\.0\.1"):
        check_worker_versions({"tcp://a:1": __version__, "tcp://b:1": "0.0.1"})
    with pytest.raises(ProblemError, match="tcp://b:1 has no ribbonopt"):
        check_worker_versions({"tcp://a:1": __version__, "tcp://b:1": ModuleNotFoundError("ribbonopt")})
    with pytest.raises(ProblemError, match="no workers"):
        check_worker_versions({})


def test_a_sweep_runs_on_an_executor_the_caller_owns_and_on_a_scheduler_file(tmp_path, capsys):
    from concurrent.futures import ThreadPoolExecutor

    from ribbonopt.problem.loader import load_problem
    from ribbonopt.study.sweep import parse_override, run_sweep

    problem = load_problem(ROOT / "problems" / "tub_setup_a.toml")
    over = [parse_override("bridge.prestress_N=3e5,3.4e5")]
    with ThreadPoolExecutor(2) as ex:
        res = run_sweep(problem.raw, problem.source_file, over, "model", executor=ex)
        assert not ex._shutdown  # the caller's executor is left running
    assert res.engine == "executor ThreadPoolExecutor" and [r["ok"] for r in res.rows] == [True, True]
    f1 = [r["metrics"]["f1_hz"] for r in res.rows]
    assert f1[0] < f1[1]  # more prestress, higher frequency
    # a scheduler file that is not there: exit 2 naming it
    missing = tmp_path / "scheduler.json"
    args = ["sweep", str(ROOT / "problems" / "tub_setup_a.toml"), "--over", "bridge.prestress_N=3e5",
            "--scheduler-file", str(missing), "--results", str(tmp_path)]
    assert main(args) == 2 and "scheduler file not found" in capsys.readouterr().err
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        missing.write_text(json.dumps({"address": cluster.scheduler_address, "type": "Scheduler", "id": "x",
                                       "services": {}, "started": 0, "workers": {}}))
        assert main([*args, "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["engine"] == f"dask {cluster.scheduler_address}" and js["rows"][0]["ok"]


def test_a_time_limit_ends_work_that_checks_and_work_that_does_not():
    """In a worker thread (Dask) only the cooperative check ends the work; in a process's
    main thread SIGALRM also ends a loop that never checks. Either way not before the
    limit, and soon after it (the loops would otherwise run for ever)."""
    import threading

    from ribbonopt import interrupt

    t0 = time.perf_counter()
    with pytest.raises(interrupt.CaseTimeout, match="time limit of 0.3 s"):
        with interrupt.time_limit(0.3):
            while True:  # never checks
                sum(range(1000))
    assert 0.3 <= time.perf_counter() - t0 < 5  # the limit, not the loop, ended it (which never would)
    out = {}

    def worker():
        t = time.perf_counter()
        try:
            with interrupt.time_limit(0.3):
                while True:
                    time.sleep(0.01)
                    interrupt.check()
        except interrupt.CaseTimeout:
            out["took"] = time.perf_counter() - t

    th = threading.Thread(target=worker)
    th.start()
    th.join(5)
    assert 0.3 <= out["took"] < 5
    interrupt.check()  # the limit ended with its block: nothing left behind
    assert not interrupt.stopping()


def test_a_sweep_times_out_a_long_case_and_retries_only_transient_failures():
    """A tuning given 1 s times out (IPOPT ends on the callbacks' NaN, then the check
    raises); with --retries 1 it runs twice and says so. A case that failed by itself
    (a bad value) is not retried; one whose worker died is, and succeeds."""
    from concurrent.futures import Future, ThreadPoolExecutor

    from ribbonopt.problem.loader import load_problem
    from ribbonopt.study.sweep import parse_override, run_sweep

    problem = load_problem(ROOT / "problems" / "tub_setup_a.toml")
    with ThreadPoolExecutor(1) as ex:
        res = run_sweep(problem.raw, problem.source_file, [parse_override("tuning.seed=1")], "tune", executor=ex,
                        timeout_s=1.0, retries=1)
    (row,) = res.rows
    assert row["timed_out"] and not row["ok"] and row["attempts"] == 2 and "time limit of 1 s" in row["error"]

    class DiesOnce(ThreadPoolExecutor):
        """The first run of every case loses its worker (as a killed process would)."""

        seen: set = set()

        def submit(self, fn, *args, **kw):
            key = json.dumps(args[2], sort_keys=True)
            if key not in self.seen:
                self.seen.add(key)
                f = Future()
                f.set_exception(RuntimeError("the worker was killed"))
                return f
            return super().submit(fn, *args, **kw)

    over = [parse_override("bridge.prestress_N=3e5,-1")]
    with DiesOnce(2) as ex:
        res = run_sweep(problem.raw, problem.source_file, over, "model", executor=ex, retries=2)
    good, bad = res.rows
    assert good["ok"] and good["attempts"] == 2  # died once, then ran
    assert not bad["ok"] and bad["attempts"] == 2 and "worker failed" not in bad["error"]  # its own error: kept


def test_a_sweep_runs_on_dask_jobqueue_workers_started_as_batch_jobs(tmp_path, capsys):
    """docs/study.md's cluster set-up, with dask-jobqueue's local job class in place of
    SLURM: the workers start from the same job scripts a SLURMCluster submits; the sweep
    finds the scheduler through the file it writes."""
    jobqueue = pytest.importorskip("dask_jobqueue.local")
    distributed = pytest.importorskip("dask.distributed")
    sched = tmp_path / "sched.json"
    with jobqueue.LocalCluster(cores=1, processes=1, memory="2GB", log_directory=str(tmp_path / "logs")) as cluster:
        assert "dask" in cluster.job_script() and "--nthreads 1" in cluster.job_script()
        cluster.scale(jobs=2)
        with distributed.Client(cluster) as client:
            client.wait_for_workers(2, timeout=120)
            client.write_scheduler_file(str(sched))
            args = ["sweep", str(ROOT / "problems" / "tub_setup_a.toml"), "--over", "bridge.prestress_N=3e5,3.4e5",
                    "--scheduler-file", str(sched), "--results", str(tmp_path), "--json"]
            assert main(args) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["engine"].startswith("dask ") and [r["ok"] for r in js["rows"]] == [True, True]
    f1 = [r["metrics"]["f1_hz"] for r in js["rows"]]
    assert f1[0] < f1[1]
