"""Reading user files with errors the CLI can show as one line."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.errors import ProblemError

__all__ = ["read_user_text"]


def read_user_text(path: str | Path, what: str) -> str:
    """Text of a user's file; ProblemError naming it when it is missing or unreadable."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProblemError(f"{what} not found", file=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError(f"cannot read {what}: {exc}", file=str(path)) from None
