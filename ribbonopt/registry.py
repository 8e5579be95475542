"""The one rule every registry of kinds a user names follows (record formats, design
codes): a name is registered once, and a second registration is a programming error,
not a silent replacement of the first."""

from __future__ import annotations

from typing import TypeVar

__all__ = ["register"]

T = TypeVar("T")


def register(table: dict[str, T], name: str, item: T, what: str) -> T:
    """``table[name] = item``, refusing a name the table holds already; ``item`` back."""
    if name in table:
        raise ValueError(f"{what} {name!r} is registered already")
    table[name] = item
    return item
