"""``ribbonopt simulate PROBLEM.toml --load KIND``: nonlinear closed-loop simulation."""

from __future__ import annotations

import io
from pathlib import Path

from ribbonopt.cli.common import add_common, console, emit_json, results_dir

__all__ = ["register", "resolve_controller", "STANDARD_CASES"]

LOADS = ("free", "walk", "run", "jump", "crowd", "all")
#: What ``--load all`` runs: the paper's free decay and the resonant pedestrian cases.
STANDARD_CASES = (
    ("free", {}),
    ("walk", {"pacing_hz": None}),
    ("run", {"pacing_hz": None}),
    ("jump", {"pacing_hz": None}),
    ("crowd", {}),
)


def register(sub) -> None:
    p = sub.add_parser("simulate", help="nonlinear closed-loop simulation under pedestrian loading")
    p.add_argument("problem")
    p.add_argument("--load", required=True, choices=LOADS, help="load case ('all': the standard set)")
    p.add_argument("--class", dest="traffic_class", default="TC3", help="HiVoSS traffic class for --load crowd (TC1…TC5)")
    p.add_argument("--pacing-hz", type=float, help="pacing frequency (default: resonance with mode 1 or its second harmonic)")
    p.add_argument("--speed", type=float, help="walking/running speed in m/s (0: on the spot)")
    p.add_argument("--position", type=float, help="start or standing position in m")
    p.add_argument("--duration", type=float, help="simulated time in s")
    p.add_argument("--group-size", type=int, default=2, help="people jumping together (--load jump; default 2)")
    p.add_argument("--mode", type=int, default=1, help="mode of the initial deflection (--load free)")
    p.add_argument("--amplitude", type=float, default=0.01, help="midspan amplitude of the initial deflection in m (--load free)")
    p.add_argument("--controller", metavar="JSON", help="tuning result (default: results/<problem>/tuning.json, else [controller])")
    p.add_argument("--no-noise", action="store_true", help="switch the accelerometer noise off")
    p.add_argument("--backend", choices=("c", "python"), default="c", help="compiled loop (default) or the Python reference")
    p.add_argument("--no-figures", action="store_true")
    add_common(p)
    p.set_defaults(run=run)


def resolve_controller(problem, path: str | None, results_base: str, show_progress: bool = True):
    """(ControllerChoice, description): explicit tuning file, default tuning.json, or [controller]."""
    from ribbonopt.cli.export_cmd import load_controller_choice
    from ribbonopt.control.tuned_controller import ControllerChoice
    from ribbonopt.control.structure import ControllerParams
    from ribbonopt.errors import ProblemError

    default = Path(results_base) / problem.name / "tuning.json"
    if path or default.exists():
        choice, _ = load_controller_choice(problem, path, results_base, show_progress)
        return choice, f"tuning {path or default}"
    mc = problem.controller
    if mc is None:
        raise ProblemError(f"no controller: run 'ribbonopt tune {problem.source_file}', pass --controller, "
                           "or give a [controller] section", file=problem.source_file, key="controller")
    names_a, names_s = [a.name for a in problem.actuators], [s.name for s in problem.sensors]
    params = ControllerParams((mc.gain_Ns_per_m,), mc.delay_s, mc.highpass_hz, mc.lowpass_hz, mc.variant,
                              sign_ref_hz(problem), (mc.sign,), problem.muscle.control.sample_time_s)
    return (ControllerChoice(params, names_a.index(mc.actuator) if mc.actuator else 0,
                             names_s.index(mc.sensor) if mc.sensor else 0, problem.source_file),
            f"[controller] of {problem.source_file}")


def sign_ref_hz(problem) -> float:
    from ribbonopt.model.analysis import analyse_model

    return float(analyse_model(problem).modes.frequencies_hz[0])


def _cases(args, problem):
    from ribbonopt.simulate.loads import LoadCase

    sim = problem.simulation
    kinds = [k for k, _ in STANDARD_CASES] if args.load == "all" else [args.load]
    out = []
    for k in kinds:
        dur = args.duration if args.duration is not None else sim.duration_s or {"free": 20.0, "walk": 40.0, "run": 25.0, "jump": 20.0, "crowd": 40.0}[k]
        out.append(LoadCase(kind=k, duration_s=dur, pacing_hz=args.pacing_hz, speed_m_per_s=args.speed,
                            position_m=args.position, pedestrian_mass_kg=sim.pedestrian_mass_kg,
                            group_size=args.group_size, traffic_class=args.traffic_class,
                            initial_mode=args.mode, initial_amplitude_m=args.amplitude,
                            name=k if k != "crowd" else f"crowd_{args.traffic_class}"))
    return out


def _npz(series) -> bytes:
    import numpy as np

    buf = io.BytesIO()
    np.savez_compressed(buf, **series)
    return buf.getvalue()


def run(args) -> int:
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from ribbonopt.io.atomic import save_figure, write_bytes, write_json
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.simulate.case import Simulator
    from ribbonopt.simulate.loads import validate

    problem = load_problem(args.problem)
    cases = _cases(args, problem)
    for c in cases:  # every load is checked before anything runs or is written
        validate(c, problem.bridge.length_m, source="command line")
    choice, where = resolve_controller(problem, args.controller, args.results, not args.json)
    out_base = results_dir(args, problem.name) / "simulation"
    con = console()
    summaries = []
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=con,
                  transient=True, disable=args.json) as prog:
        task = prog.add_task("compiling the closed loop", total=None)
        noise = 0.0 if args.no_noise else problem.simulation.sensor_noise_m_per_s2
        sim = Simulator(problem, choice, backend=args.backend, noise_rms_m_per_s2=noise, seed=problem.simulation.seed)
        for case in cases:
            res = sim.simulate(case, progress=lambda s: prog.update(task, description=s))
            js = {"problem": problem.name, "controller": where, **res.to_json()}
            d = out_base / case.label
            series = {"t_s": res.runs[0].series.t_s}
            for r in res.runs:
                for k, (lo, hi) in res.slices.items():
                    series[f"{r.label}_{k}"] = r.series.y[:, lo:hi]
                series[f"{r.label}_spool"] = r.series.spool
                series[f"{r.label}_force_ref_N"] = r.series.force_ref_N
                series[f"{r.label}_status"] = r.series.status
            if not args.no_figures:
                from ribbonopt.report.simulation_figures import acceleration_figure, actuator_figure, spectrum_figure

                prog.update(task, description=f"{case.label}: figures")
                save_figure(d / "acceleration.png", acceleration_figure(res))
                save_figure(d / "spectrum.png", spectrum_figure(res))
                save_figure(d / "actuator.png", actuator_figure(res, problem))
            write_bytes(d / "timeseries.npz", _npz(series))
            write_json(d / "simulation.json", js)
            summaries.append({**js, "case": case.label})
    if len(summaries) > 1:
        if not args.no_figures:
            from ribbonopt.report.simulation_figures import comfort_figure

            save_figure(out_base / "comfort_summary.png", comfort_figure(summaries))
        write_json(out_base / "summary.json", {"problem": problem.name, "cases": summaries})
    if args.json:
        emit_json(summaries[0] if len(summaries) == 1 else {"problem": problem.name, "cases": summaries})
        return 0
    from rich.table import Table

    t = Table(title=f"{problem.name}: simulation ({where})")
    for c in ("case", "peak uncontrolled", "peak controlled", "reduction", "class before → after", "muscle force range", "wall time"):
        t.add_column(c, justify="left" if c == "case" else "right")
    for s in summaries:
        u, c = s["runs"]["uncontrolled"], s["runs"]["controlled"]
        t.add_row(s["case"], f"{u['peak_acceleration_m_per_s2']:.3f} m/s²", f"{c['peak_acceleration_m_per_s2']:.3f} m/s²",
                  f"{s['reduction_peak_percent']:.0f} %", f"{u['comfort_class']} → {c['comfort_class']}",
                  f"{c['muscle_force_min_N']:.0f}–{c['muscle_force_max_N']:.0f} N", f"{s['wall_time_s']:.2f} s")
    con.print(t)
    con.print(f"wrote {out_base}")
    return 0
