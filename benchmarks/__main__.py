"""Run every benchmark and print: figure, value, baseline, ratio, target, met.

Exit status 1 when a target is missed. ``--json PATH`` writes the figures as JSON as
well (atomically). ``--smoke`` runs every module on its smallest work, once: it checks
the harness and the code paths (CI runs it), not the speed, so targets are not judged
and the exit status is 0 unless a benchmark fails.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import sys
import time
from pathlib import Path

MODULES = ["bench_model", "bench_identify", "bench_tuning", "bench_multimode", "bench_codegen", "bench_simulate",
           "bench_simulate_split",
           "bench_inputs", "bench_study", "bench_issue39"]


def write_figures(path: Path, records: list[dict], smoke: bool, total_s: float) -> None:
    """The figures as JSON, atomically, non-finite values as null."""
    from ribbonopt.io.atomic import json_safe, write_json

    write_json(path, json_safe({"smoke": smoke, "total_s": total_s, "figures": records,
                                "missed": [r["figure"] for r in records if r["met"] is False]}))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("only", nargs="*", help=f"module names to run (default: all of {', '.join(MODULES)})")
    ap.add_argument("--json", type=Path, metavar="PATH", help="also write the figures to PATH as JSON")
    ap.add_argument("--smoke", action="store_true", help="smallest work, once; targets are not judged")
    args = ap.parse_args(argv)
    mods = args.only or MODULES
    unknown = [m for m in mods if m not in MODULES]
    if unknown:
        ap.error(f"unknown benchmark {', '.join(unknown)}; choose from {', '.join(MODULES)}")
    from rich.console import Console
    from rich.table import Table

    from ribbonopt.threads import limit_blas_threads

    console = Console(width=160 if not sys.stdout.isatty() else None)
    t = Table(title="ribbonopt benchmarks" + (" (smoke: targets not judged)" if args.smoke else ""))
    for c in ("figure", "value", "baseline (same run)", "ratio", "target", "met"):
        t.add_column(c, justify="left" if c in ("figure", "target") else "right")
    t0 = time.perf_counter()
    missed, records = [], []
    for name in mods:
        mod = importlib.import_module(f"benchmarks.{name}")
        kw = {"smoke": True} if args.smoke and "smoke" in inspect.signature(mod.run).parameters else {}
        # one BLAS thread, as every command runs (ribbonopt/threads.py): on a shared machine
        # OpenBLAS's thread per core waits for the others, and the figures collapse
        with console.status(f"running {name} …"), limit_blas_threads():
            rows = mod.run(**kw)
        for r in rows:
            met_val = None if args.smoke else r.met
            base = "–" if r.baseline is None else f"{r.baseline:.4g} {r.unit}"
            if r.baseline_what and r.baseline is not None:
                base += f" ({r.baseline_what})"
            ratio = "–" if r.ratio is None else f"{r.ratio:.3g}×"
            met = "–" if met_val is None else ("yes" if met_val else "NO")
            if met_val is False:
                missed.append(r.figure)
            t.add_row(r.figure, f"{r.value:.4g} {r.unit}".strip(), base, ratio, r.target, met)
            records.append({"module": name, "figure": r.figure, "value": r.value, "unit": r.unit,
                            "baseline": r.baseline, "baseline_what": r.baseline_what, "ratio": r.ratio,
                            "target": r.target, "met": met_val})
    total = time.perf_counter() - t0
    console.print(t)
    console.print(f"total {total:.1f} s")
    for m in missed:
        console.print(f"target missed: {m}")
    if args.json:
        write_figures(args.json, records, args.smoke, total)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
