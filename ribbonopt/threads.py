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
import threading

__all__ = ["blas_threads", "limit_blas_threads", "with_blas_limit", "Background", "thread_map"]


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
    # threadpoolctl limits the libraries loaded when the limit is set, and scipy carries an
    # OpenBLAS of its own that its first linalg import loads: a command that imports scipy
    # only in its stage ran it on every core (identify: 0.4 s more CPU, issue 39), so load
    # it first (0.2 s, which every stage pays for scipy anyway)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=n, user_api="blas")


def with_blas_limit(fn):
    """Decorate a stage function: it runs under :func:`limit_blas_threads`."""
    @functools.wraps(fn)
    def run(*args, **kwargs):
        with limit_blas_threads():
            return fn(*args, **kwargs)
    return run


class Background:
    """``fn(*args, **kwargs)`` on a thread of its own, for native work that releases the
    GIL (a Clarabel solve, LAPACK) beside other work; :meth:`result` waits for it and
    returns its value or raises what it raised. The thread is a daemon: Ctrl-C in the
    main thread ends the process without waiting for it. The BLAS limit is process-wide,
    so it holds in the thread too."""

    def __init__(self, fn, /, *args, **kwargs):
        self._out: list = []

        def work():
            try:
                self._out.append((True, fn(*args, **kwargs)))
            except BaseException as exc:  # handed to the caller by result()
                self._out.append((False, exc))

        self._thread = threading.Thread(target=work, name=f"ribbonopt-{getattr(fn, '__name__', 'work')}", daemon=True)
        self._thread.start()

    def result(self):
        self._thread.join()
        ok, value = self._out[0]
        if not ok:
            raise value
        return value


def thread_map(fn, items, workers: int | None = None) -> list:
    """``[fn(x) for x in items]`` on up to ``workers`` threads (default: one per core), in
    order: for work that spends its time in LAPACK with the GIL released (the exact
    closed loop's eigenvalues), each call on one BLAS thread as before, so every result is
    the one the plain loop gives. An error or Ctrl-C cancels what has not started."""
    from concurrent.futures import ThreadPoolExecutor

    items = list(items)
    n = min(workers or os.cpu_count() or 1, len(items))
    if n <= 1:
        return [fn(x) for x in items]
    pool = ThreadPoolExecutor(n, thread_name_prefix="ribbonopt-map")
    try:
        return list(pool.map(fn, items))
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
