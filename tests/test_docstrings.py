"""Every public function, method and class in ribbonopt/control/ has a docstring (issue 37).

Public: the name does not start with "_" (so dunder methods are out), and for a method its
class is public too. Functions nested in functions are not API and are not asked. The scan
reads the source (AST), so a module that fails to import is still scanned.
"""

from __future__ import annotations

import ast
from pathlib import Path

import ribbonopt

CONTROL = Path(ribbonopt.__file__).parent / "control"


def _is_accessor(node: ast.AST) -> bool:
    """A property's setter or deleter: its docstring is the getter's."""
    return any(isinstance(d, ast.Attribute) and d.attr in ("setter", "deleter") for d in node.decorator_list)


def missing_docstrings(source: str, path: str) -> list[str]:
    """'path:line: qualified.name' of each public definition in ``source`` without a docstring."""
    out = []

    def walk(body, prefix: str) -> None:
        for node in body:
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                continue
            if node.name.startswith("_") or _is_accessor(node):
                continue
            if ast.get_docstring(node) is None:
                out.append(f"{path}:{node.lineno}: {prefix}{node.name}")
            if isinstance(node, ast.ClassDef):
                walk(node.body, f"{prefix}{node.name}.")

    walk(ast.parse(source, filename=path).body, "")
    return out


def _control_modules() -> list[Path]:
    return sorted(CONTROL.rglob("*.py"))


def test_the_scan_reports_each_undocumented_public_definition_by_file_and_line():
    src = '''
class Documented:
    """Yes."""

    def method(self):
        return 1

    def _private(self):
        return 2

    @property
    def value(self):
        """Yes."""

    @value.setter
    def value(self, v):
        pass


def bare(x):
    def inner():
        return x
    return inner


def _helper():
    pass


class _Private:
    def method(self):
        pass


async def fetch():
    pass
'''
    assert missing_docstrings(src, "m.py") == ["m.py:5: Documented.method", "m.py:20: bare", "m.py:35: fetch"]


def test_every_public_function_method_and_class_in_control_has_a_docstring():
    files = _control_modules()
    assert len(files) > 40, f"the scan found only {len(files)} modules under {CONTROL}"  # not a wrong path
    offenders = [hit for f in files
                 for hit in missing_docstrings(f.read_text(encoding="utf-8"), str(f.relative_to(CONTROL.parents[1])))]
    assert not offenders, (f"{len(offenders)} public definitions in ribbonopt/control/ have no docstring "
                           "(numpydoc: what it returns, in which unit, what it raises):\n" + "\n".join(offenders))
