"""Names that reach generated code, file names or a Makefile: checked where they enter
(the problem loader) and again where they leave (the code generators), so no later
change can re-open an injection."""

from __future__ import annotations

import re
import unicodedata

__all__ = ["printable", "escape_hidden", "C_IDENTIFIER", "PLAIN_NAME", "check_identifier", "check_plain_name", "emit_identifier"]

#: A C identifier of at most 63 characters: sensor and actuator names go into C comments
#: and may one day become symbols.
C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,62}")
#: A plain folder name: problem and scenario names become paths and Makefile comments.
PLAIN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,63}")


#: Characters that can hide, reorder or rewrite text on a terminal or in a report, by
#: Unicode category: controls (Cc: escape sequences, bell, carriage return), format
#: characters (Cf: the bidirectional embeddings, overrides and isolates U+202A-202E and
#: U+2066-2069, the marks U+200E/U+200F and U+061C, zero-width spaces and joiners, word
#: joiner, byte-order mark, tag characters), line and paragraph separators (Zl, Zp) and
#: lone surrogates (Cs). Besides those, the blank letters that render as nothing.
_HIDING_CATEGORIES = frozenset({"Cc", "Cf", "Zl", "Zp", "Cs"})
_BLANK_LETTERS = frozenset("\u034f\u115f\u1160\u180e\u3164\uffa0")
_NOT_PLAIN_ASCII = re.compile(r"[^\x20-\x7e]")


def _escaped(m: re.Match, keep: str) -> str:
    c = m.group()
    if c in keep or (unicodedata.category(c) not in _HIDING_CATEGORIES and c not in _BLANK_LETTERS):
        return c
    return f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"


def escape_hidden(s, keep: str = "") -> str:
    """``s`` with every character that can hide or reorder text written as its escape
    (``\\x1b``, ``\\u202e``), so what is echoed reads as it is stored; ``keep``: characters
    to leave (a report keeps its line breaks)."""
    return _NOT_PLAIN_ASCII.sub(lambda m: _escaped(m, keep), str(s))


def printable(s, limit: int = 60) -> str:
    """A file's or user's text made safe to echo on one line: every character that can hide or
    reorder text escaped (:func:`escape_hidden`), long text cut."""
    s = escape_hidden(s)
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
