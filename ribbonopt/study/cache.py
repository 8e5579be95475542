"""Stage cache of a study: a stage whose inputs are unchanged is not recomputed.

Each stage's key is the SHA-256 of what it reads (the relevant problem sections, input
files, the keys of the stages it depends on, the ribbonopt version). The manifest
``results/<problem>/study_cache.json`` maps stage → key and output files; a stage is
fresh when its key matches and every output file exists. The manifest is rewritten
atomically after each stage, so an interrupted study resumes at the stage it was in.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ribbonopt import __version__
from ribbonopt.io.atomic import write_json

__all__ = ["StageCache", "stage_key", "file_digest"]


def file_digest(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def stage_key(stage: str, *parts) -> str:
    text = json.dumps([stage, __version__, *parts], sort_keys=True, default=str, separators=(",", ":"))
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
