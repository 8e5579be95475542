"""Run the closed loop: plant + sampled controller, sample by sample.

Two back ends with one behaviour: ``python`` (CasADi's virtual machine for the plant,
the Python twin for the controller) and ``c`` (the CasADi-generated plant and the
generated C controller in one compiled loop; the plant compiled once for every bridge
of a problem, with its constants an input (:mod:`ribbonopt.simulate.lift`), and cached). The tests hold them to
each other; the C one is what makes design studies affordable.
"""

from __future__ import annotations

import ctypes
import logging
import subprocess
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from ribbonopt.codegen.build import CompileError, compiler
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.io.build_cache import cached_library
from ribbonopt.simulate.plant import BridgePlant
from ribbonopt.threads import Background

__all__ = ["TimeSeries", "run_python", "CompiledLoop", "plant_library", "prebuild"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TimeSeries:
    t_s: np.ndarray  # (n,)
    y: np.ndarray  # (n, ny) plant outputs read at each sample (before noise)
    spool: np.ndarray  # (n, M)
    force_ref_N: np.ndarray  # (n, M)
    status: np.ndarray  # (n,) uint32
    x_final: np.ndarray
    acc_measured: np.ndarray  # (n, S) what the controller read (with noise)
    completed: bool = True  # False: the state stopped being finite; the series ends there


def _truncate(ts: TimeSeries, k: int) -> TimeSeries:
    if k >= ts.t_s.size:
        return ts
    return TimeSeries(ts.t_s[:k], ts.y[:k], ts.spool[:k], ts.force_ref_N[:k], ts.status[:k], ts.x_final,
                      ts.acc_measured[:k], False)


def run_python(plant: BridgePlant, twin: ControllerTwin | None, x0, load, noise: np.ndarray, tick0: int = 0) -> TimeSeries:
    n = load.force.shape[0]
    M = plant.n_muscles
    ny = plant.outputs.size1_out(0)
    x = np.asarray(x0, float).copy()
    Y, U, R = np.empty((n, ny)), np.zeros((n, M)), np.zeros((n, M))
    ST = np.zeros(n, np.uint32)
    u = np.zeros(M)
    sl = plant.y_slices()
    for k in range(n):
        fk, mk = load.force[k], load.m_ped_at(k)
        yv, *handed = plant.outputs(x, u, fk, mk)  # handed: the accelerations (and M's factor) the step reuses
        y = np.asarray(yv).ravel()
        Y[k] = y
        if twin is not None:
            o = twin.step(tick0 + k, y[sl["acc"]] + noise[k], y[sl["force"]], y[sl["pressure"]], y[sl["kappa"]])
            u = np.array(o.spool)
            U[k], R[k], ST[k] = u, o.force_ref_N, o.status
        x = np.asarray(plant.step_given_qdd(x, u, fk, mk, *handed)).ravel()
        if not np.isfinite(x).all():
            t = np.arange(n) * plant.sample_time_s
            return _truncate(TimeSeries(t, Y, U, R, ST, x, Y[:, sl["acc"]] + noise), k + 1)
    t = np.arange(n) * plant.sample_time_s
    return TimeSeries(t, Y, U, R, ST, x, Y[:, sl["acc"]] + noise)


#: the plant's fmax/fmin inline, with C99's answers but for the sign of a zero result:
#: without -ffinite-math-only the compiler calls libm for them, 7 % of the plant's time
_INLINE_MINMAX = """#include <math.h>
static inline double ro_fmax(double x, double y) { return (x > y || y != y) ? x : y; }
static inline double ro_fmin(double x, double y) { return (x < y || y != y) ? x : y; }
#define fmax ro_fmax
#define fmin ro_fmin
"""


#: -march=native is safe here: the cache key holds the CPU (ribbonopt.io.build_cache);
#: -fno-math-errno: sqrt inline, without a call kept for errno (the values are the same);
#: -fno-semantic-interposition: the generated helpers (sq, fmin, fmax) inline
_FLAGS = ("-O3", "-march=native", "-fPIC", "-shared", "-std=c99", "-ffp-contract=off", "-fno-math-errno",
          "-fno-semantic-interposition")


def plant_library(plant: BridgePlant, cache_dir: Path | None = None) -> Path:
    """The compiled plant of ``plant`` with its constants an input (:attr:`BridgePlant.lifted`):
    one library for every bridge whose plant lifts to the same functions (the vertices of
    the declared uncertainty, the damping matrices of the cases), kept by the build cache."""
    return cached_library(*_plant_recipe(plant), cc=compiler(), flags=_FLAGS, root=cache_dir)


def _plant_recipe(plant: BridgePlant) -> tuple:
    """(prefix, sources, build) of the plant's library."""
    cg = ca.CodeGenerator("plant.c", {"with_header": False})
    for fn in plant.lifted.functions:
        cg.add(fn)
    cc = compiler()

    def build(work: Path, out: Path) -> None:
        _compile(cc, [work / "plant.c"], out, "the simulator's plant")

    return "libplant", {"plant.c": _INLINE_MINMAX + cg.dump()}, build


def _loop_recipe(ctrl_files: dict[str, str]) -> tuple:
    """(prefix, sources, build) of a controller package's loop library (the driver with it)."""
    sources = {"sim_driver.c": resources.files("ribbonopt.simulate").joinpath("sim_driver.c").read_text(),
               "ribbonopt_ctrl.c": ctrl_files["ribbonopt_ctrl.c"], "ribbonopt_ctrl.h": ctrl_files["ribbonopt_ctrl.h"]}
    cc = compiler()

    def build(work: Path, out: Path) -> None:
        _compile(cc, [work / "sim_driver.c", work / "ribbonopt_ctrl.c"], out, "the closed loop")

    return "libsimloop", sources, build


def prebuild(plant: BridgePlant, packages, cache_dir: Path | None = None) -> Background:
    """Start compiling ``plant``'s library and the loops of ``packages`` (controller
    packages' files) into the build cache on a thread of their own, for the simulations
    a later stage runs: the sources are generated here (CasADi stays on the calling
    thread), only the compilers run beside the caller's work. Its result is None; a
    failure is left for the stage that needs the libraries to meet and report."""
    recipes = [_plant_recipe(plant)] + [_loop_recipe(files) for files in packages]
    cc = compiler()

    def build_all() -> None:
        for prefix, sources, build in recipes:
            try:
                cached_library(prefix, sources, build, cc=cc, flags=_FLAGS, root=cache_dir)
            except (CompileError, OSError) as exc:
                log.debug("building %s ahead failed (%s); the simulation builds it", prefix, exc)

    return Background(build_all)


def _compile(cc, sources: list[Path], out: Path, what: str) -> None:
    r = subprocess.run([*cc, *_FLAGS, *map(str, sources), "-o", str(out), "-lm"], capture_output=True, text=True)
    if r.returncode != 0:
        raise CompileError(f"compiling {what} failed:\n{r.stderr[-3000:]}")


class CompiledLoop:
    """The compiled closed loop of one plant's lifted functions and one controller
    package: the plant's library (:func:`plant_library`, shared by every bridge whose plant
    lifts alike) and the controller's with the driver; a bridge's constants are handed in
    at :meth:`run`."""

    def __init__(self, plant: BridgePlant, ctrl_files: dict[str, str], cache_dir: Path | None = None):
        """``plant``: its lifted functions are compiled; it is :meth:`run`'s default bridge."""
        self.plant = plant
        self.key = plant.lifted.key
        self.plant_lib = ctypes.CDLL(str(plant_library(plant, cache_dir)))
        lib = cached_library(*_loop_recipe(ctrl_files), cc=compiler(), flags=_FLAGS, root=cache_dir)
        self.lib = ctypes.CDLL(str(lib))
        self.lib.ro_sim_state_size.restype = ctypes.c_size_t
        d = np.ctypeslib.ndpointer(np.float64, flags="C_CONTIGUOUS")
        u32 = np.ctypeslib.ndpointer(np.uint32, flags="C_CONTIGUOUS")
        i64, fn = ctypes.c_int64, ctypes.c_void_p
        self.lib.ro_sim_run.argtypes = [ctypes.c_void_p, fn, fn, fn, fn, d, i64, i64, i64, i64, i64, i64, d, d, d, d, i64,
                                        d, d, d, u32]
        self.lib.ro_sim_run.restype = ctypes.c_int
        self._plant_fns = [ctypes.cast(getattr(self.plant_lib, name), ctypes.c_void_p) for name in
                           ("plant_outputs", "plant_outputs_work", "plant_step_qdd", "plant_step_qdd_work")]

    def new_state(self):
        st = ctypes.create_string_buffer(self.lib.ro_sim_state_size())
        self.lib.ro_sim_init(st)
        return st

    def run(self, x0, load, noise: np.ndarray, state=None, tick0: int = 0, plant: BridgePlant | None = None) -> TimeSeries:
        """``plant``: the bridge to run (by default the loop's own), one whose plant lifts to
        the loop's functions (:attr:`key`)."""
        pl = self.plant if plant is None else plant
        if pl.lifted.key != self.key:
            raise ValueError("this plant lifts to other functions than the compiled loop's: it needs a loop of its own")
        par = np.ascontiguousarray(pl.lifted.constants, float)
        n = load.force.shape[0]
        ny = pl.lifted.functions[1].size1_out(0)
        st = state if state is not None else self.new_state()
        x = np.ascontiguousarray(np.asarray(x0, float).copy())
        F = np.ascontiguousarray(load.force, float)
        mp = np.ascontiguousarray(load.m_ped, float)
        nz = np.ascontiguousarray(np.asarray(noise, float).reshape(n, pl.n_sensors))
        Y, U, R = np.empty((n, ny)), np.empty((n, pl.n_muscles)), np.empty((n, pl.n_muscles))
        ST = np.empty(n, np.uint32)
        rc = self.lib.ro_sim_run(ctypes.addressof(st), *self._plant_fns, par, n, x.size, F.shape[1], mp.shape[1], ny,
                                 mp.shape[0], x, F, mp, nz, tick0, Y, U, R, ST)
        if rc < 0:
            raise MemoryError("the compiled loop could not allocate its work arrays")
        t = np.arange(n) * pl.sample_time_s
        return _truncate(TimeSeries(t, Y, U, R, ST, x, Y[:, :pl.n_sensors] + nz), rc)
