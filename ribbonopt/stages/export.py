"""The export stage: the C package in ``controller/`` (or ``out``), checked on disk."""

from __future__ import annotations

from pathlib import Path

__all__ = ["write_export"]


def write_export(problem, out: Path, choice, tuning_sha256: str | None, *, compile_check: bool = True):
    """:class:`~ribbonopt.codegen.export.ExportResult` of ``choice`` (None: passive), written
    to ``out`` as one folder swap and compared with its manifest afterwards."""
    from ribbonopt.codegen.build import CompileError, compile_shared
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.codegen.package import check_package, write_package

    res = export_controller(problem, choice, tuning_sha256)
    if compile_check:
        try:
            compile_shared(res.files)
        except CompileError as exc:  # a generator defect, not a user error: say so plainly
            raise RuntimeError(f"the generated controller does not compile: {exc}") from None
    write_package(res.files, Path(out))
    check_package(out, res.files)
    return res
