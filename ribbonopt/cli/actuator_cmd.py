"""``ribbonopt actuator fit|response|synth``."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.cli.common import add_common, add_figure_format, add_verbose, console, emit_json, number_in, results_dir, problem_results, results_path

__all__ = ["register"]


def _families():
    from ribbonopt.actuator.families import FAMILIES

    return tuple(FAMILIES)


def register(sub) -> None:
    p = sub.add_parser("actuator", help="pneumatic muscle: fit a force map, force-loop response, synthetic data")
    verbs = p.add_subparsers(dest="verb", metavar="VERB")
    verbs.required = True
    f = verbs.add_parser("fit", help="fit a static force map to measured points (CSV)")
    f.add_argument("data", help="CSV with pressure_bar|pressure_kPa|pressure_Pa, contraction_pct|length_m, force_N")
    f.add_argument("--model", choices=_families(), default="sarosi")
    f.add_argument("--nominal-length-m", type=number_in(0, 10, lo_open=True), default=None,
                   help="needed when the CSV gives length_m")
    add_figure_format(f)
    add_common(f)
    f.set_defaults(run=run_fit)
    r = verbs.add_parser("response", help="force-loop frequency and step response for a problem's muscles")
    r.add_argument("problem")
    add_figure_format(r)
    add_common(r)
    r.set_defaults(run=run_response)
    s = verbs.add_parser("synth", help="write a seeded synthetic multi-pressure dataset from the published map")
    s.add_argument("--seed", type=number_in(0, 2**63 - 1, integer=True), default=1, help="random seed, ≥ 0")
    s.add_argument("--noise-N", type=number_in(0, 1e4), default=10.0, metavar="NEWTONS",
                   help="standard deviation of the force noise (N)")
    s.add_argument("--out", required=True, help="CSV file to write")
    s.add_argument("--json", action="store_true", help="print what was written as JSON on stdout")
    add_verbose(s)
    s.set_defaults(run=run_synth)


def run_fit(args) -> int:
    from ribbonopt.actuator.data import read_static_map_csv
    from ribbonopt.actuator.fitting import fit_static_map
    from ribbonopt.io.atomic import json_safe, save_figure, write_json
    from ribbonopt.report.actuator_figures import fit_figure

    data = read_static_map_csv(args.data, args.nominal_length_m)
    fit = fit_static_map(data, args.model)
    out = results_dir(args, _fit_folder(args.data))
    # everything is computed before anything is written, so a failure leaves neither file
    js = json_safe({"data": str(args.data), "points": len(data), "pressures_bar": data.pressure_levels_bar.tolist(),
                    **fit.to_json()})
    fig = fit_figure(data, fit)
    write_json(out / f"fit_{args.model}.json", js)
    save_figure(out / f"fit_{args.model}.png", fig, fmt=args.figure_format)
    if args.json:
        emit_json(js)
        return 0
    from rich.table import Table

    t = Table(title=f"{args.model} fit of {args.data} ({len(data)} points)")
    for c in ("parameter", "value", "± 95 %"):
        t.add_column(c, justify="right")
    for n, v, c in zip(fit.parameter_names, fit.values, fit.ci95):
        t.add_row(n, f"{v:.6g}", "–" if not c < float("inf") else f"{c:.3g}")
    con = console()
    con.print(t)
    con.print(f"RMS {fit.rms_N:.3g} N ({fit.rms_pct:.2f} % of max force), max {fit.max_abs_N:.3g} N "
              f"({fit.max_pct:.2f} %); shape constraints {'hold' if fit.shape_violation == 0 else 'violated'} on the grid")
    for w in fit.warnings:
        con.print(f"[yellow]warning:[/yellow] {w}")
    con.print(f"wrote {out}")
    return 0


def _fit_folder(data_path: str) -> str:
    """results/actuator_fit_<stem>: the stem of a user's file name, reduced to a plain name."""
    import re

    stem = re.sub(r"[^A-Za-z0-9_.+-]", "_", Path(data_path).stem).lstrip(".+-")[:48] or "data"
    return f"actuator_fit_{stem}"


def run_response(args) -> int:
    import numpy as np

    from ribbonopt.problem.loader import load_problem
    from ribbonopt.stages.actuator import write_force_loop_response

    problem = load_problem(args.problem)
    with console().status("simulating the force loop …"):
        js = write_force_loop_response(problem, problem_results(args, problem), figures=args.figure_format)
    out = problem_results(args, problem) / "actuator"
    if args.json:
        emit_json(js)
        return 0
    con = console()
    bw = js["bandwidth_hz"]
    bw = "above 80 Hz" if bw is None or not np.isfinite(bw) else f"{bw:.1f} Hz"
    eq = {k: js[f"equivalent_{k}"] for k in ("a_s", "b_s", "c_s2", "delay_s")}
    con.print(f"force loop at {js['operating_force_N']:g} N, κ = {js['operating_contraction_pct']:g} %: −3 dB bandwidth "
              f"{bw}; reduced model (1 + a s)/(1 + b s + c s²)·e^(−sθ) with a = {1e3 * eq['a_s']:.2f} ms, "
              f"b = {1e3 * eq['b_s']:.2f} ms, c = {1e6 * eq['c_s2']:.1f} ms², θ = {1e3 * eq['delay_s']:.2f} ms")
    con.print("phase lag at the model's modes: " + ", ".join(
        f"{f:.2f} Hz: {lag:.1f}°" for f, lag in zip(js["mode_frequencies_hz"], js["phase_lag_at_modes_deg"])))
    con.print(f"wrote {out}")
    return 0


def run_synth(args) -> int:
    from ribbonopt.actuator.data import published_sarosi_dmsp20
    from ribbonopt.actuator.synthetic import synthetic_static_map, to_csv
    from ribbonopt.errors import ProblemError
    from ribbonopt.io.atomic import write_text

    if not args.noise_N >= 0:
        raise ProblemError(f"--noise-N {args.noise_N} must be ≥ 0")
    data = synthetic_static_map(published_sarosi_dmsp20(), seed=args.seed, noise_N=args.noise_N)
    write_text(args.out, to_csv(data))
    if args.json:
        emit_json({"out": str(args.out), "points": len(data), "pressures_bar": data.pressure_levels_bar.tolist(),
                   "seed": args.seed, "noise_N": args.noise_N, "source": data.source})
        return 0
    console().print(f"wrote {len(data)} points to {args.out}")
    return 0
