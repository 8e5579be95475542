"""Helpers shared by the CLI commands: output folders, JSON to stdout, tables."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from ribbonopt.errors import ProblemError
from ribbonopt.io.atomic import jsonable

__all__ = ["add_common", "add_verbose", "results_dir", "results_path", "problem_results", "claim_results", "study_design_hint", "stage_line", "emit_json", "console", "number_in"]


def add_verbose(p) -> None:
    """``-v`` after the command as well as before it (SUPPRESS: not given here keeps the top level's)."""
    import argparse

    p.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                   help="log progress of the solvers (also before the command)")
    p.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                   help="no progress display and no warnings; results and errors still print (also before the command)")


def add_common(p) -> None:
    add_verbose(p)
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.add_argument("--results", default="results", metavar="DIR",
                   help="folder under which results/<problem>/ is written (default: results)")


def add_figure_format(p) -> None:
    """``--figure-format``, on every command that draws figures (:func:`figures_arg` reads it)."""
    from ribbonopt.io.atomic import FIGURE_FORMATS

    p.add_argument("--figure-format", choices=FIGURE_FORMATS, default="png",
                   help="the figures' format: png (default), svg (vector; both embedded in the reports) or pdf "
                        "(vector, for print; the reports link the files)")


def figures_arg(args):
    """What a stage's ``figures`` takes: False under ``--no-figures``, else the ``--figure-format``."""
    return False if getattr(args, "no_figures", False) else args.figure_format


def results_path(args, problem_name: str) -> Path:
    """results/<problem> as a path, checked but not created (a stage creates what it writes,
    so a stage that fails on its input leaves no empty folder)."""
    if not str(args.results).strip():
        raise ProblemError("--results '' names no folder; give one (default: results)")
    out = Path(args.results) / problem_name
    first = out
    while not first.exists() and first != first.parent:
        first = first.parent  # the nearest folder that exists: the stage creates the rest
    if not first.is_dir():
        raise ProblemError(f"cannot create output folder {out}: {first} is a file, not a folder")
    if not os.access(first, os.W_OK | os.X_OK):
        raise ProblemError(f"cannot create output folder {out}: {first} is not writable")
    return out


def problem_results(args, problem) -> Path:
    """results/<problem.name> (:func:`results_path`), refused when it belongs to another
    problem file of the same name; the folder is recorded as this problem's once the
    command has run (ribbonopt.io.results_owner, by :func:`claim_results`)."""
    from ribbonopt.io.results_owner import check_owner

    out = results_path(args, problem.name)
    check_owner(out, problem.name, problem.source_file)
    claims = getattr(args, "_results_claims", None)
    if claims is None:
        claims = []
        setattr(args, "_results_claims", claims)
    claims.append((out, problem.name, problem.source_file))
    return out


def study_design_hint(results_base, problem) -> str:
    """A sentence pointing at the study's design of ``problem``, if a study made one ('' if not)."""
    from ribbonopt.study.pipeline import design_name

    f = Path(results_base) / problem.name / "study" / f"{problem.name}.design.toml"
    if not f.is_file():
        return ""
    return (f"; the study's design (the identified bridge) is {f}, tuned in "
            f"{Path(results_base) / design_name(problem.name)}: give that file to use it")


def claim_results(args) -> None:
    """Record every folder :func:`problem_results` handed out as its problem's (after the command ran)."""
    from ribbonopt.io.results_owner import claim

    for folder, name, source in getattr(args, "_results_claims", None) or ():
        claim(folder, name, source)


def results_dir(args, problem_name: str) -> Path:
    """:func:`results_path`, created."""
    out = results_path(args, problem_name)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ProblemError(f"cannot create output folder {out}: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise ProblemError(f"output folder {out} is not writable")
    return out


def stage_line(args, command: str, k: int, n: int, stage: str) -> None:
    """One line per stage on stderr when it is not a terminal (a pipe, a log file, CI), where
    no progress bar is drawn and a long command would otherwise say nothing for a minute."""
    if progress_off(args) or sys.stderr.isatty():
        return
    print(f"{command}: stage {k} of {n}: {stage}", file=sys.stderr, flush=True)


def emit_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, default=jsonable)
    sys.stdout.write("\n")


def console():
    from rich.console import Console

    return Console(stderr=False, highlight=False, width=None if sys.stdout.isatty() else 140)


def progress_console():
    """Where progress is drawn: stderr, so stdout holds results only (and --json parses)."""
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def progress_off(args) -> bool:
    return bool(getattr(args, "json", False) or getattr(args, "quiet", False))


def number_in(lo: float, hi: float, *, integer: bool = False, lo_open: bool = False):
    """An argparse ``type``: a finite number (an integer if asked) in [lo, hi] (or (lo, hi]),
    so '--seed -1' or '--nominal-length-m inf' is a one-line usage error, not a traceback."""
    import argparse
    import math

    def parse(text: str):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        ok = math.isfinite(v) and (lo < v if lo_open else lo <= v) and v <= hi
        if not ok:
            fmt = (lambda x: str(int(x))) if integer else (lambda x: f"{x:g}")
            raise argparse.ArgumentTypeError(
                f"{text!r} is outside the allowed range {'(' if lo_open else '['}{fmt(lo)}, {fmt(hi)}]")
        return v

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in its message
    return parse
