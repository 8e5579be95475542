"""The one rule every registry of kinds a user names follows (record formats, design
codes, objectives, ...): a name is registered once, and a second registration is a
programming error, not a silent replacement of the first.

Each registry also states, as a :class:`KindRecipe` beside it, which source files adding
one kind touches. docs/architecture.md's registry table and docs/where-to-change-what.md's
"adding a kind" table are generated from the recipes (``python tests/tools/registry_docs.py``),
and the tests that register a dummy kind count the files against the recipe, so the
count the docs state is the one a test has exercised."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

__all__ = ["register", "KindRecipe", "RECIPES", "recipe"]

T = TypeVar("T")


def register(table: dict[str, T], name: str, item: T, what: str) -> T:
    """``table[name] = item``, refusing a name the table holds already; ``item`` back."""
    if name in table:
        raise ValueError(f"{what} {name!r} is registered already")
    table[name] = item
    return item


@dataclass(frozen=True)
class KindRecipe:
    """How to add one kind to a registry.

    ``files`` are the source files (relative to ``ribbonopt/``) a new kind touches, with
    ``<name>`` where the new kind's own module goes; ``docs`` the pages that describe the
    kinds; ``steps`` what to write in them, in one sentence; ``reads`` who picks a new
    kind up without being edited; ``optional`` files touched only in a stated case."""

    kind: str
    registry: str  # "module.py: NAME"
    holds: str  # what one entry is
    files: tuple[str, ...]
    docs: tuple[str, ...]
    steps: str
    reads: str
    optional: str = ""
    #: a kind added this way since, as evidence the count is right
    evidence: str = ""

    def __post_init__(self):
        if not self.files:
            raise ValueError(f"kind recipe {self.kind!r} names no file")
        if len(set(self.files)) != len(self.files):
            raise ValueError(f"kind recipe {self.kind!r} names a file twice")


#: every registry's recipe, by kind, in the order the registries were imported
RECIPES: dict[str, KindRecipe] = {}


def recipe(r: KindRecipe) -> KindRecipe:
    """Register a registry's recipe (once per kind)."""
    return register(RECIPES, r.kind, r, "kind recipe")
