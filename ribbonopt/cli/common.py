"""Helpers shared by the CLI commands: output folders, JSON to stdout, tables."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from ribbonopt.errors import ProblemError
from ribbonopt.io.atomic import _jsonable

__all__ = ["add_common", "results_dir", "emit_json", "console"]


def add_common(p) -> None:
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.add_argument("--results", default="results", metavar="DIR",
                   help="folder under which results/<problem>/ is written (default: results)")


def results_dir(args, problem_name: str) -> Path:
    base = Path(args.results)
    out = base / problem_name
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ProblemError(f"cannot create output folder {out}: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise ProblemError(f"output folder {out} is not writable")
    return out


def emit_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=2, default=_jsonable)
    sys.stdout.write("\n")


def console():
    from rich.console import Console

    return Console(stderr=False, highlight=False, width=None if sys.stdout.isatty() else 140)
