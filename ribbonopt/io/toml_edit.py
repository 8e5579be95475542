"""Rewrite a user's TOML file with changed values, keeping its comments and layout.

The identified problem file is the user's file with a few values replaced; an engineer
reads it beside the original, so their comments, order and spacing should survive.
tomlkit parses the original with its trivia; the changes are applied as a difference
between the parsed original and the wanted content; the result is accepted only if it
parses back to exactly the wanted content (otherwise None: the caller writes it plain).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

__all__ = ["edited_toml"]


def _apply(doc, old: dict, new: dict) -> None:
    for key in [k for k in old if k not in new]:
        del doc[key]
    for key, value in new.items():
        if key in old and old[key] == value:
            continue
        if key in old and isinstance(old[key], dict) and isinstance(value, dict) and key in doc \
                and hasattr(doc[key], "keys"):
            _apply(doc[key], old[key], value)  # a table: edit inside it, keeping its comments
        else:
            doc[key] = value


def edited_toml(source: str | Path, original: dict, wanted: dict, header: str = "") -> str | None:
    """The text of ``source`` (which parses to ``original``) edited to parse to ``wanted``,
    with ``header`` as comment lines on top; None when that cannot be done faithfully."""
    try:
        import tomlkit

        text = Path(source).read_text(encoding="utf-8")
        if tomllib.loads(text) != original:  # the file changed since it was loaded
            return None
        doc = tomlkit.parse(text)
        _apply(doc, original, wanted)
        out = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + tomlkit.dumps(doc)
    except Exception:  # noqa: BLE001 - any failure here falls back to the plain writer
        return None
    try:
        return out if tomllib.loads(out) == wanted else None
    except tomllib.TOMLDecodeError:
        return None
