"""``ribbonopt`` command line: parse, load, call one stage, write, report.

Exit status: 0 success, 1 a design goal was not met, 2 bad input, 3 an internal error
(one line pointing to the saved traceback; ``-v`` prints it), 130 interrupted.
"""

from __future__ import annotations

import argparse
import logging
import sys

from ribbonopt.version import __version__
from ribbonopt.errors import DesignGoalError, ProblemError
from ribbonopt.io.atomic import OutputError

__all__ = ["main"]


def _commands():
    from ribbonopt.cli import (actuator_cmd, export_cmd, identify_cmd, model_cmd, simulate_cmd, study_cmd, sweep_cmd,
                               tune_cmd)

    return [model_cmd, identify_cmd, actuator_cmd, tune_cmd, simulate_cmd, export_cmd, study_cmd, sweep_cmd]


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own exit code is 2 already; one line, as for every bad input
        from ribbonopt.io.names import printable

        print(f"ribbonopt: error: {printable(message, 2000)} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="ribbonopt",
        description="Design active vibration control for stress ribbon footbridges.",
    )
    parser.add_argument("--version", action="version", version=f"ribbonopt {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress of the solvers")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display and no warnings")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for mod in _commands():
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    import os

    # the command line draws into files only; the library never switches a user's backend
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verbose and args.quiet:
        parser.error("-v and -q ask for opposite things; give one")
    handler = logging.StreamHandler()
    handler.setFormatter(_EscapingFormatter("%(levelname)s %(name)s: %(message)s"))
    logging.basicConfig(level=logging.INFO if args.verbose else logging.ERROR if args.quiet else logging.WARNING,
                        handlers=[handler])
    interrupted = []

    from ribbonopt import interrupt

    interrupt.clear()

    def on_sigint(signum, frame):
        interrupted.append(True)
        interrupt.request()  # for the loops inside native calls, which swallow the exception
        raise KeyboardInterrupt

    import signal

    # CasADi turns an interrupt inside a native call into an unrelated error; the flag
    # tells main that whatever was raised after Ctrl-C was the interruption
    previous = signal.signal(signal.SIGINT, on_sigint) if _main_thread() else None
    from ribbonopt.threads import limit_blas_threads

    try:
        with limit_blas_threads():
            rc = int(args.run(args) or 0)
            from ribbonopt.cli.common import claim_results

            claim_results(args)  # the folders it wrote are this problem file's now
            return rc
    except ProblemError as exc:
        print(f"ribbonopt: error: {_echo(exc)}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"ribbonopt: error: {_echo(exc)}", file=sys.stderr)
        return 2
    except DesignGoalError as exc:
        print(f"ribbonopt: design goal not met: {_echo(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"ribbonopt: interrupted; {_INTERRUPTED}", file=sys.stderr)
        return 130
    except Exception:
        if interrupted:
            print(f"ribbonopt: interrupted; {_INTERRUPTED}", file=sys.stderr)
            return 130
        if args.verbose:
            raise
        return _internal_error(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


#: What an interruption leaves: files are written atomically, and a study keeps the
#: stages it finished (its cache), a sweep the rows it finished.
_INTERRUPTED = "no file was left half-written (finished study stages and sweep rows are kept)"


class _EscapingFormatter(logging.Formatter):
    """Log lines as the terminal may show them: a file's or user's text in a message (a
    channel name, a path) cannot hide or reorder the line (io.names.escape_hidden)."""

    def format(self, record) -> str:
        from ribbonopt.io.names import escape_hidden

        return escape_hidden(super().format(record), keep="\n")  # a traceback keeps its lines


def _echo(exc) -> str:
    """A message for the terminal: whatever a file or the user put into it, without
    control characters (an escape sequence in a column header must not reach the terminal)."""
    from ribbonopt.io.names import printable

    return printable(exc, 2000)


def _internal_error(args) -> int:
    """A defect of ribbonopt, not of the input: the traceback goes to a log file, the
    terminal gets one line (with control characters of any echoed text removed)."""
    import os
    import tempfile
    import traceback
    from datetime import datetime

    from ribbonopt.io.names import printable

    exc = sys.exc_info()[1]
    text = traceback.format_exc()
    try:
        folder = os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "ribbonopt", "logs")
        os.makedirs(folder, mode=0o700, exist_ok=True)
    except OSError:
        folder = tempfile.gettempdir()
    name = os.path.join(folder, f"crash-{datetime.now():%Y%m%d-%H%M%S}-{os.getpid()}.log")
    try:
        with open(name, "w", encoding="utf-8") as fh:
            fh.write(f"ribbonopt {__version__}: {' '.join(map(repr, sys.argv))}\n{text}")
        where = f"; the traceback is in {name}"
    except OSError:
        where = "; run again with -v for the traceback"
    print(f"ribbonopt: internal error ({type(exc).__name__}: {printable(exc, 200)}){where}. "
          "Please report it with that file.", file=sys.stderr)
    return 3


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


if __name__ == "__main__":
    sys.exit(main())
