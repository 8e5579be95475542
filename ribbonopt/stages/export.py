"""The export stage: the C package in ``controller/`` (or ``out``), checked on disk."""

from __future__ import annotations

import logging
from pathlib import Path

__all__ = ["write_export"]

log = logging.getLogger("ribbonopt.export")


def write_export(problem, out: Path, choice, tuning_sha256: str | None, *, compile_check: bool = True,
                 target: str = "host", ring_format: str | None = None):
    """:class:`~ribbonopt.codegen.export.ExportResult` of ``choice`` (None: passive), written
    to ``out`` as one folder swap and compared with its manifest afterwards. For an
    embedded ``target`` the compile check is the cross build, measured
    (:func:`ribbonopt.codegen.firmware.target_figures`), and run in QEMU when it is there."""
    if problem.inertial is None:
        problem.require_plate_chain("the C export")
    from ribbonopt.codegen.build import CompileError, compile_shared, find_compiler
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.codegen.package import check_package, write_package
    from ribbonopt.codegen.targets import target_named
    tgt = target_named(target)
    res = export_controller(problem, choice, tuning_sha256, ring_format=ring_format, target=target)
    if compile_check:
        try:
            if find_compiler() is not None:
                compile_shared(res.files, use_float=tgt.real == "float")
            if tgt.embedded:
                from ribbonopt.codegen.firmware import QEMU_HINT, cross_tools, find_qemu, target_figures

                tools = cross_tools(tgt)
                if tools is not None:
                    qemu = find_qemu()
                    if qemu is None:
                        log.warning("no qemu-system-arm: the instructions per step are not measured (%s)", QEMU_HINT)
                    figures = target_figures(res.files, problem, tgt, tools, qemu)
                    res = export_controller(problem, choice, tuning_sha256, ring_format=ring_format, target=target,
                                            figures=figures)
        except CompileError as exc:  # a generator defect, not a user error: say so plainly
            raise RuntimeError(f"the generated controller does not compile: {exc}") from None
    write_package(res.files, Path(out))
    check_package(out, res.files)
    return res
