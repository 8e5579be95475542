"""How many threads BLAS may use while ribbonopt computes.

Every matrix here is small (the plate chain has N − 1 ≤ a few hundred degrees of
freedom; most are 7 × 7 to 30 × 30). OpenBLAS nevertheless starts a thread per core for
them, and on a shared or loaded machine those threads wait for each other (issue 18
reports a closed-loop scan about 70× slower so; here the tuning took 13.8 s against 8.0 s
with one thread, both cores busy), and in a sweep every worker process multiplies them.
One BLAS thread is the default; ``RIBBONOPT_BLAS_THREADS=n`` sets another number, and 0
leaves BLAS alone.

Work beside work: :class:`Background` (a thread, for native work that releases the GIL),
:func:`thread_map` (LAPACK on every core) and :class:`Forked` (a forked child process, for
Python work that holds the GIL; ``RIBBONOPT_FORK=0`` keeps it in the process).
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading

__all__ = ["blas_threads", "limit_blas_threads", "with_blas_limit", "Background", "Forked", "forking", "thread_map"]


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


def forking() -> bool:
    """Whether :class:`Forked` work goes to a child process: on Linux (macOS's system
    libraries are not safe to use in a forked child), unless RIBBONOPT_FORK=0 keeps it in
    this process (a profile then sees all of it; the figures are the same)."""
    import sys

    return sys.platform.startswith("linux") and os.environ.get("RIBBONOPT_FORK", "1").strip() != "0"


class Forked:
    """``fn(*args, **kwargs)`` in a forked child process, for work that holds the GIL (the
    plants of a few hundred scenarios: small numpy arrays, Python loops) beside the main
    thread's; :meth:`result` waits for it and returns its value, pickled back (numpy arrays
    bit for bit), or raises what it raised. The child runs the parent's code on the
    parent's inputs with one BLAS thread, so the value is the one ``fn`` gives here.

    Where a fork is not wanted or not safe (:func:`forking`; not the main thread, whose
    locks other threads may hold; a daemonic worker, which may not have children) or the
    child dies, ``fn`` runs in :meth:`result` instead, in this process:
    the same value, later. The child ignores Ctrl-C (the parent handles it), logs, warns
    and prints nothing, and is terminated when the parent exits."""

    def __init__(self, fn, /, *args, **kwargs):
        import multiprocessing as mp

        self._call = (fn, args, kwargs)
        self._proc = self._conn = None
        if not forking() or threading.current_thread() is not threading.main_thread() or mp.current_process().daemon:
            return
        ctx = mp.get_context("fork")
        receive, send = ctx.Pipe(duplex=False)

        def child():
            import logging
            import signal
            import sys
            import warnings

            signal.signal(signal.SIGINT, signal.SIG_IGN)
            # the parent's handlers and streams may be guarded by locks another of its threads
            # (a progress bar's, a notebook's output thread) held at the fork: the child logs,
            # warns and prints nothing
            logging.disable(logging.CRITICAL)
            warnings.simplefilter("ignore")
            sys.stdout = sys.stderr = open(os.devnull, "w")
            try:
                with limit_blas_threads():
                    out = (True, fn(*args, **kwargs))
            except BaseException as exc:  # handed to the parent by result()
                out = (False, exc)
            try:
                send.send(out)
            except Exception as exc:  # an unpicklable value or error: the parent computes it itself
                send.send((False, _Unsent(repr(exc))))
            # no exit handlers, no flush: the parent's unwritten output copied at the fork
            # would be written twice, and a stream's lock may be held by a thread not copied
            os._exit(0)

        try:
            self._proc = ctx.Process(target=child, name=f"ribbonopt-{getattr(fn, '__name__', 'work')}", daemon=True)
            self._proc.start()
        except (OSError, AssertionError):  # no process to be had (limits; a daemon's): the work is done in result()
            self._proc = None
            receive.close()
        else:
            self._conn = receive
        send.close()

    def result(self):
        fn, args, kwargs = self._call
        if self._proc is None:
            return fn(*args, **kwargs)
        try:
            ok, value = self._conn.recv()
        except Exception as exc:  # the child died before it answered, or its answer does not unpickle
            ok, value = False, _Unsent(repr(exc))
        except BaseException:  # Ctrl-C while waiting: the child's work is not wanted
            self._proc.terminate()
            raise
        finally:
            self._conn.close()
            self._proc.join()
        if not ok:
            if isinstance(value, _Unsent):
                return fn(*args, **kwargs)
            raise value
        return value


    def cancel(self) -> None:
        """The result is not wanted (the work ended before it): end the child, if any."""
        if self._proc is not None and self._conn is not None and not self._conn.closed:
            self._proc.terminate()
            self._conn.close()
            self._proc.join()


class _Unsent(Exception):
    """The child could not hand its result over (:class:`Forked`)."""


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
