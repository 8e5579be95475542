"""``ribbonopt simulate PROBLEM.toml --load KIND``: nonlinear closed-loop simulation."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.cli.common import add_figure_format, figures_arg, add_common, console, emit_json, problem_results, progress_console, progress_off

__all__ = ["register", "resolve_controller"]


def _loads():
    from ribbonopt.simulate.loads import LOAD_KINDS

    return (*LOAD_KINDS, "all")


def _codes():
    from ribbonopt.codes import DESIGN_CODES

    return tuple(DESIGN_CODES)


def register(sub) -> None:
    p = sub.add_parser("simulate", help="nonlinear closed-loop simulation under pedestrian loading")
    p.add_argument("problem")
    p.add_argument("--load", required=True, choices=_loads(), help="load case ('all': every kind the design code defines)")
    p.add_argument("--class", dest="traffic_class", default=None, help="HiVoSS traffic class for --load crowd (TC1…TC5; default: the problem's [simulation] hivoss_traffic_class)")
    p.add_argument("--design-code", choices=_codes(), help="loads and verdicts by this code (default: the problem's "
                   "[simulation] design_code)")
    p.add_argument("--pacing-hz", type=float, help="pacing frequency (default: resonance with mode 1 or its second harmonic)")
    p.add_argument("--speed", type=float, help="walking/running speed in m/s (0: on the spot)")
    p.add_argument("--position", type=float, help="start or standing position in m")
    p.add_argument("--duration", type=float, help="simulated time in s, 1 to 3600 (the codes' running rms is over 1 s)")
    p.add_argument("--group-size", type=int, default=2, help="people jumping together (--load jump; default 2)")
    p.add_argument("--mode", type=int, default=1, help="mode of the initial deflection (--load free)")
    p.add_argument("--amplitude", type=float, default=0.01, help="midspan amplitude of the initial deflection in m (--load free)")
    p.add_argument("--tuning", "--controller", dest="controller", metavar="JSON",
                   help="tuning result, as export's --tuning (default: results/<problem>/tuning.json, else "
                        "[controller]; --controller is the older name)")
    p.add_argument("--no-noise", action="store_true", help="switch the accelerometer noise off")
    p.add_argument("--backend", choices=("c", "python"), default="c", help="compiled loop (default) or the Python reference")
    p.add_argument("--no-figures", action="store_true", help="write no figures (the JSON results only; faster)")
    add_figure_format(p)
    p.add_argument("--nominal-only", action="store_true",
                   help="simulate the model only, not also every vertex of the bridge's declared uncertainty "
                        "([tuning] prestress, bearing stiffness, mass ranges; the verdict is then the model's)")
    add_common(p)
    p.set_defaults(run=run)


def resolve_controller(problem, path: str | None, results_base: str, show_progress: bool = True):
    """(Controller, description): explicit tuning file, default tuning.json, or [controller]."""
    from ribbonopt.cli.export_cmd import load_controller_choice
    from ribbonopt.control.controller import Controller
    from ribbonopt.control.loop.structure import ControllerParams
    from ribbonopt.errors import ProblemError

    default = Path(results_base) / problem.name / "tuning.json"
    if path or default.exists():
        choice, _ = load_controller_choice(problem, path, results_base, show_progress)
        return choice, f"tuning {path or default}"
    mc = problem.controller
    if mc is None:
        from ribbonopt.cli.common import study_design_hint

        raise ProblemError(f"no controller: run 'ribbonopt tune {problem.source_file}', pass --controller, "
                           f"or give a [controller] section{study_design_hint(results_base, problem)}",
                           file=problem.source_file, key="controller")
    names_a, names_s = [a.name for a in problem.actuators], [s.name for s in problem.sensors]
    params = ControllerParams((mc.gain_Ns_per_m,), mc.delay_s, mc.highpass_hz, mc.lowpass_hz, mc.variant,
                              sign_ref_hz(problem), (mc.sign,),
                              problem.tuning.sample_time_s if problem.muscle is None else problem.muscle.control.sample_time_s)
    if mc.structure != "first_order":
        from ribbonopt.control.loop.filters import StructureError
        from ribbonopt.control.tuner.structures import structure_base
        from ribbonopt.model.analysis import analyse_model

        try:
            params = structure_base(mc.structure, analyse_model(problem).modes.frequencies_hz).apply(params)
        except StructureError as exc:
            raise ProblemError(str(exc), file=problem.source_file, key="controller.structure") from None
    return (Controller.single_loop(params, problem, names_a.index(mc.actuator) if mc.actuator else 0,
                                   names_s.index(mc.sensor) if mc.sensor else 0, problem.source_file),
            f"[controller] of {problem.source_file}")


def sign_ref_hz(problem) -> float:
    from ribbonopt.model.analysis import analyse_model

    return float(analyse_model(problem).modes.frequencies_hz[0])


def _cases(args, problem):
    from ribbonopt.simulate.loads import load_cases

    return load_cases(problem, None if args.load == "all" else (args.load,), duration_s=args.duration,
                      traffic_class=args.traffic_class, pacing_hz=args.pacing_hz, speed_m_per_s=args.speed,
                      position_m=args.position, group_size=args.group_size, initial_mode=args.mode,
                      initial_amplitude_m=args.amplitude)


def _actuator_cell(run: dict) -> str:
    if run.get("actuator_kind") == "inertial":  # a proof mass: its travel and the coil's command, with the limits
        return (f"{1e3 * run['peak_stroke_m']:.1f}/{1e3 * run['stroke_limit_m']:.0f} mm, "
                f"{run['peak_command_N']:.0f}/{run['force_limit_N']:.0f} N")
    return f"{run['muscle_force_min_N']:.0f}–{run['muscle_force_max_N']:.0f} N"


def run(args) -> int:
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from ribbonopt.problem.loader import load_problem
    from ribbonopt.simulate.loads import validate
    from ribbonopt.stages.simulate import write_simulations

    problem = load_problem(args.problem)
    if args.design_code:
        import dataclasses

        problem = dataclasses.replace(problem, simulation=dataclasses.replace(problem.simulation,
                                                                              design_code=args.design_code))
    cases = _cases(args, problem)
    for c in cases:  # every load is checked before anything runs or is written
        validate(c, problem.bridge.length_m, source="command line")
    folder = problem_results(args, problem)
    choice, where = resolve_controller(problem, args.controller, args.results, not progress_off(args))
    out_base = folder / "simulation"
    con = console()
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=progress_console(),
                  transient=True, disable=progress_off(args)) as prog:
        task = prog.add_task("compiling the closed loop", total=None)
        summaries = write_simulations(problem, folder, cases, choice, where, backend=args.backend,
                                      noise_rms_m_per_s2=0.0 if args.no_noise else None, figures=figures_arg(args),
                                      progress=lambda s: prog.update(task, description=s),
                                      uncertainty=not args.nominal_only)
    from ribbonopt.cli.verdict_out import print_verdict, verdict_status
    from ribbonopt.simulate.verdict import study_verdict

    verdict = study_verdict(summaries, problem.simulation.code_options(), problem.study.comfort_goal)
    if args.json:
        v = {"verdict": verdict.to_json()}
        emit_json({**v, **summaries[0]} if len(summaries) == 1 else {**v, "problem": problem.name, "cases": summaries})
        return verdict_status(verdict)
    from rich.table import Table

    code = problem.simulation.design_code
    ranged = verdict.uncertainty != ""  # then this table is the model's, the verdict below the worst vertex's
    from rich.markup import escape

    # escaped: rich would take "[controller] of …" for markup and drop it
    t = Table(title=escape(f"{problem.name}: simulation ({where}; loads and verdicts: {code})")
                    + ("; the model, the verdict below holds every vertex" if ranged else ""))
    for c in ("case", "peak uncontrolled", "peak controlled", "reduction", f"{code} class before → after",
              "model meets" if ranged else "controlled meets",
              "peak stroke, command" if problem.inertial is not None else "muscle force range", "wall time"):
        t.add_column(c, justify="left" if c == "case" else "right")
    for s in summaries:
        u, c = s["runs"]["uncontrolled"], s["runs"]["controlled"]
        t.add_row(s["case"], f"{u['peak_acceleration_m_per_s2']:.3f} m/s²", f"{c['peak_acceleration_m_per_s2']:.3f} m/s²",
                  f"{s['reduction_peak_percent']:.0f} %", f"{u['verdict']['class']} → {c['verdict']['class']}",
                  ("yes" if c["verdict"]["passes"] else "no") + f" (limit {c['verdict']['limit_m_per_s2']:g} m/s²)",
                  _actuator_cell(c), f"{s['wall_time_s']:.2f} s")
    con.print(t)
    if len(problem.sensors) > 1:  # the table's peak is the midspan's; a mode with a node there peaks elsewhere
        for s in summaries:
            u, c = (s["runs"][k].get("peak_by_sensor_m_per_s2") or {} for k in ("uncontrolled", "controlled"))
            if u and c:
                each = ", ".join(f"{k} {u[k]:.2f} → {c[k]:.2f} ({-s['reduction_peak_by_sensor_percent'][k]:+.0f} %)"
                                 for k in u)
                con.print(f"{s['case']}: peak at the sensors, m/s²: {each}; the largest {max(u.values()):.2f} → "
                          f"{max(c.values()):.2f} ({-s['reduction_peak_over_sensors_percent']:+.0f} %)")
    print_verdict(con, verdict)
    con.print(f"wrote {out_base}")
    return verdict_status(verdict)
