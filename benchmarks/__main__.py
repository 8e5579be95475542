"""Run every benchmark and print: figure, value, baseline, ratio, target, met."""

from __future__ import annotations

import argparse
import importlib
import sys
import time

MODULES = ["bench_model", "bench_identify", "bench_tuning", "bench_codegen", "bench_simulate"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks")
    ap.add_argument("only", nargs="*", help="module names to run (default: all)")
    args = ap.parse_args(argv)
    mods = args.only or MODULES
    from rich.console import Console
    from rich.table import Table

    console = Console(width=160 if not sys.stdout.isatty() else None)
    t = Table(title="ribbonopt benchmarks")
    for c in ("figure", "value", "baseline (same run)", "ratio", "target", "met"):
        t.add_column(c, justify="left" if c in ("figure", "target") else "right")
    t0 = time.perf_counter()
    missed = []
    for name in mods:
        mod = importlib.import_module(f"benchmarks.{name}")
        with console.status(f"running {name} …"):
            rows = mod.run()
        for r in rows:
            base = "–" if r.baseline is None else f"{r.baseline:.4g} {r.unit}"
            if r.baseline_what and r.baseline is not None:
                base += f" ({r.baseline_what})"
            ratio = "–" if r.ratio is None else f"{r.ratio:.3g}×"
            met = "–" if r.met is None else ("yes" if r.met else "NO")
            if r.met is False:
                missed.append(r.figure)
            t.add_row(r.figure, f"{r.value:.4g} {r.unit}".strip(), base, ratio, r.target, met)
    console.print(t)
    console.print(f"total {time.perf_counter() - t0:.1f} s")
    for m in missed:
        console.print(f"target missed: {m}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
