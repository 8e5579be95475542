"""Compile an exported package on the host and drive it through ctypes.

Used by the tests (C against the Python twin), the benchmark and the simulator's
compiled back end. Compiles with argument lists, never shell strings.
"""

from __future__ import annotations

import ctypes
import logging
import os
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ribbonopt.io.build_cache import cached_library

log = logging.getLogger(__name__)

__all__ = ["CompileError", "NoCompilerError", "Compiler", "find_compiler", "compile_shared", "HostController",
           "compiler", "STRICT_FLAGS", "NO_COMPILER_HINT"]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-ffp-contract=off")
#: Searched in this order when $CC is not set.
COMPILER_NAMES = ("cc", "gcc", "clang")
NO_COMPILER_HINT = "set $CC, or install cc, gcc or clang (Debian/Ubuntu: apt-get install gcc)"


class CompileError(RuntimeError):
    pass


class NoCompilerError(CompileError):
    """No C compiler on this machine: callers fall back (simulate) or skip (export)."""


@dataclass(frozen=True)
class Compiler:
    argv: tuple[str, ...]  # the executable (resolved) and any arguments $CC carries, e.g. ccache gcc
    found_as: str  # "$CC" or the name found on PATH


def find_compiler(environ=None) -> Compiler | None:
    """$CC (split like a command line, never run through a shell), else the first of cc,
    gcc, clang on PATH; None when there is none. A $CC that names nothing runnable is
    warned about once and passed over, so a stale setting does not stop the work."""
    env = os.environ if environ is None else environ
    raw = env.get("CC", "").strip()
    if raw:
        try:
            argv = shlex.split(raw)
        except ValueError as exc:
            argv, why = [], f"is not a command line ({exc})"
        else:
            why = f"names {argv[0]!r}, which is not an executable on PATH" if argv else "is empty"
        exe = shutil.which(argv[0]) if argv else None
        if exe is not None:
            return Compiler((exe, *argv[1:]), "$CC")
        _warn_once(f"$CC = {raw!r} {why}; looking for {', '.join(COMPILER_NAMES)} instead")
    for name in COMPILER_NAMES:
        exe = shutil.which(name)
        if exe:
            return Compiler((exe,), name)
    return None


_WARNED: set[str] = set()


def _warn_once(message: str) -> None:
    if message not in _WARNED:
        _WARNED.add(message)
        log.warning("%s", message)


def compiler() -> tuple[str, ...]:
    """The C compiler's argv prefix; :class:`NoCompilerError` when there is none."""
    c = find_compiler()
    if c is None:
        raise NoCompilerError(f"no C compiler: {NO_COMPILER_HINT}")
    return c.argv


def compile_shared(files: dict[str, str], *, use_float: bool = False, extra_flags=(), cache_dir: Path | None = None,
                   opt: str = "-O2") -> Path:
    """Build ribbonopt_ctrl.c + ribbonopt_host.c into a shared library, kept in the
    private verified cache (:mod:`ribbonopt.io.build_cache`)."""
    cc = compiler()
    flags = [*STRICT_FLAGS, opt, "-fPIC", "-shared", *(["-DRIBBONOPT_USE_FLOAT", "-Wconversion"] if use_float else []),
             *extra_flags]
    sources = {k: files[k] for k in ("ribbonopt_ctrl.h", "ribbonopt_ctrl.c", "ribbonopt_host.c")}

    def build(work: Path, out: Path) -> None:
        run = subprocess.run([*cc, *flags, str(work / "ribbonopt_ctrl.c"), str(work / "ribbonopt_host.c"),
                              "-o", str(out), "-lm"], capture_output=True, text=True)
        if run.returncode != 0:
            raise CompileError(f"compiling the controller failed:\n{run.stderr}")

    return cached_library("libro", sources, build, cc=cc, flags=flags, root=cache_dir)


class HostController:
    """One C controller instance (its state in a Python-owned buffer)."""

    def __init__(self, lib_path: Path, n_sensors: int, n_muscles: int):
        self.lib = ctypes.CDLL(str(lib_path))
        self.lib.ro_host_state_size.restype = ctypes.c_size_t
        self.S, self.M = n_sensors, n_muscles
        self.state = ctypes.create_string_buffer(self.lib.ro_host_state_size())
        d = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
        u = np.ctypeslib.ndpointer(np.uint32, flags="C_CONTIGUOUS")
        self.lib.ro_host_run.argtypes = [ctypes.c_void_p, ctypes.c_int64, u, d, d, d, d, d, d, u]
        self.lib.ro_host_run.restype = None
        self.init_status = self.lib.ro_host_init(self.state)

    @property
    def state_bytes(self) -> int:
        return int(self.lib.ro_host_state_size())

    def run_inertial(self, tick, acc, n_actuators: int):
        """A package for inertial actuators: (n,), (n, S) → command (n, A), current (n, A), status (n,)."""
        n = len(tick)
        d = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
        u = np.ctypeslib.ndpointer(np.uint32, flags="C_CONTIGUOUS")
        self.lib.ro_host_run.argtypes = [ctypes.c_void_p, ctypes.c_int64, u, d, d, d, u]
        cmd, cur = np.empty((n, n_actuators)), np.empty((n, n_actuators))
        status = np.empty(n, np.uint32)
        self.lib.ro_host_run(ctypes.addressof(self.state), n, np.ascontiguousarray(tick, np.uint32),
                             np.ascontiguousarray(np.asarray(acc, np.float64).reshape(n, self.S)), cmd, cur, status)
        return cmd, cur, status

    def run(self, tick, acc, force, pressure, kappa):
        """Arrays of shape (n,), (n, S), (n, M) ×3 → spool (n, M), ref (n, M), status (n,)."""
        n = len(tick)
        c = lambda a, w: np.ascontiguousarray(np.asarray(a, np.float64).reshape(n, w))
        spool, ref = np.empty((n, self.M)), np.empty((n, self.M))
        status = np.empty(n, np.uint32)
        self.lib.ro_host_run(ctypes.addressof(self.state), n, np.ascontiguousarray(tick, np.uint32),
                             c(acc, self.S), c(force, self.M), c(pressure, self.M), c(kappa, self.M),
                             spool, ref, status)
        return spool, ref, status
