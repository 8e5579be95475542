"""Ctrl-C that reaches long numerical work.

CasADi calls Python callbacks from native code and swallows an exception raised in them:
a KeyboardInterrupt raised inside IPOPT's constraint evaluation ends that evaluation,
and IPOPT carries on. So the signal handler also sets :data:`requested`, and the long
loops (IPOPT's iterations, the start scan, the adversarial rounds) look at it through
:func:`check`. It is process-wide because a signal is.
"""

from __future__ import annotations

import threading

__all__ = ["requested", "check", "request", "clear"]

requested = threading.Event()


def request() -> None:
    requested.set()


def clear() -> None:
    requested.clear()


def check() -> None:
    """Raise KeyboardInterrupt when an interruption was requested."""
    if requested.is_set():
        raise KeyboardInterrupt
