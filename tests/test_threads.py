"""BLAS threads are limited while ribbonopt computes (ribbonopt/threads.py, issue 18)."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_info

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


def test_a_decorated_stage_runs_with_one_thread_and_restores_the_caller_s(monkeypatch):
    monkeypatch.delenv("RIBBONOPT_BLAS_THREADS", raising=False)
    before = _blas_threads_now()
    inside = with_blas_limit(_blas_threads_now)()
    assert inside == {1}
    assert _blas_threads_now() == before


def test_zero_leaves_blas_alone(monkeypatch):
    monkeypatch.setenv("RIBBONOPT_BLAS_THREADS", "0")
    before = _blas_threads_now()
    with limit_blas_threads():
        assert _blas_threads_now() == before


def test_tune_is_a_limited_stage():
    from ribbonopt.control.tuning import tune

    assert getattr(tune, "__wrapped__", None) is not None  # functools.wraps of with_blas_limit
