"""The controller on an embedded target: cross-compiled with the package's own flags,
measured (code size, stack, state, double-precision operations), and run in QEMU on a
recorded sensor sequence through the bare-metal replay harness of the package.

Every tool is run with an argument list, never through a shell; the tools are found on
PATH (``arm-none-eabi-gcc``, ``-size``, ``-objdump``; ``qemu-system-arm``). Without them,
:func:`cross_tools` / :func:`find_qemu` give None and callers skip with a clear reason.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ribbonopt.codegen.targets import Target

__all__ = ["CrossTools", "cross_tools", "find_qemu", "FirmwareBuild", "build_firmware", "ReplayRun", "run_replay",
           "double_operations", "stack_from_callgraph", "replay_record_dtype", "design_replay_inputs",
           "run_replay_inertial", "design_replay_accelerations",
           "target_figures", "ICOUNT_SHIFT", "TOOLCHAIN_HINT", "QEMU_HINT"]

TOOLCHAIN_HINT = "install the Arm GNU toolchain (Debian/Ubuntu: apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"
QEMU_HINT = "install QEMU (Debian/Ubuntu: apt-get install qemu-system-arm)"
#: QEMU runs deterministically with each instruction taking 2**ICOUNT_SHIFT ns of
#: virtual time; SysTick counts the board's 25 MHz clock, so one instruction is 3.2
#: ticks (the harness calibrates this against a loop of known length).
ICOUNT_SHIFT = 7
#: the controller's object file and the harness's image
_OBJ, _ELF = "ribbonopt_ctrl.o", "replay.elf"


@dataclass(frozen=True)
class CrossTools:
    gcc: str
    size: str
    objdump: str
    version: str


def cross_tools(target: Target) -> CrossTools | None:
    """The target's compiler, size and objdump on PATH, or None."""
    prefix = target.compiler.removesuffix("gcc")
    found = [shutil.which(target.compiler), shutil.which(prefix + "size"), shutil.which(prefix + "objdump")]
    if not all(found):
        return None
    run = subprocess.run([found[0], "--version"], capture_output=True, text=True)
    return CrossTools(*found, run.stdout.splitlines()[0].strip() if run.returncode == 0 and run.stdout else "?")


def find_qemu() -> str | None:
    return shutil.which("qemu-system-arm")


@dataclass(frozen=True)
class FirmwareBuild:
    folder: Path  # holds ribbonopt_ctrl.o, replay.elf, the .su and .ci files
    text_bytes: int  # of the controller's object (ribbonopt_ctrl.o)
    data_bytes: int
    bss_bytes: int
    image_text_bytes: int  # of the replay image (controller, harness and the libm/libc it pulls in)
    ro_step_frame_bytes: int  # ro_step's own frame (-fstack-usage)
    ro_step_stack_bytes: int  # the deepest chain of frames from ro_step within the controller's code
    library_callees: tuple[str, ...]  # functions ro_step calls outside the controller (their frames not known statically)
    double_operations: tuple[str, ...]  # double-precision instructions or calls found in the controller's object


def _run(argv, cwd) -> str:
    res = subprocess.run(argv, cwd=cwd, capture_output=True, text=True)
    if res.returncode != 0:
        from ribbonopt.codegen.build import CompileError

        raise CompileError(f"{Path(argv[0]).name} failed:\n{res.stderr or res.stdout}")
    return res.stdout


_DOUBLE_CALL = re.compile(r"<(__aeabi_(d\w+|f2d|i2d|ui2d|l2d|ul2d)|__\w+df\d?|__extendsfdf2|__truncdfsf2)>")


def double_operations(disassembly: str) -> tuple[str, ...]:
    """Lines of ``objdump -dr`` output that compute in double precision: an FPU instruction
    on .f64 data, or a call or relocation to a soft-float double routine. Saving and
    restoring d registers (vpush/vpop {d8}) moves bits, not doubles, and is not counted."""
    out = []
    for line in disassembly.splitlines():
        parts = line.split("\t")
        mnemonic = parts[2].strip() if len(parts) > 2 else ""
        if ".f64" in mnemonic or _DOUBLE_CALL.search(line):
            out.append(line.strip())
    return tuple(out)


def stack_from_callgraph(ci_text: str, root: str = "ro_step") -> tuple[int, int, tuple[str, ...]]:
    """(root's own frame, the deepest sum of frames along calls from root within the
    compilation unit, the external functions reached) from gcc's ``-fcallgraph-info=su``.
    The controller has no recursion (a test parses the source), so the graph is a DAG."""
    frame, edges, external = {}, {}, set()
    for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"([^}]*)\}', ci_text):
        title, label, rest = m.groups()
        size = re.search(r"\\n(\d+) bytes \((static|dynamic[^)]*)\)", label)
        name = title.split(":")[-1]
        if size:
            frame[name] = int(size.group(1))
        elif "ellipse" in rest:
            external.add(name)
    for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', ci_text):
        edges.setdefault(m.group(1).split(":")[-1], set()).add(m.group(2).split(":")[-1])
    reached: set[str] = set()

    def depth(fn: str) -> int:
        below = 0
        for callee in edges.get(fn, ()):
            if callee in frame:
                below = max(below, depth(callee))
            else:
                reached.add(callee)
        return frame[fn] + below

    total = depth(root)
    return frame[root], total, tuple(sorted(reached))


def build_firmware(files: dict[str, str], target: Target, tools: CrossTools, folder: Path | None = None) -> FirmwareBuild:
    """Compile the package's controller and replay harness for ``target`` with the flags
    its Makefile uses, in ``folder`` (default: a fresh temporary folder)."""
    work = Path(folder) if folder is not None else Path(tempfile.mkdtemp(prefix="ribbonopt-fw-"))
    work.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (work / name).write_text(text, encoding="utf-8")
    flags = list(target.cflags)
    _run([tools.gcc, *flags, "-fcallgraph-info=su", "-c", "ribbonopt_ctrl.c", "-o", _OBJ], work)
    for src in ("target_startup.c", "target_replay.c"):
        _run([tools.gcc, *flags, "-c", src, "-o", src.replace(".c", ".o")], work)
    _run([tools.gcc, *target.arch_flags, "-nostartfiles", "--specs=nano.specs", "-T", "target.ld", "-Wl,--gc-sections",
          "-Wl,-Map=replay.map", "target_startup.o", "target_replay.o", _OBJ, "-lm", "-lc", "-o", _ELF], work)
    sizes = {}
    for name in (_OBJ, _ELF):
        row = _run([tools.size, name], work).splitlines()[1].split()
        sizes[name] = tuple(int(v) for v in row[:3])
    own, deepest, libs = stack_from_callgraph((work / "ribbonopt_ctrl.ci").read_text())
    doubles = double_operations(_run([tools.objdump, "-dr", _OBJ], work))
    return FirmwareBuild(work, *sizes[_OBJ], sizes[_ELF][0], own, deepest, libs, doubles)


def replay_record_dtype(n_sensors: int, n_muscles: int, real=np.float32):
    return np.dtype([("tick", "<u4"), ("acc", real, (n_sensors,)), ("force", real, (n_muscles,)),
                     ("pressure", real, (n_muscles,)), ("contraction", real, (n_muscles,))])


@dataclass(frozen=True)
class ReplayRun:
    spool: np.ndarray  # (n, M), as the target computed it (inertial actuators: (n, 0))
    force_ref_N: np.ndarray
    status: np.ndarray  # (n,) uint32
    instructions: np.ndarray  # (n,) per ro_step call, from SysTick under QEMU's -icount
    stack_bytes: int  # deepest stack ro_step used (painted stack)
    state_bytes: int  # sizeof(ro_state) on the target
    ticks_per_instruction: float  # measured by the harness's calibration loop
    console: str
    #: inertial actuators: each one's coil force command and current, (n, A), as the target's
    #: float (kept as float32 so that a comparison with a float twin is bit for bit)
    command_N: np.ndarray | None = None
    current_A: np.ndarray | None = None


def run_replay(build: FirmwareBuild, target: Target, tick, acc, force, pressure, contraction,
               qemu: str, timeout_s: float = 600.0) -> ReplayRun:
    """Run ``replay.elf`` in QEMU (``target.qemu_machine``) on these readings (cast to the
    target's float) and read back what the controller answered."""
    n = len(tick)
    S, M = np.shape(acc)[1], np.shape(force)[1]
    rec = np.zeros(n, replay_record_dtype(S, M))
    rec["tick"], rec["acc"], rec["force"], rec["pressure"], rec["contraction"] = tick, acc, force, pressure, contraction
    out, stats = _replay(build, target, rec, S, M, M, qemu, timeout_s)
    return ReplayRun(out["a"].astype(np.float64), out["b"].astype(np.float64), out["status"].copy(),
                     out["ticks"] / stats[2], *stats)


def run_replay_inertial(build: FirmwareBuild, target: Target, tick, acc, n_actuators: int, qemu: str,
                        timeout_s: float = 600.0) -> ReplayRun:
    """:func:`run_replay` for a package of inertial actuators: the readings are the ticks
    and accelerations only; the run's ``command_N`` and ``current_A`` are the answers."""
    n = len(tick)
    S = np.shape(acc)[1]
    rec = np.zeros(n, np.dtype([("tick", "<u4"), ("acc", np.float32, (S,))]))
    rec["tick"], rec["acc"] = tick, acc
    out, stats = _replay(build, target, rec, S, 0, n_actuators, qemu, timeout_s)
    empty = np.zeros((n, 0))
    return ReplayRun(empty, empty, out["status"].copy(), out["ticks"] / stats[2], *stats,
                     command_N=out["a"].copy(), current_A=out["b"].copy())


def _replay(build: FirmwareBuild, target: Target, rec: np.ndarray, S: int, readings: int, outputs: int, qemu: str,
            timeout_s: float):
    """QEMU's run of the harness on ``rec`` (the records after the header): its output
    records (fields a, b, status, ticks) and (stack bytes, state bytes, ticks per
    instruction, console)."""
    n = len(rec)
    with tempfile.TemporaryDirectory(prefix="ribbonopt-replay-") as tmp:
        t = Path(tmp)
        with open(t / "replay_in.bin", "wb") as fh:
            fh.write(b"ROR1" + np.array([n, S, readings], "<u4").tobytes() + rec.tobytes())
        argv = [qemu, "-machine", target.qemu_machine, "-cpu", target.qemu_cpu, "-nographic", "-monitor", "none",
                "-serial", "none", "-semihosting-config", "enable=on,target=native",
                "-icount", f"shift={ICOUNT_SHIFT},align=off,sleep=off", "-kernel", str(build.folder / _ELF)]
        res = subprocess.run(argv, cwd=t, capture_output=True, text=True, timeout=timeout_s)
        if res.returncode != 0:
            raise RuntimeError(f"the replay failed in QEMU (exit {res.returncode}): {(res.stdout + res.stderr).strip()}")
        out = np.fromfile(t / "replay_out.bin", np.dtype([("a", "<f4", (outputs,)), ("b", "<f4", (outputs,)),
                                                         ("status", "<u4"), ("ticks", "<u4")]))
    console = (res.stdout + res.stderr).strip()  # QEMU writes the semihosting console to either
    m = re.search(r"ro_replay ok steps=(\d+) stack_bytes=(\d+) state_bytes=(\d+) calib_instructions=(\d+) "
                  r"calib_ticks=(\d+)", console)
    if m is None or int(m.group(1)) != n or len(out) != n:
        raise RuntimeError(f"the replay did not finish its {n} steps: {console}")
    per = int(m.group(5)) / int(m.group(4))
    return out, (int(m.group(2)), int(m.group(3)), per, console)


def design_replay_inputs(problem, n: int = 3000, seed: int = 0):
    """Readings a working bridge gives the controller: the model's mode-1 frequency as a
    decaying acceleration with sensor noise, the muscles at half their pair's pre-tension
    and the operating contraction, with the pressure the force map needs for that."""
    from ribbonopt.model.analysis import analyse_model

    rng = np.random.default_rng(seed)
    f1 = float(analyse_model(problem).modes.frequencies_hz[0])
    t = np.arange(n) * problem.muscle.control.sample_time_s
    env = np.exp(-0.3 * t)
    S, P = len(problem.sensors), len(problem.actuators)
    ms = problem.muscle
    kappa = ms.operating_contraction_pct
    acc = 0.8 * env[:, None] * np.sin(2 * np.pi * f1 * t)[:, None] * np.ones(S) + 0.02 * rng.standard_normal((n, S))
    F0 = np.repeat([0.5 * a.pretension_N for a in problem.actuators], 2)
    p_bar = np.array([ms.force_map.inverse(f, kappa, ms.muscle.max_pressure_bar).pressure_bar for f in F0])
    wave = env[:, None] * np.sin(2 * np.pi * f1 * t + 0.3)[:, None]
    F = F0 + 0.2 * F0 * wave + rng.standard_normal((n, 2 * P))
    pressure = (p_bar * 1e5 + ms.muscle.atmosphere_Pa) * (1 + 0.1 * wave) + 200 * rng.standard_normal((n, 2 * P))
    K = kappa + 0.4 * wave + 1e-3 * rng.standard_normal((n, 2 * P))
    return np.arange(n, dtype=np.uint32), acc, F, pressure, K


def design_replay_accelerations(problem, n: int = 3000, seed: int = 0):
    """The ticks and accelerations of a working bridge for a package of inertial
    actuators: the model's mode-1 frequency as a decaying acceleration with sensor noise
    (there are no muscle readings)."""
    from ribbonopt.model.analysis import analyse_model

    rng = np.random.default_rng(seed)
    f1 = float(analyse_model(problem).modes.frequencies_hz[0])
    t = np.arange(n) * problem.tuning.sample_time_s
    S = len(problem.sensors)
    acc = (0.8 * np.exp(-0.3 * t)[:, None] * np.sin(2 * np.pi * f1 * t)[:, None] * np.ones(S)
           + 0.02 * rng.standard_normal((n, S)))
    return np.arange(n, dtype=np.uint32), acc


def _design_run(b: FirmwareBuild, problem, target: Target, qemu: str, steps: int) -> ReplayRun:
    if problem.inertial is not None:
        return run_replay_inertial(b, target, *design_replay_accelerations(problem, steps),
                                   n_actuators=len(problem.actuators), qemu=qemu)
    return run_replay(b, target, *design_replay_inputs(problem, steps), qemu=qemu)


def target_figures(files: dict[str, str], problem, target: Target, tools: CrossTools, qemu: str | None,
                   steps: int = 3000) -> dict:
    """What a firmware engineer needs to know of the package on ``target``: sizes, state,
    stack (static and, with QEMU, measured) and instructions per step on a design replay.
    A double-precision operation in the controller's object is a generator defect."""
    with tempfile.TemporaryDirectory(prefix="ribbonopt-fw-") as tmp:
        b = build_firmware(files, target, tools, Path(tmp))
        if b.double_operations:
            raise RuntimeError(f"the {target.name} build of the controller computes in double precision: "
                               f"{b.double_operations[0]}")
        fig = {"compiler": tools.version, "text_bytes": b.text_bytes, "data_bytes": b.data_bytes,
               "bss_bytes": b.bss_bytes, "image_text_bytes": b.image_text_bytes,
               "ro_step_frame_bytes": b.ro_step_frame_bytes, "ro_step_stack_bytes": b.ro_step_stack_bytes,
               "library_callees": list(b.library_callees), "double_operations": 0,
               "state_bytes": None, "measured_stack_bytes": None, "instructions_per_step": None}
        if qemu is not None:
            run = _design_run(b, problem, target, qemu, steps)
            active = run.instructions[(run.status & 0x30) == 0]  # feedback on: not settling, not safe
            fig.update(state_bytes=run.state_bytes, measured_stack_bytes=run.stack_bytes,
                       instructions_per_step={"mean": float(np.mean(active if active.size else run.instructions)),
                                              "max": float(np.max(run.instructions)), "steps": steps,
                                              "qemu_machine": target.qemu_machine})
    return fig
