"""Hostile inputs, as fast as they should be (issue 34): a problem with many scenarios loads
in time linear in its size, and a huge record is refused without being read.

* loading a problem of 30 000 scenarios against tomllib parsing the same text (the TOML
  parse is the floor; the loader's own work on top of it must stay a fraction of it; its
  quadratic name check made it 13.5 s);
* refusing a sparse 2 GiB record whose first rows are valid: its time and the growth of
  the process's peak memory (it took 64 s at 14.8 GB when it was read first);
* refusing a 256 MiB record of valid rows and then NUL bytes, against reading its bytes.
"""

from __future__ import annotations

import os
import resource
import statistics
import tempfile
import time
import tomllib
from pathlib import Path

from benchmarks.common import Row, alternate, spread

ROOT = Path(__file__).resolve().parents[1]


def _scenarios_text(n: int) -> str:
    base = (ROOT / "problems" / "tub_setup_a.toml").read_text(encoding="utf-8")
    return base + "".join(f'\n[[scenarios]]\nname = "s{i}"\nmasses_kg = [75.0]\npositions_m = [{1 + i % 11}.0]\n'
                          for i in range(n))


def _valid_rows() -> bytes:
    return b"time [s],acc [g]\n" + b"".join(b"%.6f,%.8f\n" % (i / 500, 0.01 * ((i % 7) - 3)) for i in range(5000))


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run(smoke: bool = False) -> list[Row]:
    from ribbonopt.errors import ProblemError
    from ribbonopt.identify.readers import read_raw
    from ribbonopt.problem.loader import load_problem

    rows = []
    n = 1000 if smoke else 30000
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "many.toml"
        text = _scenarios_text(n)
        f.write_text(text, encoding="utf-8")
        ours, parse = alternate(lambda: load_problem(f), lambda: tomllib.loads(text), repeat=1 if smoke else 3)
        t, base = statistics.median(ours), statistics.median(parse)
        rows.append(Row(f"load a problem of {n} scenarios ({spread(ours)} s)", t, "s", baseline=base,
                        baseline_what="tomllib.loads of the same text", target="< 2x the TOML parse",
                        met=bool(t < 2 * base)))

        def refused(path) -> float:
            t0 = time.perf_counter()
            try:
                read_raw(path)
            except ProblemError:
                return time.perf_counter() - t0
            raise AssertionError(f"{path} was not refused")

        huge = Path(d) / "huge.csv"
        huge.write_bytes(_valid_rows())
        os.truncate(huge, 2 << 30)  # sparse: no disk is used
        before = _peak_mb()
        t = refused(huge)
        grown = _peak_mb() - before
        rows.append(Row("refuse a sparse 2 GiB record whose first rows are valid", t, "s", target="< 0.1 s",
                        met=bool(t < 0.1)))
        rows.append(Row("  peak memory grown while refusing it", grown, "MB", target="< 50 MB", met=bool(grown < 50)))
        nul = Path(d) / "nul.csv"
        nul.write_bytes(_valid_rows())
        os.truncate(nul, (16 if smoke else 256) << 20)
        ours, reads = alternate(lambda: refused(nul), lambda: nul.read_bytes(), repeat=1 if smoke else 3)
        t, base = statistics.median(ours), statistics.median(reads)
        rows.append(Row(f"refuse valid rows then NUL bytes, {nul.stat().st_size >> 20} MiB ({spread(ours)} s)", t, "s",
                        baseline=base, baseline_what="reading its bytes", target="< 3x reading it",
                        met=bool(t < 3 * base)))
    return rows
