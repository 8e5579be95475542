"""``ribbonopt study PROBLEM.toml``: the whole chain into results/<problem>/, resumable."""

from __future__ import annotations

from ribbonopt.cli.common import add_figure_format, figures_arg, add_common, console, emit_json

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser("study", help="model → identify → actuator → tune → simulate → export → report, cached")
    p.add_argument("problem")
    p.add_argument("--record", "--decay", dest="decay", nargs="+", default=[], metavar="FILE",
                   help="measurement records for the identification, as identify's --record (--decay is the older "
                        "name)")
    p.add_argument("--no-figures", action="store_true",
                   help="write no figures (the JSON results and a report without them; faster)")
    add_figure_format(p)
    p.add_argument("--force", action="store_true", help="recompute every stage, cached or not")
    add_common(p)
    p.set_defaults(run=run)


def run(args) -> int:
    import sys

    from rich.console import Console
    from rich.table import Table
    from rich.markup import escape

    from ribbonopt.study.pipeline import STAGES, run_study

    err = Console(stderr=True, highlight=False)
    status = {"stage": None}

    def progress(stage, state):
        if args.json or getattr(args, "quiet", False):
            return
        if state == "running":
            status["ctx"] = err.status(f"[bold]{stage}[/bold] …")
            status["ctx"].__enter__()
        elif state.startswith("running: "):  # a long stage's own progress
            if status.get("ctx") is not None:
                status["ctx"].update(f"[bold]{stage}[/bold] {escape(state[len('running: '):])}")
        else:
            if status.get("ctx") is not None and state == "done":
                status["ctx"].__exit__(None, None, None)
                status["ctx"] = None
            word = {"done": "[green]computed[/green]", "skipped": "[dim]skipped[/dim]"}.get(state, "[dim]cached[/dim]")
            err.print(f"{stage:9s} {word}")

    try:
        res = run_study(args.problem, args.results, decay_files=args.decay, force=args.force, progress=progress,
                        figures=figures_arg(args))
    finally:
        if status.get("ctx") is not None:
            status["ctx"].__exit__(*sys.exc_info())
    from ribbonopt.cli.verdict_out import print_verdict, verdict_status

    if args.json:
        emit_json(res.to_json())
        return verdict_status(res.verdict)
    s = res.summary
    con = console()
    t = Table(title=f"study {res.problem}")
    t.add_column("stage")
    t.add_column("status")
    t.add_column("result", overflow="fold")
    for st in STAGES:
        if st not in res.stages:
            continue
        info = res.stages[st]
        t.add_row(st, info["status"] + (f" ({info['seconds']:.1f} s)" if info["status"] == "computed" else ""),
                  info.get("reason") or _describe(st, s.get(st, {})))
    con.print(t)
    if res.verdict is not None:
        print_verdict(con, res.verdict)
    con.print(f"report: {res.folder / 'report.html'}")
    return verdict_status(res.verdict)


def _describe(stage: str, d: dict) -> str:
    if not d:
        return ""
    if stage == "model":
        return "f = " + ", ".join(f"{f:.3f}" for f in (d.get("frequencies_hz") or [])[:4]) + " … Hz"
    if stage == "identify":
        fit = d.get("fitted") or {}
        md = d.get("modal_damping") or {}
        out = ", ".join(f"{k} = {v:.4g}" for k, v in fit.items())
        if md:
            out += "; ζ " + ", ".join(f"mode {k}: {100 * v['zeta']:.3f} %" for k, v in md.items())
        return out
    if stage == "tune" and "target_modes" in d:
        return "; ".join(f"mode {m}: ζ {100 * o:.2f} % → worst {100 * w:.2f} %" for m, o, w in
                         zip(d["target_modes"], d["open_loop_zeta_per_target_mode"], d["worst_case_zeta_per_target_mode"]))
    if stage == "tune":
        return (f"{d.get('variant')} g = {d.get('gain_Ns_per_m', 0):.0f} N s/m, τ = {1e3 * d.get('delay_s', 0):.0f} ms; "
                f"ζ₁ {100 * d.get('open_loop_zeta1', 0):.2f} % → {100 * d.get('nominal_zeta1', 0):.2f} % "
                f"(worst {100 * d.get('worst_case_zeta1', 0):.2f} %)")
    if stage == "simulate":
        return "; ".join(f"{c}: {v['uncontrolled']}→{v['controlled']}" for c, v in (d.get("cases") or {}).items())
    if stage == "export":
        diff = (f"{d['max_command_difference_N']:.1g} N" if "max_command_difference_N" in d
                else f"{d.get('max_spool_difference', 0):.1g}")
        return f"C step {d.get('median_step_ns', float('nan')):.0f} ns, state {d.get('state_bytes_double')} B, twin diff {diff}"
    return ""
