"""The build cache never loads a library it did not build and verify (issue 14, part 3).

The planted libraries leave a marker file when loaded, so a test sees whether they ran.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest

from ribbonopt.codegen.build import CompileError, HostController, compile_shared, compiler
from ribbonopt.io.build_cache import artefact_key, cache_root

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None, reason="no C compiler")


@pytest.fixture(scope="module")
def package(default_problem):
    from ribbonopt.control.controller import Controller
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.control.loop.structure import ControllerParams

    params = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
    return export_controller(default_problem, Controller.single_loop(params, default_problem, source="test"), None).files


def _plant(path, marker):
    src = path.with_suffix(".c")
    src.write_text('#include <stdio.h>\n__attribute__((constructor)) static void planted(void) {\n'
                   f'  FILE *f = fopen("{marker}", "w"); if (f) fclose(f);\n}}\n')
    subprocess.run([*compiler(), "-shared", "-fPIC", str(src), "-o", str(path)], check=True)
    src.unlink()


def _target(package, root, use_float=False):
    from ribbonopt.codegen.build import STRICT_FLAGS

    flags = [*STRICT_FLAGS, "-O2", "-fPIC", "-shared", *(["-DRIBBONOPT_USE_FLOAT", "-Wconversion"] if use_float else [])]
    sources = {k: package[k] for k in ("ribbonopt_ctrl.h", "ribbonopt_ctrl.c", "ribbonopt_host.c")}
    key = artefact_key(sources, compiler(), flags)
    return root / f"libro_{key}.so", root / f"libro_{key}.sha256"


def _use(lib):
    HostController(lib, 1, 2)


def test_a_planted_library_is_rebuilt_not_loaded(package, tmp_path):
    root = tmp_path / "cache"
    root.mkdir(mode=0o700)
    lib, _ = _target(package, root)
    marker = tmp_path / "planted_ran"
    _plant(lib, marker)
    out = compile_shared(package, cache_dir=root)
    assert out == lib
    _use(out)
    assert not marker.exists()
    # a library changed after it was built (and recorded) is not loaded either
    _plant(lib, marker)
    out = compile_shared(package, cache_dir=root)
    _use(out)
    assert not marker.exists()


@pytest.mark.parametrize("how", ["open to others", "someone else's"])
def test_an_unsafe_cache_folder_is_not_used(package, tmp_path, how):
    root = tmp_path / "shared"
    root.mkdir()
    lib, record = _target(package, root)
    marker = tmp_path / "planted_ran"
    _plant(lib, marker)
    import hashlib

    record.write_text(hashlib.sha256(lib.read_bytes()).hexdigest() + "\n")  # even with a matching record
    if how == "open to others":
        os.chmod(root, 0o777)
    else:
        if os.getuid() != 0:
            pytest.skip("needs root to give the folder to another user")
        os.chmod(root, 0o700)
        os.chown(root, 65534, 65534)
    assert cache_root(root) != root
    out = compile_shared(package, cache_dir=root)
    assert out.parent != root
    _use(out)
    assert not marker.exists()


def test_a_failed_build_leaves_no_folder(package, tmp_path):
    root = tmp_path / "cache"
    root.mkdir(mode=0o700)
    broken = dict(package, **{"ribbonopt_ctrl.c": package["ribbonopt_ctrl.c"] + "\n#error planted failure\n"})
    with pytest.raises(CompileError, match="planted failure"):
        compile_shared(broken, cache_dir=root)
    assert list(root.iterdir()) == []
