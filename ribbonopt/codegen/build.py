"""Compile an exported package on the host and drive it through ctypes.

Used by the tests (C against the Python twin), the benchmark and the simulator's
compiled back end. Compiles with argument lists, never shell strings.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np

from ribbonopt.io.build_cache import cached_library

__all__ = ["CompileError", "compile_shared", "HostController", "compiler", "STRICT_FLAGS"]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-ffp-contract=off")


class CompileError(RuntimeError):
    pass


def compiler() -> str:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise CompileError("no C compiler (gcc or cc) on PATH")
    return cc


def compile_shared(files: dict[str, str], *, use_float: bool = False, extra_flags=(), cache_dir: Path | None = None,
                   opt: str = "-O2") -> Path:
    """Build ribbonopt_ctrl.c + ribbonopt_host.c into a shared library, kept in the
    private verified cache (:mod:`ribbonopt.io.build_cache`)."""
    cc = compiler()
    flags = [*STRICT_FLAGS, opt, "-fPIC", "-shared", *(["-DRIBBONOPT_USE_FLOAT", "-Wconversion"] if use_float else []),
             *extra_flags]
    sources = {k: files[k] for k in ("ribbonopt_ctrl.h", "ribbonopt_ctrl.c", "ribbonopt_host.c")}

    def build(work: Path, out: Path) -> None:
        run = subprocess.run([cc, *flags, str(work / "ribbonopt_ctrl.c"), str(work / "ribbonopt_host.c"),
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
