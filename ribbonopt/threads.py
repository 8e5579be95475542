"""How many threads BLAS may use while ribbonopt computes.

Every matrix here is small (the plate chain has N − 1 ≤ a few hundred degrees of
freedom; most are 7 × 7 to 30 × 30). OpenBLAS nevertheless starts a thread per core for
them, and on a shared or loaded machine those threads wait for each other (issue 18
reports a closed-loop scan about 70× slower so; here the tuning took 13.8 s against 8.0 s
with one thread, both cores busy), and in a sweep every worker process multiplies them.
One BLAS thread is the default; ``RIBBONOPT_BLAS_THREADS=n`` sets another number, and 0
leaves BLAS alone.
"""

from __future__ import annotations

import contextlib
import functools
import os

__all__ = ["blas_threads", "limit_blas_threads", "with_blas_limit"]


def blas_threads() -> int | None:
    """The limit asked for: RIBBONOPT_BLAS_THREADS (default 1); None for no limit."""
    raw = os.environ.get("RIBBONOPT_BLAS_THREADS", "1").strip()
    try:
        n = int(raw)
    except ValueError:
        n = 1  # a typo in an environment variable is not worth refusing a run for
    return None if n <= 0 else n


def limit_blas_threads():
    """A context manager limiting BLAS to :func:`blas_threads` threads (restored on exit)."""
    n = blas_threads()
    if n is None:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=n, user_api="blas")


def with_blas_limit(fn):
    """Decorate a stage function: it runs under :func:`limit_blas_threads`."""
    @functools.wraps(fn)
    def run(*args, **kwargs):
        with limit_blas_threads():
            return fn(*args, **kwargs)
    return run
