"""``ribbonopt export PROBLEM.toml``: the C controller package for the real-time target."""

from __future__ import annotations

import logging
from pathlib import Path

from ribbonopt.cli.common import add_common, console, emit_json, results_path, progress_console, progress_off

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
    p.add_argument("--check", action="store_true",
                   help="write nothing: check the package in --out against its manifest and against what this "
                        "problem and tuning generate (exit 2 naming the first file that differs)")
    add_common(p)
    p.set_defaults(run=run)


def load_controller_choice(problem, tuning_path: str | None, results_base: str, show_progress: bool = True):
    """(ControllerChoice, sha256 of the tuning file) from an explicit or the default tuning.json,
    its content checked and its closed loop rebuilt and compared (:mod:`ribbonopt.codegen.verify`)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from ribbonopt.codegen.verify import load_verified_controller
    from ribbonopt.control.tuned_controller import TUNING_FILE
    from ribbonopt.errors import ProblemError

    path = Path(tuning_path) if tuning_path else Path(results_base) / problem.name / TUNING_FILE
    if not path.exists() and not tuning_path:
        raise ProblemError(f"tuning file not found; run 'ribbonopt tune {problem.source_file}' first, or pass --tuning "
                           "or --passive", file=str(path))
    with Progress(TextColumn("re-verifying the design scenarios"), BarColumn(), MofNCompleteColumn(),
                  console=progress_console(), transient=True, disable=not show_progress) as prog:
        task = prog.add_task("", total=None)
        return load_verified_controller(problem, path, progress=lambda i, n: prog.update(task, completed=i, total=n))


def run(args) -> int:
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.stages.export import write_export

    problem = load_problem(args.problem)
    choice, tsha = (None, None) if args.passive else load_controller_choice(problem, args.tuning, args.results, not progress_off(args))
    out = Path(args.out) if args.out else results_path(args, problem.name) / "controller"
    if args.check:
        return _check(args, out, export_controller(problem, choice, tsha))
    compile_check = not args.no_compile_check
    if compile_check:
        from ribbonopt.codegen.build import NO_COMPILER_HINT, find_compiler
        from ribbonopt.errors import ProblemError

        if find_compiler() is None:
            if args.require_compile:
                raise ProblemError(f"no C compiler for the compile check that --require-compile asks for; "
                                   f"{NO_COMPILER_HINT}", key="--require-compile")
            log.warning("no C compiler: the package is written without its compile check (%s)", NO_COMPILER_HINT)
            compile_check = None
    res = write_export(problem, out, choice, tsha, compile_check=bool(compile_check))
    written = [out / name for name in res.files]
    summary = {"out": str(out), "files": [p.name for p in written], "state_bytes_double": res.manifest["state_bytes_double"],
               "compile_check": {True: "passed", False: "not asked", None: "skipped: no C compiler"}[compile_check],
               "state_bytes_float": res.manifest["state_bytes_float"], "ring_length": res.config.ring_length,
               "problem_sha256": res.manifest["problem_sha256"], "tuning_sha256": tsha}
    if args.json:
        emit_json(summary)
        return 0
    con = console()
    kind = "passive (pre-tension only)" if choice is None else (
        f"{choice.params.variant} feedback, gain {choice.params.gains_Ns_per_m[0]:.0f} N s/m, delay {1e3 * choice.params.delay_s:.1f} ms")
    con.print(f"[bold]C controller[/bold] for {problem.name}: {kind}")
    con.print(f"state {res.manifest['state_bytes_double']} B (double), {res.manifest['state_bytes_float']} B (float); "
              f"delay line {res.config.ring_length} samples")
    con.print(f"wrote {len(written)} files to {out}")
    return 0


def _check(args, out: Path, res) -> int:
    from ribbonopt.codegen.package import check_package

    chk = check_package(out, res.files)
    summary = {"package": str(out), "files_checked": list(chk.files), "matches_manifest": True,
               "matches_design": True, "problem_sha256": chk.manifest.get("problem_sha256"),
               "tuning_sha256": chk.manifest.get("tuning_sha256")}
    if args.json:
        emit_json(summary)
    else:
        console().print(f"{out}: {len(chk.files)} files match manifest.json and what this problem and tuning generate")
    return 0
