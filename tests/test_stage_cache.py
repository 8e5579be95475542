"""The study's stage keys notice a change of the code a stage runs or of the numerical
libraries (issue 15, part 8), and only of those."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.study import cache


def _keys():
    cache._source_digest.cache_clear()
    cache.library_versions.cache_clear()
    return {s: cache.stage_key(s, {"same": "inputs"}) for s in cache.STAGE_CODE}


def test_a_change_in_the_control_code_rekeys_tune_and_later_not_model(monkeypatch):
    before = _keys()
    real = Path.read_bytes

    def edited(self):
        data = real(self)
        return data + b"\n# edited" if "/control/" in str(self) and self.suffix == ".py" else data

    monkeypatch.setattr(Path, "read_bytes", edited)
    after = _keys()
    cache._source_digest.cache_clear()
    changed = {s for s in before if before[s] != after[s]}
    assert changed == {"tune", "simulate", "export"}


def test_a_library_upgrade_rekeys_every_stage(monkeypatch):
    before = _keys()
    real = cache.library_versions.__wrapped__
    monkeypatch.setattr(cache, "library_versions", lambda: {**real(), "scipy": "99.0"})
    cache._source_digest.cache_clear()
    after = {s: cache.stage_key(s, {"same": "inputs"}) for s in cache.STAGE_CODE}
    assert all(before[s] != after[s] for s in before)
    monkeypatch.undo()
    assert _keys() == before  # and the keys are stable otherwise
