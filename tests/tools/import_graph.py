"""The import graph of ribbonopt, read from the source (every import statement, also those
inside functions, which import-linter sees too but a run-time trace would miss).

``python tests/tools/import_graph.py`` prints the graph between ribbonopt's subpackages as
a mermaid flowchart (docs/architecture.md holds its output); ``--modules`` prints every
module-to-module edge, one ``a -> b`` a line. tests/test_import_contracts.py uses
:func:`module_imports` to refuse cycles and private names imported across modules.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def modules(package_dir: Path = ROOT / "ribbonopt") -> dict[str, Path]:
    """Dotted module name → file, for every ``.py`` under the package."""
    out = {}
    for f in sorted(package_dir.rglob("*.py")):
        parts = list(f.relative_to(package_dir.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def module_imports(package_dir: Path = ROOT / "ribbonopt"):
    """(edges, names): ``edges[m]`` the ribbonopt modules ``m`` imports (a ``from p import
    sub`` of a submodule counts as importing ``p.sub``); ``names`` the (importer, module,
    name) of every name taken by ``from module import name`` that is not a submodule."""
    mods = modules(package_dir)
    edges: dict[str, set[str]] = {m: set() for m in mods}
    names: list[tuple[str, str, str]] = []
    for m, f in mods.items():
        package = m if f.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                edges[m].update(a.name for a in node.names if a.name in mods and a.name != m)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([node.module] if node.module else []))
                if base.split(".")[0] != package_dir.name:
                    continue
                for a in node.names:
                    sub = f"{base}.{a.name}"
                    if sub in mods:
                        edges[m].add(sub)
                    else:
                        if base in mods and base != m:
                            edges[m].add(base)
                        names.append((m, base, a.name))
    return edges, names


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for start in edges:
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        found.append(sorted(comp))
    return found


def package_edges(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """The graph between the first-level subpackages (and top-level modules) of ribbonopt."""
    def top(m: str) -> str:
        parts = m.split(".")
        return parts[1] if len(parts) > 1 else parts[0]

    out: dict[str, set[str]] = {}
    for m, targets in edges.items():
        out.setdefault(top(m), set()).update(top(t) for t in targets if top(t) != top(m))
    return out


def mermaid(edges: dict[str, set[str]]) -> str:
    lines = ["flowchart TD"]
    for a in sorted(edges):
        lines += [f"    {a} --> {b}" for b in sorted(edges[a])]
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    edges, _ = module_imports()
    if "--modules" in argv:
        print("\n".join(f"{a} -> {b}" for a in sorted(edges) for b in sorted(edges[a])))
    else:
        print(mermaid(package_edges(edges)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
