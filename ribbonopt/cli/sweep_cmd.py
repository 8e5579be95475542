"""``ribbonopt sweep PROBLEM.toml --over key=values ...``: many cases, one table."""

from __future__ import annotations

import hashlib
import json

from ribbonopt.cli.common import add_common, add_figure_format, console, emit_json, number_in, problem_results, results_dir, progress_console, progress_off

__all__ = ["register", "readable_header", "display_value"]


def _loads():
    from ribbonopt.simulate.loads import LOAD_KINDS

    return LOAD_KINDS


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run many variants of a problem in parallel (process pool or Dask)")
    p.add_argument("problem")
    p.add_argument("--over", action="append", required=True, metavar="KEY=VALUES",
                   help="dotted key and comma-separated values (or a:b for integers); repeat for a product")
    p.add_argument("--stage", choices=("model", "tune", "simulate"), default="model", help="what each case runs")
    p.add_argument("--load", default="walk", choices=_loads(), help="--stage simulate")
    p.add_argument("--class", dest="traffic_class", default=None, help="--stage simulate --load crowd: HiVoSS traffic class (default: the problem's)")
    p.add_argument("--duration", type=float, default=30.0, help="--stage simulate: seconds per case, 1 to 3600")
    p.add_argument("--tuning", "--controller", dest="controller", metavar="JSON",
                   help="--stage simulate: the tuning to apply to every case (--controller is the older name)")
    p.add_argument("--workers", type=number_in(1, 1024, integer=True), help="local processes (default: one per core)")
    sched = p.add_mutually_exclusive_group()
    sched.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler instead (tcp://host:port)")
    sched.add_argument("--scheduler-file", metavar="PATH",
                       help="run on the Dask scheduler this file describes (dask scheduler --scheduler-file, dask-jobqueue)")
    p.add_argument("--timeout", type=number_in(0.1, 1e6), metavar="SECONDS",
                   help="end a case that runs longer than this (its row says timed out)")
    p.add_argument("--retries", type=number_in(0, 10, integer=True), default=0, metavar="N",
                   help="run a case again, up to N times, when it timed out or its worker died")
    p.add_argument("--name", help="sweep folder name (default: a hash of the overrides)")
    p.add_argument("--resume", action="store_true",
                   help="keep the cases that succeeded in the folder's rows.jsonl and run only the rest")
    add_figure_format(p)
    add_common(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ribbonopt.errors import ProblemError
    from ribbonopt.io.names import check_plain_name, printable
    from ribbonopt.io.atomic import save_figure, write_json, write_text
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.study.sweep import SweepResult, expand_cases, parse_override, run_sweep

    problem = load_problem(args.problem)
    overrides = [parse_override(o) for o in args.over]
    options = {"load": args.load, "traffic_class": args.traffic_class, "duration_s": args.duration}
    if args.stage == "simulate":
        path = args.controller
        if path is None:
            raise ProblemError("--stage simulate needs --tuning results/<problem>/tuning.json (one controller for all cases)",
                               key="--tuning")
        from ribbonopt.control.controller import read_tuned_controller

        from ribbonopt.simulate.loads import LoadCase, validate

        validate(LoadCase(args.load, args.duration, traffic_class=args.traffic_class), problem.bridge.length_m,
                 source="command line")  # before a single case runs, not once per case
        tc, _ = read_tuned_controller(path)
        tc.choice(problem)  # its names and weights fit the problem the variants start from
        options["tuning"], options["tuning_source"] = tc.document, str(path)
    if args.workers is not None and args.workers < 1:
        raise ProblemError(f"value {args.workers} must be ≥ 1", key="--workers")
    n = len(expand_cases(overrides))
    if args.name is not None and (why := check_plain_name(args.name)) is not None:
        raise ProblemError(why + " (the sweep folder stays inside results/<problem>/sweep/)", key="--name")
    name = args.name or hashlib.sha256(json.dumps([args.stage, args.over]).encode()).hexdigest()[:10]
    problem_results(args, problem)  # refused when another problem file of this name owns the folder
    out = results_dir(args, problem.name) / "sweep" / name
    shown = {k: v for k, v in options.items() if k != "tuning"}  # the controller is named by its file
    header = {"problem": problem.name, "stage": args.stage, "over": list(args.over), "options": shown}
    journal = out / "rows.jsonl"
    finished = read_journal(journal, header) if args.resume else {}
    keys = tuple(o.key for o in overrides)
    live: dict[int, dict] = {}
    out.mkdir(parents=True, exist_ok=True)
    with open(journal, "w", encoding="utf-8") as fh:
        # the journal: the header, then each finished case as one line, flushed as it comes,
        # so a sweep killed outright (not only by Ctrl-C) keeps its rows for --resume
        fh.write(json.dumps({"header": header}) + "\n")
        for row in finished.values():
            fh.write(json.dumps(row) + "\n")
        fh.flush()

        def on_row(i: int, row: dict) -> None:
            fh.write(json.dumps(row) + "\n")
            fh.flush()
            live[i] = row
            partial = SweepResult(keys, tuple(r for _, r in sorted(live.items())), "partial", True, n)
            write_text(out / "table.csv", partial.to_csv())  # atomically: whole rows so far

        with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      console=progress_console(), transient=True, disable=progress_off(args)) as prog:
            task = prog.add_task("cases", total=n)
            res = run_sweep(problem.raw, problem.source_file, overrides, args.stage, options, workers=args.workers,
                            scheduler=args.scheduler, scheduler_file=args.scheduler_file,
                            progress=lambda d, tot: prog.update(task, completed=d),
                            on_row=on_row, finished=finished, timeout_s=args.timeout, retries=args.retries)
    write_text(out / "table.csv", res.to_csv())
    write_json(out / "sweep.json", {"problem": problem.name, "stage": args.stage, "options": shown,
                                    "timeout_s": args.timeout, "retries": args.retries, **res.to_json()})
    if res.interrupted:
        import sys

        print(f"ribbonopt sweep: interrupted; {len(res.rows)} of {res.total} cases finished and are in "
              f"{printable(out / 'table.csv', 300)}; the rest were cancelled", file=sys.stderr)
        return 130
    fig = _figure(res)
    if fig is not None:
        save_figure(out / "sweep.png", fig, fmt=args.figure_format)
    if args.json:
        emit_json({"folder": str(out), **res.to_json()})
        return _failed(res)
    from rich.markup import escape
    from rich.table import Table

    h, body = res.table()
    t = Table(title=f"{problem.name}: sweep of {', '.join(res.keys)} ({res.engine})")
    for c in h:
        t.add_column(readable_header(c), overflow="fold")
    for row in body:
        t.add_row(*["" if v is None else (f"{display_value(c, v):.5g}" if isinstance(v, float) else escape(str(v)))
                    for c, v in zip(h, row)])
    con = console()
    con.print(t)
    con.print(f"wrote {escape(str(out))}")
    return _failed(res)


#: unit suffixes of the metric names, as the console writes the unit
_UNITS = (("_m_per_s2", "m/s²"), ("_Ns_per_m", "N s/m"), ("_percent", "%"), ("_hz", "Hz"), ("_ms", "ms"), ("_s", "s"), ("_m", "m"),
          ("_N", "N"), ("_kg", "kg"))


def readable_header(column: str) -> str:
    """A console header for a sweep column: words and a unit (the CSV and JSON keep the key);
    damping ratios, fractions in the files, are shown in per cent as everywhere else."""
    if "." in column or "[" in column:  # a problem key swept over: as typed
        return column
    if "zeta" in column:
        name = column.replace("zeta1", "ζ₁").replace("zeta", "ζ").replace("_case", "-case").replace("_", " ")
        return f"{name} (%)"
    for suffix, unit in _UNITS:
        if column.endswith(suffix):
            return f"{column[:-len(suffix)].replace('_', ' ')} ({unit})"
    return column.replace("_", " ")


def display_value(column: str, value: float) -> float:
    return 100 * value if "zeta" in column and "." not in column else value


def read_journal(path, header: dict) -> dict[str, dict]:
    """The rows that succeeded in an earlier run's journal, by case key; an empty dict when
    there is none. A journal of another sweep (other stage, overrides or options) is
    refused; a torn last line (the run was killed while writing it) is skipped."""
    from ribbonopt.errors import ProblemError
    from ribbonopt.study.sweep import case_key

    if not path.exists():
        return {}
    lines = path.read_text(encoding="utf-8").splitlines()
    try:
        first = json.loads(lines[0])["header"] if lines else None
    except (ValueError, KeyError, TypeError):
        first = None
    if first != json.loads(json.dumps(header)):
        raise ProblemError(f"{path} was written by another sweep (stage, --over or options differ); "
                           "run without --resume to start afresh, or choose another --name", key="--resume")
    out = {}
    for k, line in enumerate(lines[1:], 2):
        try:
            row = json.loads(line)
            ok = bool(row["ok"]) and isinstance(row["case"], dict)
        except (ValueError, KeyError, TypeError):
            if k == len(lines):
                continue
            raise ProblemError(f"{path}, line {k}: not a sweep row; run without --resume to start afresh",
                               key="--resume") from None
        if ok:
            out[case_key(row["case"])] = row
    return out


def _failed(res) -> int:
    """Exit 1 when any case failed, one line per failed case (a typo in an --over key
    fails every case and must not pass as a finished sweep)."""
    import sys

    from ribbonopt.io.names import printable

    for r in res.failed:
        print(f"ribbonopt sweep: case {printable(json.dumps(r['case']), 200)} failed: {printable(r.get('error', ''), 300)}",
              file=sys.stderr)
    if res.failed:
        print(f"ribbonopt sweep: {len(res.failed)} of {len(res.rows)} cases failed; the others are complete",
              file=sys.stderr)
        return 1
    return 0


def _figure(res):
    ok = [r for r in res.rows if r["ok"]]
    if not ok:
        return None
    key = res.keys[0]
    xs = [r["case"][key] for r in ok]
    if not all(isinstance(x, (int, float)) for x in xs):
        return None
    from ribbonopt.report.figure import subplots

    metrics = [m for m in ok[0]["metrics"] if isinstance(ok[0]["metrics"][m], (int, float))][:4]
    fig, axes = subplots(len(metrics), 1, figsize=(6.5, 1.9 * len(metrics)), sharex=True, squeeze=False)
    for m, ax in zip(metrics, axes[:, 0]):
        ax.plot(xs, [r["metrics"][m] for r in ok], "o-", ms=4)
        ax.set_ylabel(m, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel(key)
    bad = [r["case"][key] for r in res.rows if not r["ok"] and isinstance(r["case"][key], (int, float))]
    for x in bad:
        for ax in axes[:, 0]:
            ax.axvline(x, color="C3", ls=":", lw=1)
    fig.tight_layout()
    return fig
