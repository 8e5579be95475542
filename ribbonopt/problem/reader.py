"""Typed access to a parsed TOML table, raising :class:`ProblemError` with file and key."""

from __future__ import annotations

import math
from typing import Any

from ribbonopt.errors import ProblemError

__all__ = ["TableReader"]

_MISSING = object()


def _type_name(v: Any) -> str:
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "list", dict: "table"}.get(
        type(v), type(v).__name__
    )


class TableReader:
    """Reads one TOML table; every key read is recorded so leftovers can be refused."""

    def __init__(self, table: dict, file: str, path: str):
        if not isinstance(table, dict):
            raise ProblemError(f"expected a table, got {_type_name(table)}", file=file, key=path)
        self.table, self.file, self.path = table, file, path
        self._seen: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str) -> ProblemError:
        return ProblemError(message, file=self.file, key=self.key(name))

    def has(self, name: str) -> bool:
        return name in self.table

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        self._seen.add(name)
        if name not in self.table:
            if default is _MISSING:
                raise self.error(name, "missing required key")
            return default
        return self.table[name]

    def sub(self, name: str, default_empty: bool = True) -> "TableReader":
        v = self.raw(name, {} if default_empty else _MISSING)
        return TableReader(v, self.file, self.key(name))

    def tables(self, name: str) -> list["TableReader"]:
        v = self.raw(name, [])
        if not isinstance(v, list):
            raise self.error(name, f"expected an array of tables ([[{self.key(name)}]]), got {_type_name(v)}")
        return [TableReader(t, self.file, f"{self.key(name)}[{i}]") for i, t in enumerate(v)]

    def _check_number(self, name: str, v: Any, *, minimum=None, maximum=None, positive=False, what="") -> float:
        label = f"{name}{what}"
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(label, f"expected a number, got {_type_name(v)} {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(label, f"value {v} is not finite; a finite number is required")
        if positive and v <= 0:
            raise self.error(label, f"value {v:g} must be > 0")
        if minimum is not None and v < minimum:
            raise self.error(label, f"value {v:g} is below the allowed minimum {minimum:g}")
        if maximum is not None and v > maximum:
            raise self.error(label, f"value {v:g} is above the allowed maximum {maximum:g}")
        return v

    def number(self, name: str, default: Any = _MISSING, **limits) -> float:
        v = self.raw(name, default)
        if v is None and name not in self.table:  # an absent optional key; a present null is not a number
            return None
        return self._check_number(name, v, **limits)

    def integer(self, name: str, default: Any = _MISSING, *, minimum: int | None = None,
                maximum: int | None = None) -> int:
        v = self.raw(name, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(name, f"expected an integer, got {_type_name(v)} {v!r}")
        if minimum is not None and v < minimum:
            raise self.error(name, f"value {v} is below the allowed minimum {minimum}")
        if maximum is not None and v > maximum:
            raise self.error(name, f"value {v} is above the allowed maximum {maximum}")
        return v

    def string(self, name: str, default: Any = _MISSING, *, choices: tuple[str, ...] | None = None) -> str:
        v = self.raw(name, default)
        if not isinstance(v, str):
            raise self.error(name, f"expected a string, got {_type_name(v)} {v!r}")
        if choices is not None and v not in choices:
            raise self.error(name, f"value {v!r} is not one of {', '.join(map(repr, choices))}")
        return v

    def numbers(self, name: str, default: Any = _MISSING, *, length: int | None = None, **limits) -> tuple[float, ...]:
        v = self.raw(name, default)
        if not isinstance(v, list):
            raise self.error(name, f"expected a list of numbers, got {_type_name(v)} {v!r}")
        if length is not None and len(v) != length:
            raise self.error(name, f"expected {length} values, got {len(v)}")
        return tuple(self._check_number(name, x, what=f"[{i}]", **limits) for i, x in enumerate(v))

    def number_or_list(self, name: str, n: int, **limits) -> tuple[float, ...]:
        v = self.raw(name)
        if isinstance(v, list):
            return self.numbers(name, length=n, **limits)
        return (self._check_number(name, v, **limits),) * n

    def finish(self) -> None:
        """Refuse keys nobody read (typos must not pass silently)."""
        unknown = sorted(set(self.table) - self._seen)
        if unknown:
            allowed = ", ".join(sorted(self._seen)) or "(none)"
            raise self.error(unknown[0], f"unknown key; allowed here: {allowed}")
