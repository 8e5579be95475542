"""``ribbonopt export PROBLEM.toml``: the C controller package for the real-time target."""

from __future__ import annotations

import logging
from pathlib import Path

from ribbonopt.cli.common import add_common, console, emit_json, problem_results, results_path, progress_console, progress_off
from ribbonopt.codegen.targets import TARGETS as TARGET_NAMES

log = logging.getLogger("ribbonopt.export")

__all__ = ["register", "load_controller_choice"]


def register(sub) -> None:
    p = sub.add_parser("export", help="write the controller as a self-contained C99 package")
    p.add_argument("problem")
    p.add_argument("--tuning", metavar="JSON", help="tuning result (default: results/<problem>/tuning.json)")
    p.add_argument("--passive", action="store_true", help="no vibration feedback: a controller that only holds the pre-tension")
    p.add_argument("--out", metavar="DIR", help="output folder (default: results/<problem>/controller)")
    p.add_argument("--no-compile-check", action="store_true", help="skip compiling the package once after writing it")
    p.add_argument("--require-compile", action="store_true",
                   help="refuse to export without a C compiler (default: export with a warning, unchecked)")
    p.add_argument("--target", default="host", choices=tuple(TARGET_NAMES),
                   help="what the package is for: host (double), or a Cortex-M with a single-precision FPU "
                        "(float, 16-bit delay line, cross-compile settings, a bare-metal replay harness, and the "
                        "code size, stack and instructions per step measured with arm-none-eabi-gcc and QEMU)")
    p.add_argument("--delay-line", choices=("real", "q15"),
                   help="how the delay line stores samples (default: real on the host, q15 on Cortex-M: half the "
                        "memory, a stated bound on the force error)")
    p.add_argument("--check", action="store_true",
                   help="write nothing: check the package in --out against its manifest and against what this "
                        "problem and tuning generate (exit 2 naming the first file that differs)")
    add_common(p)
    p.set_defaults(run=run)


def load_controller_choice(problem, tuning_path: str | None, results_base: str, show_progress: bool = True):
    """(Controller, sha256 of the tuning file) from an explicit or the default tuning.json,
    its content checked and its closed loop rebuilt and compared (:mod:`ribbonopt.codegen.verify`)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from ribbonopt.codegen.verify import load_verified_controller
    from ribbonopt.control.controller import TUNING_FILE
    from ribbonopt.errors import ProblemError

    path = Path(tuning_path) if tuning_path else Path(results_base) / problem.name / TUNING_FILE
    if not path.exists() and not tuning_path:
        from ribbonopt.cli.common import study_design_hint

        raise ProblemError(f"tuning file not found; run 'ribbonopt tune {problem.source_file}' first, or pass --tuning "
                           f"or --passive{study_design_hint(results_base, problem)}", file=str(path))
    with Progress(TextColumn("re-verifying the design scenarios"), BarColumn(), MofNCompleteColumn(),
                  console=progress_console(), transient=True, disable=not show_progress) as prog:
        task = prog.add_task("", total=None)
        return load_verified_controller(problem, path, progress=lambda i, n: prog.update(task, completed=i, total=n))


def run(args) -> int:
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.stages.export import write_export

    problem = load_problem(args.problem)
    if problem.inertial is None:  # before the tuning file is looked for: the kind is the reason
        problem.require_plate_chain("the C export")
    out = Path(args.out) if args.out else problem_results(args, problem) / "controller"
    choice, tsha = (None, None) if args.passive else load_controller_choice(problem, args.tuning, args.results, not progress_off(args))
    if args.check:
        return _check(args, out, problem, choice, tsha)
    from ribbonopt.codegen.targets import target_named

    target = target_named(args.target)
    compile_check = not args.no_compile_check
    if compile_check:
        from ribbonopt.codegen.build import NO_COMPILER_HINT, find_compiler
        from ribbonopt.codegen.firmware import TOOLCHAIN_HINT, cross_tools
        from ribbonopt.errors import ProblemError

        if target.embedded:
            missing = None if cross_tools(target) is not None else \
                f"no {target.compiler} for the {target.name} build ({TOOLCHAIN_HINT})"
        else:
            missing = None if find_compiler() is not None else f"no C compiler ({NO_COMPILER_HINT})"
        if missing:
            if args.require_compile:
                raise ProblemError(f"{missing}: --require-compile asks for the compile check", key="--require-compile")
            log.warning("%s: the package is written without its compile check", missing)
            compile_check = None
    res = write_export(problem, out, choice, tsha, compile_check=bool(compile_check), target=target.name,
                       ring_format=args.delay_line)
    written = [out / name for name in res.files]
    summary = {"out": str(out), "files": [p.name for p in written], "state_bytes_double": res.manifest["state_bytes_double"],
               "compile_check": {True: "passed", False: "not asked", None: "skipped: no C compiler"}[compile_check],
               "state_bytes_float": res.manifest["state_bytes_float"], "ring_length": res.config.ring_length,
               "problem_sha256": res.manifest["problem_sha256"], "tuning_sha256": tsha,
               "target": res.manifest["target"], "delay_line": res.manifest["delay_line"]}
    if args.json:
        emit_json(summary)
        return 0
    con = console()
    if choice is None:
        kind = "passive (pre-tension only)"
    elif len(choice.channels) > 1:
        kind = f"{len(choice.channels)} channels, " + "; ".join(
            f"mode {c.mode}: {c.params.variant}, {c.params.gains_Ns_per_m[0]:.0f} N s/m, {1e3 * c.params.delay_s:.1f} ms"
            for c in choice.channels)
    else:
        kind = (f"{choice.params.variant} feedback, gain {choice.params.gains_Ns_per_m[0]:.0f} N s/m, delay "
                f"{1e3 * choice.params.delay_s:.1f} ms")
    con.print(f"[bold]C controller[/bold] for {problem.name}: {kind}")
    con.print(f"state {res.manifest['state_bytes_double']} B (double), {res.manifest['state_bytes_float']} B (float); "
              f"delay line {res.config.ring_length} samples")
    fig = res.manifest["target"]["figures"]
    if fig:
        ins = fig["instructions_per_step"]
        con.print(f"{target.name}: controller .text {fig['text_bytes']} B, .data {fig['data_bytes']} B, .bss "
                  f"{fig['bss_bytes']} B; ro_step stack {fig['ro_step_stack_bytes']} B static"
                  + ("" if ins is None else f", {fig['measured_stack_bytes']} B measured; state {fig['state_bytes']} B; "
                     f"{ins['mean']:.0f} instructions per step ({ins['max']:.0f} at most) in QEMU {ins['qemu_machine']}"))
    con.print(f"wrote {len(written)} files to {out}")
    return 0


def _check(args, out: Path, problem, choice, tsha) -> int:
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.codegen.manifest import load_manifest
    from ribbonopt.codegen.package import check_package

    # the package says what it was exported for; its measured figures are taken as recorded
    # (the manifest's hashes cover the files; figures are re-measured only by exporting)
    m = load_manifest(out)
    tgt = m.get("target") or {}
    res = export_controller(problem, choice, tsha, target=tgt.get("name", "host"),
                            ring_format=(m.get("delay_line") or {}).get("format", "real"), figures=tgt.get("figures"))

    chk = check_package(out, res.files)
    summary = {"package": str(out), "files_checked": list(chk.files), "matches_manifest": True,
               "matches_design": True, "problem_sha256": chk.manifest.get("problem_sha256"),
               "tuning_sha256": chk.manifest.get("tuning_sha256")}
    if args.json:
        emit_json(summary)
    else:
        console().print(f"{out}: {len(chk.files)} files match manifest.json and what this problem and tuning generate")
    return 0
