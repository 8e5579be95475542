"""Stage cache of a study: a stage whose inputs are unchanged is not recomputed.

Each stage's key is the SHA-256 of what it reads (the relevant problem sections, input
files, the keys of the stages it depends on), of the source of the ribbonopt packages
it runs (:data:`STAGE_CODE`), and of the versions of the numerical libraries, so a code
change or a CasADi or SciPy upgrade recomputes what it may change. The manifest
``results/<problem>/study_cache.json`` maps stage → key and output files; a stage is
fresh when its key matches and every output file exists. The manifest is rewritten
atomically after each stage, so an interrupted study resumes at the stage it was in.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

from ribbonopt.version import __version__
from ribbonopt.io.atomic import write_json

__all__ = ["StageCache", "stage_key", "file_digest", "code_fingerprint", "STAGE_CODE"]


def file_digest(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


#: The ribbonopt packages each stage runs (besides problem, io and errors, which all do).
STAGE_CODE = {
    "model": ("model",),
    "identify": ("identify", "model"),
    "actuator": ("actuator", "model", "stages"),
    "tune": ("control", "actuator", "model", "stages"),
    "simulate": ("simulate", "codegen", "control", "actuator", "model", "stages"),
    "export": ("codegen", "control", "actuator", "stages"),
    "report": ("report",),
}
_COMMON_CODE = ("problem", "io", "errors.py", "interrupt.py", "integrate.py")
LIBRARIES = ("casadi", "numpy", "scipy", "cvxpy", "clarabel", "matplotlib")


@functools.lru_cache(maxsize=None)
def _source_digest(parts: tuple[str, ...]) -> str:
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for part in parts:
        target = root / part
        files = [target] if target.is_file() else sorted(target.rglob("*.py")) + sorted(target.rglob("*.in"))
        for f in files:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def library_versions() -> dict:
    from importlib import metadata

    out = {}
    for name in LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def code_fingerprint(stage: str) -> str:
    """SHA-256 of the source a stage runs and of the library versions it runs on."""
    parts = tuple(sorted(set(STAGE_CODE.get(stage, ("",)) + _COMMON_CODE)))
    return hashlib.sha256(json.dumps([_source_digest(parts), library_versions()], sort_keys=True).encode()).hexdigest()


def stage_key(stage: str, *parts) -> str:
    text = json.dumps([stage, __version__, code_fingerprint(stage), *parts], sort_keys=True, default=str,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class StageCache:
    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.path = self.folder / "study_cache.json"
        try:
            self.entries = json.loads(self.path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            self.entries = {}

    def fresh(self, stage: str, key: str) -> bool:
        e = self.entries.get(stage)
        return bool(e and e.get("key") == key and all((self.folder / f).exists() for f in e.get("outputs", [])))

    def record(self, stage: str, key: str, outputs: list[str], summary: dict | None = None) -> None:
        self.entries[stage] = {"key": key, "outputs": sorted(outputs), "summary": summary or {}}
        write_json(self.path, self.entries)

    def summary(self, stage: str) -> dict:
        return self.entries.get(stage, {}).get("summary", {})
