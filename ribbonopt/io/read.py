"""Reading user files with errors the CLI can show as one line."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.errors import ProblemError

__all__ = ["read_user_text", "read_user_bytes", "parse_user_json"]


def read_user_text(path: str | Path, what: str) -> str:
    """Text of a user's file; ProblemError naming it when it is missing or unreadable."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProblemError(f"{what} not found", file=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError(f"cannot read {what}: {exc}", file=str(path)) from None
    if "\x00" in text:
        raise ProblemError(f"a binary file, not a {what} (text)", file=str(path))
    return text


def read_user_bytes(path: str | Path, what: str) -> bytes:
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise ProblemError(f"{what} not found", file=str(path)) from None
    except IsADirectoryError:
        raise ProblemError(f"is a folder, not a {what}", file=str(path)) from None
    except OSError as exc:
        raise ProblemError(f"cannot read {what}: {exc.strerror or exc}", file=str(path)) from None


def parse_user_json(raw: bytes, path: str | Path, what: str):
    """The JSON value of a user's file; ProblemError for anything that is not JSON text,
    including nesting too deep for the parser (a file of 100 000 brackets)."""
    import json

    from ribbonopt.io.names import printable

    try:
        return json.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise ProblemError(f"not a {what}: not UTF-8 text", file=str(path)) from None
    except json.JSONDecodeError as exc:
        raise ProblemError(f"not valid JSON: {printable(exc, 160)}", file=str(path)) from None
    except RecursionError:
        raise ProblemError("not a usable JSON file: nested too deeply", file=str(path)) from None
