"""The identity of a problem's design-relevant content, which a tuning and a package bind to."""

from __future__ import annotations

import hashlib
import json

__all__ = ["problem_hash", "HASH_EXCLUDED"]

#: Sections that do not change the designed controller (so editing them keeps a tuning valid).
HASH_EXCLUDED = ("simulation", "identification", "study", "description")


def problem_hash(problem) -> str:
    """SHA-256 of the problem's parsed content without :data:`HASH_EXCLUDED` (formatting
    and comments do not count)."""
    raw = {k: v for k, v in problem.raw.items() if k not in HASH_EXCLUDED}
    text = json.dumps(raw, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()
