"""The registry tables of the docs, generated from the registries' recipes
(:class:`ribbonopt.registry.KindRecipe`): docs/architecture.md's "Registries" table and
docs/where-to-change-what.md's "adding a kind" table, each between its
``<!-- registries:begin -->`` / ``<!-- registries:end -->`` markers.

``python tests/tools/registry_docs.py`` rewrites both; ``--check`` exits 1 when either is
stale. tests/test_registries.py runs the check.
"""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

#: every module that holds a registry (importing it registers its recipe)
REGISTRY_MODULES = ("ribbonopt.identify.readers", "ribbonopt.codes", "ribbonopt.control.tuner.objectives",
                    "ribbonopt.codegen.targets", "ribbonopt.actuator.families", "ribbonopt.simulate.loads",
                    "ribbonopt.problem.schema", "ribbonopt.model.analysis", "ribbonopt.control.plant.actuation",
                    "ribbonopt.control.loop.filters")
BEGIN, END = "<!-- registries:begin -->", "<!-- registries:end -->"


def recipes():
    """The recipes, in the order of REGISTRY_MODULES' registries."""
    for m in REGISTRY_MODULES:
        importlib.import_module(m)
    from ribbonopt.registry import RECIPES

    order = {m: i for i, m in enumerate(REGISTRY_MODULES)}
    mod = {r.kind: r.registry.split(":")[0] for r in RECIPES.values()}
    return sorted(RECIPES.values(), key=lambda r: order.get(_module_of(mod[r.kind]), len(order)))


def _module_of(path: str) -> str:
    p = path.removesuffix(".py").removesuffix("/__init__")
    return "ribbonopt." + p.replace("/", ".")


def _article(noun: str) -> str:
    return "an" if noun[0] in "aeiou" else "a"


def _code(paths) -> str:
    return ", ".join(f"`{p}`" for p in paths)


def architecture_table() -> str:
    head = "| kind | registry | one entry | to add one | files |\n|---|---|---|---|---|\n"
    rows = []
    for r in recipes():
        where, name = (s.strip() for s in r.registry.split(":"))
        add = f"{r.steps}: {_code(r.files)}" + (f"; also {r.optional}" if r.optional else "") + f"; plus {_code(r.docs)}"
        rows.append(f"| {r.kind} | `{where}`: `{name}` | {r.holds} | {add} | {len(r.files)} |")
    return head + "\n".join(rows)


def where_table() -> str:
    head = "| change | files | picked up by |\n|---|---|---|\n"
    rows = []
    for r in recipes():
        files = _code(r.files) + (f" (also {r.optional})" if r.optional else "") + f", plus {_code(r.docs)}"
        reads = r.reads + (f". **Done once**: {r.evidence}" if r.evidence else "")
        rows.append(f"| add {_article(r.kind)} {r.kind} | {files} | {reads} |")
    return head + "\n".join(rows)


PAGES = {"architecture.md": architecture_table, "where-to-change-what.md": where_table}


def rendered(text: str, table: str, page: str) -> str:
    pat = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if not pat.search(text):
        raise SystemExit(f"docs/{page} has no {BEGIN} … {END} block")
    return pat.sub(lambda m: f"{BEGIN}\n{table}\n{END}", text, count=1)


def main(argv) -> int:
    stale = []
    for page, make in PAGES.items():
        path = ROOT / "docs" / page
        text = path.read_text()
        new = rendered(text, make(), page)
        if new != text:
            stale.append(page)
            if "--check" not in argv:
                path.write_text(new)
    if stale and "--check" in argv:
        print("stale: " + ", ".join(f"docs/{p}" for p in stale) + "; run python tests/tools/registry_docs.py")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
