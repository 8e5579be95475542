"""The default study's time against what docs/getting-started.md tells a new user.

The guide states a range ("It takes one to three minutes on two cores") and that the
first run also compiles the closed-loop simulator and the C controller. Measured here,
each in a fresh results folder: the study with an empty build cache (a first run: every
loop compiled) and with the build cache that run left (a later design); then the same
study again in the second folder, every stage from the cache. The first two are held to
the guide's upper end, the cached rerun to a few seconds (the guide: "every stage is
taken from the cache"). The stage seconds come from ``study --json``.

``--smoke`` reads the guide's range only (a study takes minutes).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import Row

ROOT = Path(__file__).parents[1]
GUIDE = ROOT / "docs" / "getting-started.md"
_WORDS = {"half a": 0.5, "one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8, "nine": 9, "ten": 10}
#: a rerun with every stage cached: loading the problem and checking the keys
CACHED_RERUN_S = 10.0


def stated_range_s(text: str | None = None) -> tuple[float, float]:
    """(low, high) seconds of the guide's "It takes A to B minutes" sentence."""
    text = " ".join((GUIDE.read_text() if text is None else text).split())  # a sentence across lines
    m = re.search(r"It takes (half a|\w+) (?:minute )?to (\w+) minutes", text)
    if m is None:
        raise ValueError(f"{GUIDE}: no 'It takes … to … minutes' sentence: the study's time is no longer stated")
    lo, hi = (_WORDS.get(w, None) or float(w) for w in m.groups())
    return 60.0 * lo, 60.0 * hi


def _study(results: Path, cache: Path) -> tuple[float, dict]:
    env = {**os.environ, "RIBBONOPT_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "ribbonopt.cli.main", "study", str(ROOT / "problems" / "tub_setup_a.toml"),
                        "--results", str(results), "--json"], capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    if r.returncode not in (0, 1):  # 1: the goal is not met, everything written
        raise RuntimeError(f"the study ended with {r.returncode}: {r.stderr[-2000:]}")
    return wall, json.loads(r.stdout)


def run(smoke: bool = False) -> list[Row]:
    lo, hi = stated_range_s()
    target = f"≤ {hi:.0f} s (getting-started: {lo / 60:g} to {hi / 60:g} minutes)"
    if smoke:
        return [Row("study time the guide states, upper end", hi, "s", target="read from docs/getting-started.md")]
    rows = []
    with tempfile.TemporaryDirectory(prefix="ribbonopt-bench-study-") as tmp:
        tmp = Path(tmp)
        cache = tmp / "build-cache"
        for label, results in (("empty build cache (first run: compiles)", tmp / "first"),
                               ("warm build cache", tmp / "second")):
            wall, js = _study(results, cache)
            stages = sum(s["seconds"] for s in js["stages"].values())
            rows.append(Row(f"study of set-up A, {label}", wall, "s", target=target, met=wall <= hi))
            rows.append(Row(f"  its stages (study --json), {label}", stages, "s", target=target, met=stages <= hi))
        wall, js = _study(tmp / "second", cache)
        cached = all(s["status"] == "cached" for s in js["stages"].values())
        rows.append(Row("the same study again, every stage cached", wall, "s", target=f"≤ {CACHED_RERUN_S:g} s, all cached",
                        met=cached and wall <= CACHED_RERUN_S))
    return rows
