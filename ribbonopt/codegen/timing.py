"""Host timing of the generated controller's step (the benchmark and the study use it)."""

from __future__ import annotations

import subprocess
import tempfile
from importlib import resources
from pathlib import Path

from ribbonopt.codegen.build import STRICT_FLAGS, compiler
from ribbonopt.codegen.package import write_package

__all__ = ["median_step_ns"]


def median_step_ns(files: dict[str, str]) -> float:
    """Compile the package with a timing main (-O2) and return the median ro_step time (ns)."""
    src = resources.files("ribbonopt.codegen").joinpath("templates", "step_timer.c").read_text()
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_package(files, d)
        (d / "step_timer.c").write_text(src)
        exe = d / "step_timer"
        subprocess.run([*compiler(), *STRICT_FLAGS, "-O2", f"-I{d}", str(d / "step_timer.c"), str(d / "ribbonopt_ctrl.c"),
                        "-o", str(exe), "-lm"], check=True, capture_output=True)
        return float(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
