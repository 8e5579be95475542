"""Write the CLI reference (docs/cli.md) from the argument parser: ``python -m ribbonopt.cli.reference``."""

from __future__ import annotations

import argparse
import sys

from ribbonopt.cli.main import build_parser

__all__ = ["cli_reference", "EXIT_STATUSES"]

#: Every exit status of every command (ribbonopt.cli.main sets them); a test holds each
#: to a run that ends with it.
EXIT_STATUSES = (
    "Exit statuses, the same for every command:",
    "",
    "| status | meaning |",
    "|---|---|",
    "| 0 | done, and every design goal met. |",
    "| 1 | a design goal was not met, after everything was written: `study` and `simulate` when a load case of the "
    "design code misses the comfort goal (`[study] comfort_goal`, default the code's own requirement) or the actuator "
    "went beyond its force, pressure or stroke limit (the line on stderr names each case and why); `tune` when no "
    "design beats the open loop; `identify` when a mode in `damping_modes` could not be estimated; `sweep` when a "
    "case failed. |",
    "| 2 | bad input: one line naming the file, the key, the value and what is allowed; nothing is written. |",
    "| 3 | an internal error (a defect of ribbonopt): one line on stderr, the traceback in a crash log under "
    "`~/.cache/ribbonopt/logs/` (run with `-v` to see it). |",
    "| 130 | interrupted (Ctrl-C): no file is left half-written; a study keeps the stages it finished, a sweep its "
    "finished rows. |",
)


def _subparsers(p: argparse.ArgumentParser):
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            return a
    return None


def _section(name: str, p: argparse.ArgumentParser, depth: int, summary: str = "") -> list[str]:
    out = [f"{'#' * depth} `ribbonopt {name}`", "", (summary or p.description or "").strip().capitalize() + ".", "", "```text",
           p.format_usage().replace("usage: ", "").strip(), "```", ""]
    rows = []
    for a in p._actions:
        if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        flags = ", ".join(a.option_strings) or a.dest
        text = (a.help or ("problem file (TOML)" if a.dest == "problem" else a.dest)).replace("|", "/")
        default = ("" if a.default in (None, False, argparse.SUPPRESS, []) or "default" in text
                   else f" (default: {a.default})")
        choices = f" One of: {', '.join(map(str, a.choices))}." if a.choices else ""
        rows.append(f"| `{flags}` | {text}{default}.{choices} |".replace("..", "."))
    if rows:
        out += ["| argument | meaning |", "|---|---|", *rows, ""]
    sub = _subparsers(p)
    if sub is not None:
        helps = {a.dest: a.help for a in sub._choices_actions}
        for child, cp in sub.choices.items():
            out += _section(f"{name} {child}", cp, depth + 1, helps.get(child, ""))
    return out


def cli_reference() -> str:
    import os

    os.environ["COLUMNS"] = "100"  # argparse wraps usage to the terminal: fix it for a stable file
    root = build_parser()
    sub = _subparsers(root)
    out = ["# CLI reference", "", "Generated from the argument parser by `python -m ribbonopt.cli.reference > docs/cli.md`;",
           "a test fails when this file is out of date.", "",
           "`--json` prints the result as JSON; `--results DIR` chooses the folder under which",
           "`results/<problem>/` is written.", "", *EXIT_STATUSES, ""]
    helps = {a.dest: a.help for a in sub._choices_actions}
    for name, p in sub.choices.items():
        out += _section(name, p, 2, helps.get(name, ""))
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    sys.stdout.write(cli_reference())
