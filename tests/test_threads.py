"""BLAS threads are limited while ribbonopt computes (ribbonopt/threads.py, issue 18)."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from ribbonopt.threads import blas_threads, limit_blas_threads, with_blas_limit


def _blas_threads_now() -> set[int]:
    return {p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"}


@pytest.fixture(autouse=True)
def _blas_loaded():
    np.linalg.eig(np.eye(3))  # BLAS is loaded before threadpoolctl looks for it
    if not _blas_threads_now():
        pytest.skip("threadpoolctl sees no BLAS library in this process")


@pytest.mark.parametrize("env, want", [(None, 1), ("2", 2), ("0", None), ("-1", None), ("many", 1)])
def test_the_limit_comes_from_the_environment(monkeypatch, env, want):
    if env is None:
        monkeypatch.delenv("RIBBONOPT_BLAS_THREADS", raising=False)
    else:
        monkeypatch.setenv("RIBBONOPT_BLAS_THREADS", env)
    assert blas_threads() == want


@pytest.fixture
def two_threads():
    """The caller's BLAS at two threads where it takes them (the session runs at one,
    tests/conftest.py), so that a limit and its restoring are seen; its thread counts."""
    with threadpool_limits(limits=2, user_api="blas"):
        caller = _blas_threads_now()
        if 2 not in caller:
            pytest.skip("this BLAS does not take a second thread")
        yield caller


def test_a_decorated_stage_runs_with_one_thread_and_restores_the_caller_s(monkeypatch, two_threads):
    monkeypatch.delenv("RIBBONOPT_BLAS_THREADS", raising=False)
    inside = with_blas_limit(_blas_threads_now)()
    assert inside == {1}
    assert _blas_threads_now() == two_threads


def test_zero_leaves_blas_alone(monkeypatch, two_threads):
    monkeypatch.setenv("RIBBONOPT_BLAS_THREADS", "0")
    with limit_blas_threads():
        assert _blas_threads_now() == two_threads


def test_the_test_session_runs_blas_on_one_thread():
    """Every BLAS loaded by now (numpy's, scipy's, the solvers'), limited by tests/conftest.py."""
    assert _blas_threads_now() == {1}


def test_tune_is_a_limited_stage():
    from ribbonopt.control.tuner.tuning import tune

    assert getattr(tune, "__wrapped__", None) is not None  # functools.wraps of with_blas_limit


def test_background_work_runs_beside_the_caller_and_hands_back_its_value():
    """The worker starts at once (it waits for the caller's signal, which comes before
    result() is asked for) and result() returns its value; BLAS keeps the caller's limit."""
    import threading

    from ribbonopt.threads import Background

    go = threading.Event()

    def work(x, *, y):
        assert go.wait(10), "the caller's signal never came: the work did not run beside it"
        return x + y, _blas_threads_now()

    with limit_blas_threads():
        job = Background(work, 2, y=3)
        go.set()
        value, threads = job.result()
    assert value == 5 and threads == {1}


def test_background_work_raises_its_error_in_the_caller():
    from ribbonopt.threads import Background

    def fail():
        raise ValueError("from the worker")

    with pytest.raises(ValueError, match="from the worker"):
        Background(fail).result()


def test_thread_map_gives_the_plain_loop_s_results_in_order():
    """Eigenvalues on several threads are those of the loop one after the other, bit for
    bit and in the items' order (each call on one BLAS thread, as before)."""
    from ribbonopt.threads import thread_map

    rng = np.random.default_rng(39)
    mats = [rng.standard_normal((60, 60)) for _ in range(9)]
    with limit_blas_threads():
        plain = [np.linalg.eigvals(a) for a in mats]
        mapped = thread_map(np.linalg.eigvals, mats, workers=3)
    assert all(np.array_equal(p, m) for p, m in zip(plain, mapped))
    assert thread_map(lambda x: x, []) == []


def test_thread_map_raises_the_first_error_in_the_caller():
    from ribbonopt.threads import thread_map

    def f(x):
        if x == 3:
            raise ValueError("item 3")
        return x

    with pytest.raises(ValueError, match="item 3"):
        thread_map(f, range(8), workers=2)


def test_the_limit_holds_for_scipy_s_blas_imported_after_the_command_started():
    """scipy's OpenBLAS is a library of its own; a command whose parser does not import
    scipy (issue 39) loads it inside its stage, and it must run on one thread there too."""
    import json
    import os
    import subprocess
    import sys

    code = ("import json, numpy\nfrom ribbonopt.threads import limit_blas_threads\n"
            "from threadpoolctl import threadpool_info\n"
            "with limit_blas_threads():\n    import scipy.linalg\n"
            "    print(json.dumps([p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas']))")
    env = {k: v for k, v in os.environ.items() if k != "RIBBONOPT_BLAS_THREADS"}
    env["PYTHONPATH"] = os.getcwd()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    threads = json.loads(out.splitlines()[-1])
    assert len(threads) >= 2 and set(threads) == {1}, threads  # numpy's and scipy's, both limited


def _pid_and_eigenvalues(seed: int):
    import os

    a = np.random.default_rng(seed).standard_normal((40, 40))
    return os.getpid(), np.linalg.eigvals(a), _blas_threads_now()


@pytest.fixture
def fork_on(monkeypatch):
    """Forked work forks (the test run keeps it in the process, conftest.py)."""
    monkeypatch.setenv("RIBBONOPT_FORK", "1")


def test_forked_work_runs_in_another_process_and_hands_back_the_same_bits(fork_on):
    """The child computes what the caller would (eigenvalues bit for bit, one BLAS thread)
    and is another process; where a fork is not available the caller computes it."""
    import os

    from ribbonopt.threads import Forked, forking

    assert forking() == sys.platform.startswith("linux")

    with limit_blas_threads():
        pid, lam, threads = Forked(_pid_and_eigenvalues, 7).result()
        _, here, _ = _pid_and_eigenvalues(7)
    assert np.array_equal(lam, here) and threads == {1}
    assert (pid != os.getpid()) == forking()


def test_ribbonopt_fork_0_keeps_the_work_in_this_process(monkeypatch):
    import os

    from ribbonopt.threads import Forked

    monkeypatch.setenv("RIBBONOPT_FORK", "0")
    pid, lam, _ = Forked(_pid_and_eigenvalues, 7).result()
    assert pid == os.getpid() and np.array_equal(lam, _pid_and_eigenvalues(7)[1])


def test_forked_work_raises_its_error_in_the_caller(fork_on):
    from ribbonopt.threads import Forked

    def fail():
        raise ValueError("from the child")

    with pytest.raises(ValueError, match="from the child"):
        Forked(fail).result()


def test_forked_work_from_another_thread_is_done_by_the_caller(fork_on):
    """Off the main thread (a Dask worker's), other threads may hold locks a child would
    inherit locked: no fork; result() computes the value itself."""
    import os

    from ribbonopt.threads import Background, Forked

    pid = Background(lambda: Forked(_pid_and_eigenvalues, 3).result()[0]).result()
    assert pid == os.getpid()


def test_a_cancelled_child_is_ended(fork_on):
    import time

    from ribbonopt.threads import Forked

    job = Forked(time.sleep, 60)
    t0 = time.perf_counter()
    job.cancel()
    assert time.perf_counter() - t0 < 10
    assert job._proc is None or not job._proc.is_alive()
