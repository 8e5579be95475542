"""Parameter sweeps: many variants of one problem, in parallel, failures contained.

A case is the problem with some values overridden (dotted keys into the problem file:
``bridge.prestress_N``, ``actuators[0].pretension_N``, ``simulation.pedestrian_mass_kg``
…). Each case runs one stage and returns its figures of merit; a case that fails
(bad value, no convergence, anything) returns its error instead, and the sweep goes on.
Cases run on a local process pool, or on an existing Dask cluster.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
import re
import time
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ribbonopt.errors import ProblemError
from ribbonopt.io.names import printable

__all__ = ["Override", "parse_override", "expand_cases", "run_case", "run_sweep", "SweepResult", "SWEEP_STAGES",
           "case_key", "check_worker_versions", "MAX_CASES"]

SWEEP_STAGES = ("model", "tune", "simulate")
#: The most cases a sweep may have (one override's values, and their product): 10⁵ model
#: cases are a day on two cores, and the table, journal and figures stay readable. A range
#: or product beyond it is refused before it is built (1:100000000 took all memory).
MAX_CASES = 100_000
_PART = re.compile(r"^(?P<key>[A-Za-z_][A-Za-z0-9_]*)(\[(?P<idx>\d+)\])?$")


@dataclass(frozen=True)
class Override:
    key: str
    values: tuple


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: a string


def parse_override(spec: str) -> Override:
    """``key=v1,v2,…`` or ``key=a:b`` (integers a … b−1)."""
    if "=" not in spec:
        raise ProblemError(f"override {spec!r} is not key=values (e.g. bridge.prestress_N=2.8e5,3e5)", key="--over")
    key, vals = spec.split("=", 1)
    key = key.strip()
    for part in key.split("."):
        if not _PART.match(part):
            raise ProblemError(f"override key {key!r}: {part!r} is not a name or name[index]", key="--over")
    m = re.fullmatch(r"\s*(-?\d+)\s*:\s*(-?\d+)\s*", vals)
    if m:
        a, b = int(m.group(1)), int(m.group(2))
        if b <= a:
            raise ProblemError(f"override {spec!r}: empty range {a}:{b}", key="--over")
        if b - a > MAX_CASES:
            raise ProblemError(f"override {printable(spec, 80)}: the range holds {b - a} values; a sweep has at most "
                               f"{MAX_CASES} cases", key="--over")
        values = tuple(range(a, b))
    else:
        values = tuple(_parse_value(v.strip()) for v in vals.split(",") if v.strip())
    if not values:
        raise ProblemError(f"override {spec!r} has no values", key="--over")
    return Override(key, values)


def apply_override(raw: dict, key: str, value, source: str) -> dict:
    out = copy.deepcopy(raw)
    node = out
    parts = key.split(".")
    for i, part in enumerate(parts):
        m = _PART.match(part)
        name, idx = m.group("key"), m.group("idx")
        last = i == len(parts) - 1
        if idx is None:
            if last:
                node[name] = value
            else:
                if name not in node or not isinstance(node[name], (dict, list)):
                    node[name] = {}
                node = node[name]
        else:
            seq = node.get(name)
            if not isinstance(seq, list) or int(idx) >= len(seq):
                n = len(seq) if isinstance(seq, list) else 0
                raise ProblemError(f"override {key}: {name} has {n} entries, no [{idx}]", file=source, key=key)
            if last:
                seq[int(idx)] = value
            else:
                node = seq[int(idx)]
    return out


def expand_cases(overrides: list[Override]) -> list[dict]:
    """The Cartesian product of the overrides: a list of {key: value}."""
    keys = [o.key for o in overrides]
    n = math.prod(len(o.values) for o in overrides)
    if n > MAX_CASES:
        raise ProblemError(f"the overrides make {n} cases ({' x '.join(str(len(o.values)) for o in overrides)}); a "
                           f"sweep has at most {MAX_CASES}", key="--over")
    return [dict(zip(keys, combo)) for combo in itertools.product(*(o.values for o in overrides))]


def _finite(x):
    return x if not (isinstance(x, float) and not math.isfinite(x)) else None


def run_case(raw: dict, source: str, case: dict, stage: str, options: dict) -> dict:
    """One case, in a worker: never raises; {"case", "ok", "metrics" | "error"}. With
    ``options["timeout_s"]`` a case that runs longer ends as a failed row marked
    ``"timed_out"`` (:func:`ribbonopt.interrupt.time_limit`)."""
    from ribbonopt.interrupt import CaseTimeout, time_limit

    t0 = time.perf_counter()
    try:
        from ribbonopt.problem.loader import parse_problem

        with time_limit(options.get("timeout_s")):
            r = raw
            for k, v in case.items():
                r = apply_override(r, k, v, source)
            problem = parse_problem(r, file=source, default_name=r.get("name", "problem"))
            metrics = {k: _finite(v) for k, v in _metrics(problem, stage, options).items()}
        return {"case": case, "ok": True, "metrics": metrics, "seconds": time.perf_counter() - t0}
    except CaseTimeout as exc:
        return {"case": case, "ok": False, "error": f"timed out: {exc}", "timed_out": True,
                "seconds": time.perf_counter() - t0}
    except Exception as exc:  # a failed case is a result, not the end of the sweep
        return {"case": case, "ok": False, "error": f"{type(exc).__name__}: {exc}", "seconds": time.perf_counter() - t0}


def transient(row: dict) -> bool:
    """A failure that running the case again may not repeat: the worker died, or the case
    ran out of time (a loaded node). An error the case itself raised is not retried."""
    return not row["ok"] and (row.get("timed_out", False) or row.get("error", "").startswith("worker failed"))


#: per tuning strategy (control/tuner/tuning.py, STRATEGIES): a sweep's quick run leaves out the
#: certificates and, beyond them, the nominal comparison or the held-out check and the Pareto front
_QUICK_TUNING = {"single": {"compare_nominal": False}, "joint": {"pareto": False, "heldout": False}}


def _single_metrics(r) -> dict:
    return {"worst_case_zeta1": r.worst_case_zeta1, "nominal_zeta1": r.nominal_zeta1,
            "gain_Ns_per_m": r.params.gains_Ns_per_m[0], "delay_s": r.params.delay_s}


def _joint_metrics(m) -> dict:
    """Several target modes (docs/multimode.md): the objective and each target mode's worst case."""
    return {"worst_objective": m.score.objective,
            **{f"worst_case_zeta{k}": float(m.worst_per_mode[k - 1]) for k in m.controller.modes}}


#: … and the metrics it reports
_TUNE_METRICS = {"single": _single_metrics, "joint": _joint_metrics}


def _metrics(problem, stage: str, options: dict) -> dict:
    from ribbonopt.model.analysis import analyse_model

    if stage == "model":
        res = analyse_model(problem)
        f = res.modes.frequencies_hz
        return {"f1_hz": float(f[0]), "f2_hz": float(f[1]), "f3_hz": float(f[2]),
                "midspan_sag_m": float(res.op.midspan_sag_m), "zeta1": float(res.damping_ratios[0])}
    if stage == "tune":
        from ribbonopt.actuator.force_control import equivalent_loop
        from ribbonopt.control.tuner.tuning import tune, tuning_strategy

        name = tuning_strategy(problem).name
        res = tune(problem, equivalent_loop(problem).equivalent, certify=False, **_QUICK_TUNING[name])
        return _TUNE_METRICS[name](res)
    if stage == "simulate":
        from ribbonopt.control.controller import TunedController
        from ribbonopt.simulate.loads import LoadCase
        from ribbonopt.simulate.simulators import simulator_for

        # one controller for every variant: its hash is the base problem's, so it is not checked here
        choice = TunedController.from_json(options["tuning"], options.get("tuning_source", "tuning")).choice(problem)
        sim = simulator_for(problem, choice, noise_rms_m_per_s2=problem.simulation.sensor_noise_m_per_s2,
                            seed=problem.simulation.seed)
        case = LoadCase(options.get("load", "walk"), float(options.get("duration_s", 30.0)),
                        traffic_class=options.get("traffic_class"),
                        pedestrian_mass_kg=problem.simulation.pedestrian_mass_kg)
        js = sim.simulate(case).to_json()
        u, k = js["runs"]["uncontrolled"], js["runs"]["controlled"]
        return {"peak_uncontrolled_m_per_s2": u["peak_acceleration_m_per_s2"],
                "peak_controlled_m_per_s2": k["peak_acceleration_m_per_s2"],
                "class_uncontrolled": u["comfort_class"], "class_controlled": k["comfort_class"],
                "code_verdict_controlled": k["verdict"]["class"], "code_passes_controlled": k["verdict"]["passes"],
                "reduction_percent": js["reduction_peak_percent"]}
    raise ValueError(f"unknown sweep stage {stage!r}")


@dataclass(frozen=True)
class SweepResult:
    keys: tuple[str, ...]
    rows: tuple[dict, ...]  # in case order; the finished ones when interrupted
    engine: str
    interrupted: bool = False
    total: int = 0  # cases asked for (more than rows when interrupted)

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.rows if not r["ok"]]

    def table(self) -> tuple[list[str], list[list]]:
        metrics = sorted({k for r in self.rows if r["ok"] for k in r["metrics"]})
        header = list(self.keys) + metrics + ["error"]
        body = []
        for r in self.rows:
            body.append([r["case"][k] for k in self.keys] + [r.get("metrics", {}).get(m) for m in metrics]
                        + [r.get("error", "")])
        return header, body

    def to_csv(self) -> str:
        import csv
        import io

        h, b = self.table()
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(h)
        for row in b:
            w.writerow(["" if v is None else v for v in row])
        return buf.getvalue()

    def to_json(self) -> dict:
        return {"keys": list(self.keys), "engine": self.engine, "rows": list(self.rows),
                "failed": len(self.failed), "total": self.total or len(self.rows), "finished": len(self.rows),
                "interrupted": self.interrupted}


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which cancels what is pending and stops them;
    and each uses one BLAS thread (ribbonopt/threads.py), for the rest of its life."""
    import signal

    from ribbonopt.threads import limit_blas_threads

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    limit_blas_threads().__enter__()


def _stop_local_pool(pool) -> None:
    # the running cases would otherwise finish first (minutes); their rows are dropped anyway
    procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()


def _worker_versions(client, key: str = "--scheduler") -> dict:
    """ribbonopt's version on each Dask worker, or the error that asking raised there.
    importlib.metadata.version travels by reference: a worker without ribbonopt can run it."""
    import importlib.metadata

    try:
        return client.run(importlib.metadata.version, "ribbonopt", on_error="return")
    except Exception as exc:  # noqa: BLE001 - the cluster itself failed to answer
        raise ProblemError(f"cannot ask the Dask workers for their ribbonopt version: {exc}", key=key) from None


def check_worker_versions(versions: dict, key: str = "--scheduler") -> None:
    """Refuse, in one line, a cluster whose workers lack ribbonopt or run another version:
    otherwise every row of the sweep would fail with 'worker failed'."""
    from ribbonopt.version import __version__

    if not versions:
        raise ProblemError("the Dask scheduler has no workers; start some (dask worker ADDRESS) and retry",
                           key=key)
    bad = {w: v for w, v in versions.items() if v != __version__}
    if bad:
        w, v = sorted(bad.items())[0]
        what = f"ribbonopt {v}" if isinstance(v, str) else "no ribbonopt"
        raise ProblemError(f"{len(bad)} of {len(versions)} Dask workers cannot run these cases (e.g. {w} has {what}, "
                           f"this machine ribbonopt {__version__}); install the same ribbonopt on every worker",
                           key=key)


def case_key(case: dict) -> str:
    """The identity of a case, for resuming: its values by key, order-free."""
    return json.dumps(case, sort_keys=True)


def _collect(futs, cases, rows, say, on_row, done0: int = 0) -> None:
    """Rows in case order as the futures complete; a worker that died is a failed row.
    Raises KeyboardInterrupt between cases when an interrupt was requested."""
    from ribbonopt import interrupt

    for done, fut in enumerate(futs.completed(), done0 + 1):
        i = futs[fut]
        try:
            rows[i] = fut.result()
        except Exception as exc:  # the worker itself died (BrokenProcessPool and the like)
            rows[i] = {"case": cases[i], "ok": False, "error": f"worker failed: {exc}"}
        on_row(i, rows[i])
        say(done, len(cases))
        interrupt.check()


class _Futures(dict):
    """future → case index, with the engine's way of iterating them as they complete."""

    def __init__(self, futs: dict, as_completed):
        super().__init__(futs)
        self._as_completed = as_completed

    def completed(self):
        return self._as_completed(list(self))


@contextmanager
def _engine(executor, scheduler, scheduler_file, workers):
    """(submit(jobs) → _Futures, cancel(futures), engine name) of where the cases run; a
    local pool is started afresh for each pass (a worker that died breaks the whole pool)."""
    from concurrent.futures import as_completed as done_futures

    if executor is not None:
        def cancel(futs):
            for f in futs:
                f.cancel()

        yield (lambda jobs: _Futures({executor.submit(run_case, *a): i for i, a in jobs}, done_futures), cancel,
               f"executor {type(executor).__name__}")
        return
    if scheduler or scheduler_file:
        key = "--scheduler" if scheduler else "--scheduler-file"
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            raise ProblemError(f"{key} needs Dask: pip install 'ribbonopt[dask]'", key=key) from None
        where = scheduler or f"the scheduler file {scheduler_file}"
        if scheduler_file is not None and not Path(scheduler_file).is_file():
            raise ProblemError("scheduler file not found (dask scheduler --scheduler-file PATH writes it)",
                               file=str(scheduler_file), key=key)
        try:
            client = Client(scheduler, timeout="10s") if scheduler else Client(scheduler_file=str(scheduler_file),
                                                                             timeout="10s")
        except Exception as exc:  # OSError, TimeoutError, a malformed file … from the connection
            raise ProblemError(f"cannot reach the Dask scheduler at {where}: {exc}", key=key) from None
        address = scheduler or getattr(client.scheduler, "address", where)
        try:
            check_worker_versions(_worker_versions(client, key), key)
            yield (lambda jobs: _Futures({client.submit(run_case, *a, pure=False): i for i, a in jobs}, as_completed),
                   lambda futs: client.cancel(list(futs)), f"dask {address}")
        finally:
            client.close()
        return
    from concurrent.futures import ProcessPoolExecutor

    pools = []

    def submit(jobs):
        if pools:
            pools.pop().shutdown(wait=True)
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint)
        pools.append(pool)
        return _Futures({pool.submit(run_case, *a): i for i, a in jobs}, done_futures)

    def cancel(futs):
        _stop_local_pool(pools.pop())

    try:
        yield submit, cancel, f"local process pool ({workers or 'all'} workers)"
    finally:
        for pool in pools:
            pool.shutdown(wait=True)


def run_sweep(raw: dict, source: str, overrides: list[Override], stage: str, options: dict | None = None, *,
              workers: int | None = None, scheduler: str | None = None, scheduler_file: str | None = None,
              executor=None, progress=None, on_row=None, finished: dict[str, dict] | None = None,
              timeout_s: float | None = None, retries: int = 0) -> SweepResult:
    """All cases, in parallel; ``progress(done, total)`` after each. On Ctrl-C the pending
    cases are cancelled and the result holds the finished rows, with ``interrupted`` set.

    ``on_row(index, row)`` is called as each case finishes (the CLI journals it, so a
    sweep killed outright keeps its rows). ``finished`` maps :func:`case_key` to rows of
    an earlier run of the same sweep: those cases are not run again (resume); only rows
    that succeeded should be passed.

    ``timeout_s`` ends a case that runs longer (a failed row marked ``timed_out``);
    ``retries`` runs a case again, up to that many times, when it failed transiently
    (:func:`transient`: timed out, or its worker died); each row says its ``attempts``.

    Where the cases run: ``executor``, any :class:`concurrent.futures.Executor` the caller
    owns (Dask's ``client.get_executor()``, ``mpi4py.futures.MPIPoolExecutor``, a process
    pool; it is not shut down here); else the Dask scheduler at ``scheduler`` (an address)
    or described by ``scheduler_file`` (what ``dask scheduler --scheduler-file`` and
    dask-jobqueue write); else a local process pool of ``workers``."""
    options = dict(options or {})
    if timeout_s is not None:
        options["timeout_s"] = float(timeout_s)
    cases = expand_cases(overrides)
    say = progress or (lambda done, total: None)
    rows: list[dict | None] = [None] * len(cases)
    attempts = [0] * len(cases)

    def record(i: int, row: dict) -> None:
        attempts[i] += 1
        row["attempts"] = attempts[i]
        (on_row or (lambda i, row: None))(i, row)

    for i, c in enumerate(cases):
        if finished and case_key(c) in finished:
            rows[i] = finished[case_key(c)]
    todo = [i for i, r in enumerate(rows) if r is None]
    if len(cases) - len(todo):
        say(len(cases) - len(todo), len(cases))
    if not todo:
        return SweepResult(tuple(o.key for o in overrides), tuple(rows), "resumed: nothing left to run", False, len(cases))
    with _engine(executor, scheduler, scheduler_file, workers) as (submit, cancel, engine):
        interrupted = False
        while todo:
            futs = submit([(i, (raw, source, cases[i], stage, options)) for i in todo])
            try:
                _collect(futs, cases, rows, say, record, len(cases) - len(todo))
            except KeyboardInterrupt:
                interrupted = True
                cancel(futs)
                break
            todo = [i for i in todo if transient(rows[i]) and attempts[i] <= retries]
    finished = tuple(r for r in rows if r is not None)
    return SweepResult(tuple(o.key for o in overrides), finished, engine, interrupted, len(cases))
