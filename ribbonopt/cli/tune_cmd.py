"""``ribbonopt tune PROBLEM.toml``: robust tuning of the delayed feedback."""

from __future__ import annotations

from ribbonopt.cli.common import add_figure_format, figures_arg, add_common, console, emit_json, stage_line, problem_results, progress_console, progress_off

__all__ = ["register"]


def register(sub) -> None:
    p = sub.add_parser("tune", help="robust tuning of gain, delay and filter over pedestrian scenarios")
    p.add_argument("problem")
    p.add_argument("--no-certify", action="store_true", help="skip held-out verification and the LMI certificate")
    p.add_argument("--no-figures", action="store_true", help="write no figures (the JSON results only; faster)")
    add_figure_format(p)
    add_common(p)
    p.set_defaults(run=run)


def _duration(s: float) -> str:
    return f"{s:.0f} s" if s < 90 else f"{s / 60:.0f} min"


def run(args) -> int:
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    import time

    from ribbonopt.problem.loader import load_problem
    from ribbonopt.stages.tune import start_force_loop

    problem = load_problem(args.problem)
    force_loop = start_force_loop(problem)  # beside the tuner's imports below

    from ribbonopt.control.tuner.progress import StageCounter, remaining_estimate_s
    from ribbonopt.control.tuner.tuning import tuning_strategy
    from ribbonopt.stages.tune import tuning_plan, tuning_weights, write_tuning

    con = console()
    figures, certify = figures_arg(args), not args.no_certify
    plan = tuning_plan(problem, figures=figures, certify=certify)
    counter = StageCounter(plan, tuning_weights(problem, plan))
    t0 = time.perf_counter()
    with Progress(SpinnerColumn(), TextColumn("stage {task.fields[k]} of {task.fields[n]}"), BarColumn(),
                  TextColumn("{task.description}"), TimeElapsedColumn(), TextColumn("{task.fields[eta]}"),
                  console=progress_console(), transient=True, disable=progress_off(args)) as prog:
        # the bar moves by each stage's expected share of the work, not by stage count
        task = prog.add_task("tuning", total=counter.total_weight, completed=0, k=0, n=len(plan), eta="")

        def say(stage: str) -> None:
            k, n = counter(stage)
            stage_line(args, "tune", k, n, stage)
            left = remaining_estimate_s(time.perf_counter() - t0, counter.done_weight, counter.total_weight)
            prog.update(task, description=stage, completed=counter.done_weight, total=counter.total_weight, k=k, n=n,
                        eta="" if left is None else f"about {_duration(left)} left")

        res, js = write_tuning(problem, problem_results(args, problem), figures=figures, certify=certify,
                               progress=say, force_loop=force_loop)
    out = problem_results(args, problem)
    if args.json:
        emit_json(js)
        return 0
    _SUMMARIES[tuning_strategy(problem).name](con, res, js, out)
    return 0


def structure_lines(rows) -> list[str]:
    """The structure search's rows (tuning.json ``structure_search``) as the summary's lines."""
    out = []
    for r in rows:
        if not r["feasible"]:
            out.append(f"  structure {r['structure']}: no useful design")
        elif r.get("worst_case_zeta1") is None:
            out.append(f"  structure {r['structure']}: ranked at ζ₁ {100 * r['ranking_worst_case_zeta1']:.2f} % on the "
                       f"initial design set, not a finalist, {r['c_cost']['operations']} operations per sample")
        else:
            out.append(f"  structure {r['structure']}: worst case ζ₁ {100 * r['worst_case_zeta1']:.2f} %, "
                       f"{r['c_cost']['operations']} operations per sample"
                       + (" [bold](chosen)[/bold]" if r.get("chosen") else ""))
    return out


def _print_single(con, res, js, out) -> None:
    from rich.markup import escape  # rich loads in the commands that print, not with the parser

    p = res.params
    con.print(f"[bold]{p.variant} feedback[/bold]: gain {p.gains_Ns_per_m[0]:.0f} N s/m (sign {p.signs[0]:+.0f}), "
              f"delay {1e3 * p.delay_s:.1f} ms, filter {p.highpass_hz:g}–{p.lowpass_hz:.2f} Hz"
              + ("" if p.default_filter else f", structure {p.structure}"))
    for line in structure_lines(js.get("structure_search") or ()):
        con.print(line)
    if js.get("binding"):
        con.print("binding: " + "; ".join(js["binding"]))
    con.print(f"mode-1 damping: open loop {100 * res.open_loop_zeta1:.2f} %, nominal {100 * res.nominal_zeta1:.2f} %, "
              f"worst case {100 * res.worst_case_zeta1:.2f} % ({res.worst_scenario.name}) over {len(res.scenario_names)} scenarios")
    stroke = ("" if res.stroke_ratio is None else
              f", stroke {1e3 * res.stroke_at_design_response_m:.1f} mm of the {1e3 * res.stroke_limit_m:g} mm held "
              f"({100 * res.stroke_ratio:.0f} %; {escape(res.stroke_limit_reason)})")
    con.print(f"other modes ≥ {100 * res.min_other_zeta:.3f} %; force {res.force_amplitude_N:.0f} N of {res.force_available_N:.0f} N "
              f"({100 * res.force_amplitude_N / res.force_available_N:.0f} %){stroke} at the design response")
    if res.heldout is not None:
        con.print(f"held-out: {res.heldout.zeta.shape[0]} random scenarios (half of them groups), worst ζ₁ "
                  f"{100 * res.heldout.zeta[:, 0].min():.2f} %, constraints {'hold' if res.heldout_ok else 'VIOLATED'}")
    ev = res.evidence
    if ev.get("count"):
        con.print(f"closing scan: {ev['count']} scenarios ({ev['method']}), worst ζ₁ {100 * ev['worst_zeta1']:.2f} %; "
                  + ("none below the reported worst case" if ev["shortfall_pp"] == 0 else
                     f"[yellow]{ev['shortfall_pp']:.3f} pp below the reported worst case[/yellow]"))
    if res.certificate is not None:
        con.print(f"saturation: {res.certificate.message}")
    unc = js.get("uncertainty")
    if unc and unc["corners"]:
        bc = unc.get("box_check") or {}
        d, g = unc["extra_loop_delay_ms"], unc["actuator_gain_range"]
        con.print(f"declared uncertainty: loop delay {d[0]:+g} … {d[1]:+g} ms, gain × {g[0]:g} … {g[1]:g}; "
                  f"{len(unc['corners'])} corners" + (f", {bc['checks']} checks of every design scenario at every "
                  f"corner: floors {'hold' if bc['all_floors_hold'] else '[red]VIOLATED[/red]'}" if bc else ""))
    pc = (unc or {}).get("plant_check")
    if pc:
        con.print(f"declared plant uncertainty: {len(unc['plant_variants'])} vertices (bridge, force loop, timing); "
                  f"{pc['checks']} checks of every design scenario on every vertex at every corner, worst ζ₁ "
                  f"{100 * pc['worst_zeta1']:.2f} % ({pc['worst_row']}): floors "
                  f"{'hold' if pc['all_floors_hold'] else '[red]VIOLATED[/red]'}")
        if pc.get("interior_search"):
            from ribbonopt.report.design_report import interior_search_text

            con.print(interior_search_text(pc["interior_search"]))
    jm = js.get("jitter_margin")
    if jm:
        con.print(f"jitter margin: any pattern of 0 … {jm['certified_whole_samples']} samples of extra loop delay is "
                  f"stable ({jm['margin_ms']:.2f} ms, least on {jm['scenario']!r})"
                  + (f"; declared jitter ±{jm['declared_jitter_ms']:g} ms "
                     f"{'covered' if jm['declared_jitter_covered'] else '[red]NOT covered[/red]'}"
                     if jm["declared_jitter_ms"] else ""))
    from ribbonopt.control.checks.margins import describe_instability_margins, describe_tolerance

    if js.get("margins"):
        con.print(f"margin to the floor: {describe_tolerance(js['margins'])}")
    if js.get("loop_margins"):
        con.print(f"margin to instability: {describe_instability_margins(js['loop_margins'])}")
    if js.get("margin_goal"):
        from ribbonopt.control.checks.margin_goal import describe_margin_goal

        con.print(f"margin goal: {describe_margin_goal(js['margin_goal'])}")
    cc = js["continuous_check"]
    con.print(f"continuous loop with exact delay: ζ₁ {100 * cc['zeta1_continuous']:.3f} % (discrete {100 * res.nominal_zeta1:.3f} %)")
    con.print(f"wrote {out / 'tuning.json'}")


def _print_joint(con, res, js, out) -> None:
    for c in res.controller.channels:
        p = res.controller.channel_params(res.controller.modes.index(c.mode))
        con.print(f"[bold]mode {c.mode}[/bold]: {c.variant} feedback, gain {c.gain_Ns_per_m:.0f} N s/m (sign "
                  f"{c.sign:+.0f}), delay {1e3 * c.delay_s:.1f} ms, filter {res.controller.highpass_hz:g}–"
                  f"{c.lowpass_hz:.2f} Hz" + ("" if p.default_filter else f", {p.structure}"))
    wc = js["worst_case"]
    per = ", ".join(f"ζ{m} {100 * wc['per_mode'][m - 1]:.2f} % (open loop {100 * wc['open_loop_per_mode'][m - 1]:.2f} %)"
                    for m in res.controller.modes)
    con.print(f"worst case over {len(js['scenarios'])} design scenarios: {per}")
    con.print("binding: " + "; ".join(js["binding"]))
    forces = ", ".join(f"{100 * r:.0f} %" for r in js["force_ratio_per_pair"])
    con.print(f"force demand per pair at the design response: {forces} of the range")
    ho = js.get("heldout") or {}
    if ho:
        con.print(f"held-out: {ho['count']} scenarios (half of them groups"
                  f"{', each at a random point of the loop box' if ho.get('at_random_corners') else ''}), worst "
                  f"target-mode ζ {100 * ho['worst_objective']:.2f} %, floors "
                  f"{'hold' if ho['floors_hold'] else '[red]VIOLATED[/red]'}")
    box = (js.get("uncertainty") or {}).get("box_check")
    if box:
        con.print(f"every design scenario at every corner of the loop box ({box['checks']}): worst target-mode ζ "
                  f"{100 * box['worst_objective']:.2f} % ({box['worst_row']}), floors "
                  f"{'hold' if box['all_floors_hold'] else '[red]VIOLATED[/red]'}")
    fc = js.get("full_eigenvalue_check")
    if fc:
        con.print(f"full eigenvalues of the exact closed loop ({fc['controller_states']} controller states): "
                  f"spectral radius {fc['spectral_radius']:.6f}, poles agree to {fc['largest_pole_distance']:.1e}")
    cc = js.get("continuous_check")
    if cc:
        per = ", ".join(f"ζ{m} {100 * c['zeta_continuous']:.3f} % (discrete {100 * c['zeta_discrete']:.3f} %)"
                        for m, c in zip(res.controller.modes, cc["modes"]))
        con.print(f"continuous loop with exact delays, empty deck: {per}")
    if js.get("certificate"):
        con.print(f"saturation: {js['certificate']['message']}")
    if js.get("pareto"):
        con.print(f"Pareto front ζ1 / ζ2: {len(js['pareto']['points'])} designs, see {out / 'pareto.md'}")
    con.print(f"wrote {out / 'tuning.json'}")


#: the summary printed per :data:`~ribbonopt.control.tuner.tuning.STRATEGIES` name
_SUMMARIES = {"single": _print_single, "joint": _print_joint}
