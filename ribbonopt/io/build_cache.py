"""A private, verified cache of compiled shared libraries.

A library found in a cache is code that ``ctypes`` runs inside this process, so the
cache is trusted only when nobody else can have written to it:

* the folder is per user (``$RIBBONOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/ribbonopt``,
  else ``~/.cache/ribbonopt``), created with mode 0700, and used only when it belongs to
  this user and no one else may write to it (or read it); otherwise a fresh private
  folder for this process is used, with a warning;
* an artefact's name is the hash of its sources, the compiler (path and ``--version``),
  the flags and the machine (CPU model and flags, where ``-march=native`` is asked for);
* the SHA-256 of each library is recorded when it is built and checked before it is
  loaded: a library planted under that name, or changed since, is rebuilt, never loaded;
* builds happen in a temporary folder inside the cache that is removed whatever happens.
"""

from __future__ import annotations

import hashlib
import logging
import os
import platform
import shutil
import stat
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

__all__ = ["cache_root", "artefact_key", "cached_library", "UnsafeCache"]

log = logging.getLogger(__name__)


class UnsafeCache(RuntimeError):
    """The cache folder belongs to someone else or others may write to it."""


def _default_root() -> Path:
    if os.environ.get("RIBBONOPT_CACHE_DIR"):
        return Path(os.environ["RIBBONOPT_CACHE_DIR"])
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "ribbonopt" / "build"


def _check_private(p: Path) -> None:
    st = os.lstat(p)
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        raise UnsafeCache(f"{p} is not a plain folder")
    if st.st_uid != os.getuid():
        raise UnsafeCache(f"{p} belongs to user {st.st_uid}, not to this user ({os.getuid()})")
    if st.st_mode & 0o077:
        raise UnsafeCache(f"{p} is open to others (mode {stat.S_IMODE(st.st_mode):o}; 700 is required)")


@lru_cache(maxsize=4)
def _private_fallback() -> Path:
    return Path(tempfile.mkdtemp(prefix="ribbonopt-build-"))  # mkdtemp makes it 0700 and ours


def cache_root(root: Path | None = None) -> Path:
    """The cache folder, checked; a private temporary one when the folder is not safe."""
    p = Path(root) if root is not None else _default_root()
    try:
        p.mkdir(parents=True, exist_ok=True, mode=0o700)
        _check_private(p)
        return p
    except (UnsafeCache, OSError) as exc:
        fb = _private_fallback()
        log.warning("build cache %s not used (%s); building in %s", p, exc, fb)
        return fb


@lru_cache(maxsize=8)
def _compiler_identity(cc: tuple[str, ...]) -> str:
    try:
        v = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        v = ""
    return f"{os.path.realpath(cc[0])} {' '.join(cc[1:])}\n{v}"


@lru_cache(maxsize=1)
def _cpu_identity() -> str:
    text = ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith(("model name", "flags", "Features", "CPU part")):
                    text += line
                if line.strip() == "":
                    break  # the first processor says it for all
    except OSError:
        pass
    return platform.machine() + "\n" + text


def artefact_key(sources: dict[str, str], cc: tuple[str, ...], flags) -> str:
    h = hashlib.sha256()
    for name in sorted(sources):
        h.update(name.encode() + b"\0" + sources[name].encode() + b"\0")
    h.update(_compiler_identity(cc).encode())
    h.update(repr(tuple(flags)).encode())
    if any("native" in f for f in flags):
        h.update(_cpu_identity().encode())
    return h.hexdigest()[:24]


def _digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _trusted(lib: Path, record: Path) -> bool:
    try:
        st = os.lstat(lib)
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
            return False
        return record.read_text().strip() == _digest(lib)
    except OSError:
        return False


def cached_library(prefix: str, sources: dict[str, str], build, *, cc: tuple[str, ...], flags, root: Path | None = None) -> Path:
    """The library built from ``sources`` by ``build(workdir, out_path)``, from the cache
    when a verified copy is there."""
    base = cache_root(root)
    key = artefact_key(sources, cc, flags)
    lib = base / f"{prefix}_{key}.so"
    record = base / f"{prefix}_{key}.sha256"
    if _trusted(lib, record):
        return lib
    work = Path(tempfile.mkdtemp(prefix="build-", dir=base))
    try:
        for name, text in sources.items():
            (work / name).write_text(text)
        tmp = work / lib.name
        build(work, tmp)
        os.chmod(tmp, 0o700)
        digest = _digest(tmp)
        (work / record.name).write_text(digest + "\n")
        os.replace(tmp, lib)
        os.replace(work / record.name, record)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return lib
