"""Write a parsed problem (the dict ``tomllib`` returns) back as TOML.

Enough of TOML for problem files: tables, arrays of tables, strings, numbers, booleans
and flat arrays. Comments of the original are not kept (the writer says so at the top).
"""

from __future__ import annotations

import math

__all__ = ["dumps"]


def _string(s: str) -> str:
    """A TOML basic string: quotes and backslashes escaped, every control character as
    \\uXXXX (TOML forbids them raw, so a copied escape sequence would make the file unreadable)."""
    out = []
    for ch in s:
        if ch in ('"', "\\"):
            out.append("\\" + ch)
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 0x20 or 0x7F <= ord(ch) <= 0x9F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _key(k: str) -> str:
    return k if k.isascii() and k.replace("_", "").replace("-", "").isalnum() else _string(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError("TOML problem files hold finite numbers only")
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit(d: dict, path: list[str], out: list[str]) -> None:
    scalars = [(k, v) for k, v in d.items() if not isinstance(v, dict) and not _is_table_array(v)]
    for k, v in scalars:
        out.append(f"{_key(k)} = {_value(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            out.append("")
            out.append("[" + ".".join(_key(p) for p in path + [k]) + "]")
            _emit(v, path + [k], out)
        elif _is_table_array(v):
            for item in v:
                out.append("")
                out.append("[[" + ".".join(_key(p) for p in path + [k]) + "]]")
                _emit(item, path + [k], out)


def dumps(d: dict, header: str = "") -> str:
    out = [f"# {ln}" if ln else "#" for ln in header.splitlines()]
    _emit(d, [], out)
    return "\n".join(out).lstrip("\n") + "\n"
