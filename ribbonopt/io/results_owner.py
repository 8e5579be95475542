"""Which problem file a results folder belongs to, so that two problems with one name
never write into each other's ``results/<name>/``.

The folder is named after the problem's ``name``; a copy of a problem file keeps that
name. The first command that writes into the folder records the problem file it read
(``source.json``: its absolute path); a later command from another problem file with the
same name is refused, naming both files and what to do. A recorded file that no longer
exists gives the folder up (the problem was moved or renamed).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ribbonopt.errors import ProblemError

__all__ = ["SOURCE_FILE", "check_owner", "claim", "owner_of"]

SOURCE_FILE = "source.json"
_NOT_A_FILE = ("", "<problem>")


def _key(source_file: str) -> str:
    return os.path.realpath(source_file)


def owner_of(folder: str | Path) -> str | None:
    """The problem file recorded for ``folder``, or None."""
    try:
        return str(json.loads((Path(folder) / SOURCE_FILE).read_text())["source_file"])
    except (FileNotFoundError, NotADirectoryError, KeyError, TypeError, json.JSONDecodeError):
        return None


def check_owner(folder: str | Path, name: str, source_file: str) -> None:
    """Refuse (ProblemError) when ``folder`` belongs to another problem file that still exists."""
    if source_file in _NOT_A_FILE or source_file.startswith("<"):
        return
    owner = owner_of(folder)
    if owner is None or owner == _key(source_file) or not os.path.isfile(owner):
        return
    raise ProblemError(f"{folder} holds the results of {owner}, which has the same name {name!r}: give this "
                       "problem a name of its own (the top-level 'name' key) or choose another --results folder",
                       file=source_file, key="name")


def claim(folder: str | Path, name: str, source_file: str) -> None:
    """Record ``source_file`` as the folder's problem (when the folder exists and is not recorded for it)."""
    from ribbonopt.io.atomic import write_json

    folder = Path(folder)
    if source_file in _NOT_A_FILE or source_file.startswith("<") or not folder.is_dir():
        return
    if owner_of(folder) == _key(source_file):
        return
    write_json(folder / SOURCE_FILE, {"name": name, "source_file": _key(source_file)})
