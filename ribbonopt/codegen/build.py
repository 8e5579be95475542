"""Compile an exported package on the host and drive it through ctypes.

Used by the tests (C against the Python twin), the benchmark and the simulator's
compiled back end. Compiles with argument lists, never shell strings.
"""

from __future__ import annotations

import ctypes
import hashlib
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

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
    """Build ribbonopt_ctrl.c + ribbonopt_host.c into a shared library; cached by content."""
    key = hashlib.sha256(("\0".join(files[k] for k in ("ribbonopt_ctrl.h", "ribbonopt_ctrl.c", "ribbonopt_host.c"))
                          + repr((use_float, tuple(extra_flags), opt))).encode()).hexdigest()[:16]
    base = Path(cache_dir or Path(tempfile.gettempdir()) / "ribbonopt-build")
    out = base / f"libro_{key}.so"
    if out.exists():
        return out
    base.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="build-", dir=base))
    for k in ("ribbonopt_ctrl.h", "ribbonopt_ctrl.c", "ribbonopt_host.c"):
        (work / k).write_text(files[k])
    flags = [*STRICT_FLAGS, opt, "-fPIC", "-shared", *(["-DRIBBONOPT_USE_FLOAT", "-Wconversion"] if use_float else []),
             *extra_flags]
    tmp = work / out.name
    run = subprocess.run([compiler(), *flags, str(work / "ribbonopt_ctrl.c"), str(work / "ribbonopt_host.c"),
                          "-o", str(tmp), "-lm"], capture_output=True, text=True)
    if run.returncode != 0:
        raise CompileError(f"compiling the controller failed:\n{run.stderr}")
    tmp.replace(out)
    shutil.rmtree(work, ignore_errors=True)
    return out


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
