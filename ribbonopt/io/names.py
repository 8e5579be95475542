"""Names that reach generated code, file names or a Makefile: checked where they enter
(the problem loader) and again where they leave (the code generators), so no later
change can re-open an injection."""

from __future__ import annotations

import re

__all__ = ["printable", "C_IDENTIFIER", "PLAIN_NAME", "check_identifier", "check_plain_name", "emit_identifier"]

#: A C identifier of at most 63 characters: sensor and actuator names go into C comments
#: and may one day become symbols.
C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,62}")
#: A plain folder name: problem and scenario names become paths and Makefile comments.
PLAIN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,63}")


_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def printable(s, limit: int = 60) -> str:
    """A file's or user's text made safe to echo: control characters shown as '?', long text cut."""
    s = _CONTROL.sub("?", str(s))
    return s if len(s) <= limit else s[: limit - 1] + "…"


def _shown(v) -> str:
    return printable(repr(v), 70)


def check_identifier(value) -> str | None:
    """None when ``value`` is a C identifier, else what is wrong (for the error message)."""
    if isinstance(value, str) and C_IDENTIFIER.fullmatch(value):
        return None
    return (f"value {_shown(value)} must be a C identifier: a letter or '_', then letters, digits or '_', "
            "at most 63 characters")


def check_plain_name(value) -> str | None:
    if isinstance(value, str) and PLAIN_NAME.fullmatch(value) and value not in (".", ".."):
        return None
    return (f"value {_shown(value)} must be a plain name usable as a folder: letters, digits, '_', '.', '+', '-', "
            "not starting with '.', '+' or '-', at most 64 characters")


def emit_identifier(value: str, what: str) -> str:
    """``value`` for generated text; refuses anything that is not an identifier or plain
    name (the loader already did: this is the second lock)."""
    if check_identifier(value) is None or check_plain_name(value) is None:
        return value
    raise ValueError(f"refusing to write {what} {_shown(value)} into generated code")
