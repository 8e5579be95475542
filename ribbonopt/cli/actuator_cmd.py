"""``ribbonopt actuator fit|response|synth``."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.cli.common import add_common, console, emit_json, number_in, results_dir

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser("actuator", help="pneumatic muscle: fit a force map, force-loop response, synthetic data")
    verbs = p.add_subparsers(dest="verb", metavar="VERB")
    verbs.required = True
    f = verbs.add_parser("fit", help="fit a static force map to measured points (CSV)")
    f.add_argument("data", help="CSV with pressure_bar|pressure_kPa|pressure_Pa, contraction_pct|length_m, force_N")
    f.add_argument("--model", choices=("sarosi", "physics"), default="sarosi")
    f.add_argument("--nominal-length-m", type=number_in(0, 10, lo_open=True), default=None,
                   help="needed when the CSV gives length_m")
    add_common(f)
    f.set_defaults(run=run_fit)
    r = verbs.add_parser("response", help="force-loop frequency and step response for a problem's muscles")
    r.add_argument("problem")
    add_common(r)
    r.set_defaults(run=run_response)
    s = verbs.add_parser("synth", help="write a seeded synthetic multi-pressure dataset from the published map")
    s.add_argument("--seed", type=number_in(0, 2**63 - 1, integer=True), default=1, help="random seed, ≥ 0")
    s.add_argument("--noise-N", type=number_in(0, 1e4), default=10.0, metavar="NEWTONS",
                   help="standard deviation of the force noise (N)")
    s.add_argument("--out", required=True, help="CSV file to write")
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
    save_figure(out / f"fit_{args.model}.png", fig)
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

    from ribbonopt.actuator.force_control import (ForceController, force_loop_response, operating_force_N,
                                                  simulate_force_loop)
    from ribbonopt.io.atomic import save_figure, write_json
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.report.actuator_figures import response_figure, step_figure

    problem = load_problem(args.problem)
    ms = problem.muscle
    ctrl = ForceController(ms.force_map, ms.muscle, ms.control)
    F0 = operating_force_N(problem)
    k0 = ms.operating_contraction_pct
    modes = analyse_model(problem).modes.frequencies_hz
    with console().status("simulating the force loop …"):
        resp = force_loop_response(ctrl, F0, k0)
        t = np.arange(0, 1.0, ms.control.sample_time_s)
        f_max = float(ms.force_map.force(ms.muscle.max_pressure_bar, k0))
        cases = []
        for name, F1 in (("step +200 N", F0 + 200.0), (f"step to 2× the maximum ({2 * f_max:.0f} N): saturation", 2 * f_max)):
            ref = np.where(t >= 0.1, F1, F0)
            cases.append((name, ref, simulate_force_loop(ctrl, t, ref, np.full(len(t), k0))))
    lag = resp.phase_lag_at(modes)
    out = results_dir(args, problem.name) / "actuator"
    js = {"problem": problem.name, **resp.to_json(),
          "mode_frequencies_hz": modes.tolist(), "phase_lag_at_modes_deg": lag.tolist(),
          "max_muscle_force_N": f_max, "step_overshoot_N": float(cases[0][2]["force_N"][:, 0].max() - (F0 + 200.0))}
    save_figure(out / "force_loop_frf.png", response_figure(resp, modes[:3]))
    save_figure(out / "force_loop_steps.png", step_figure(t, cases))
    write_json(out / "response.json", js)
    if args.json:
        emit_json(js)
        return 0
    con = console()
    bw = "above 80 Hz" if not np.isfinite(resp.bandwidth_hz) else f"{resp.bandwidth_hz:.1f} Hz"
    eq = resp.equivalent
    con.print(f"force loop at {F0:g} N, κ = {k0:g} %: −3 dB bandwidth {bw}; reduced model (1 + a s)/(1 + b s + c s²)·e^(−sθ) "
              f"with a = {1e3 * eq.a_s:.2f} ms, b = {1e3 * eq.b_s:.2f} ms, c = {1e6 * eq.c_s2:.1f} ms², θ = {1e3 * eq.delay_s:.2f} ms")
    con.print("phase lag at the model's modes: " + ", ".join(f"{f:.2f} Hz: {l:.1f}°" for f, l in zip(modes, lag)))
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
    console().print(f"wrote {len(data)} points to {args.out}")
    return 0
