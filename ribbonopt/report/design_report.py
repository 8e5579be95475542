"""The design report of a study: one HTML from the files under ``results/<problem>/``,
readable without running anything: PNG and SVG figures embedded (self-contained), PDF
figures linked to their files beside it (browsers embed a PDF poorly)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from ribbonopt.actuator.artefact import read_force_loop_response
from ribbonopt.codegen.manifest import read_manifest
from ribbonopt.control.checks.margins import describe_instability_margins, describe_tolerance
from ribbonopt.control.controller import MULTIMODE_KIND, read_tuned_controller
from ribbonopt.identify.artefact import read_identification_record
from ribbonopt.model.artefact import read_model_record
from ribbonopt.report import modal_section as ms
from ribbonopt.report.html import embedded_figure, esc, linked_figure, page, table
from ribbonopt.report.multimode_section import multimode_controller_section
from ribbonopt.simulate.artefact import read_simulation_summary

__all__ = ["design_report"]


class _Figures:
    """A stage's figure (named as its PNG) in the format the study drew it in: embedded,
    or for a PDF linked relative to the report's folder; nothing when it was not drawn."""

    def __init__(self, fmt: str, report_folder: Path):
        self.fmt, self.base = fmt, Path(report_folder)

    def __call__(self, path: Path, caption: str) -> str:
        from ribbonopt.io.atomic import figure_file

        f = figure_file(path, self.fmt)
        if not f.exists():
            return ""
        if self.fmt == "pdf":
            return linked_figure(Path(os.path.relpath(f, self.base)).as_posix(), caption)
        return embedded_figure(f.read_bytes(), self.fmt, caption)


def _doc(record) -> dict:
    """A stage's document as its one reader checked it ({} when the stage did not run)."""
    return {} if record is None else record.document


def _js(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def design_report(problem, folder: Path, *, study_folder: Path | None = None, figure_format: str = "png") -> str:
    """The report of ``problem``'s results in ``folder``; a study that identified the bridge
    passes its own folder as ``study_folder`` (the identification and the model as first
    built are there; ``folder`` holds the design's: the fitted model, tuning, simulations,
    package). The report is written to ``study_folder`` (else ``folder``): a PDF figure's
    link is relative to it. ``figure_format``: the format the stages drew their figures in."""
    folder = Path(folder)
    home = Path(study_folder) if study_folder is not None else folder
    _img = _Figures(figure_format, home)
    secs = []
    m = _doc(read_model_record(folder, missing_ok=True)) or _doc(read_model_record(home, missing_ok=True))
    b = problem.bridge
    modal = b.kind == "modal"
    if modal:
        secs.append(ms.modal_bridge_section(problem, m, lambda name: _img(folder / name, "mode shapes")
                                            or _img(home / name, "mode shapes")))
    else:
        secs.append(("The bridge and its model", (
            f"<p>{esc(problem.description)}</p>"
            f"<p>{b.plate_count} rigid plates, span {b.length_m:.2f} m, mass {b.total_mass_kg:.0f} kg, prestress "
            f"{b.prestress_N / 1e3:.1f} kN, bearing stiffness {b.bearing_stiffness_N_per_m / 1e6:.3g} MN/m; midspan sag "
            f"{m.get('midspan_sag_m', float('nan')):.4f} m. Problem file <code>{esc(problem.source_file)}</code>.</p>"
            + table(["mode", "type", "frequency (Hz)", "modal mass (kg)", "damping (%)"],
                    [[i + 1, t, f"{f:.3f}", f"{mm:.0f}", f"{100 * z:.2f}"] for i, (f, t, mm, z) in
                     enumerate(zip(m.get("frequencies_hz", []), m.get("mode_types", []), m.get("modal_masses_kg", []),
                                   m.get("damping_ratios", [])))])
            + (_img(folder / "mode_shapes.png", "mode shapes") or _img(home / "mode_shapes.png", "mode shapes")))))
    ident = _doc(read_identification_record(home, missing_ok=True))
    if ident:
        ff = ident.get("frequency_fit") or {}
        rows = [[k, f"{v:.6g}", "[{:.4g}, {:.4g}]".format(*ff["ci95"][k])] for k, v in (ff.get("values") or {}).items()]
        md = ident.get("modal_damping") or {}
        secs.append(("Identification", (
            (f"<p>Fitted to the measured frequencies '{esc(ff.get('configuration'))}'.</p>" + table(["parameter", "fitted", "95 % interval"], rows)
             + table(["mode", "measured (Hz)", "fitted model (Hz)", "residual (%)"],
                     [[x["mode"], f"{x['measured_hz']:.3f}", f"{x['fitted_hz']:.3f}", f"{x['residual_percent']:+.2f}"]
                      for x in ff.get("modes", [])]) if ff else "<p>No frequency fit.</p>")
            + (table(["mode", "ζ (%)", "95 % interval (%)"], [[k, f"{100 * v['zeta']:.3f}",
                                                              f"[{100 * v['ci95'][0]:.3f}, {100 * v['ci95'][1]:.3f}]"]
                                                             for k, v in md.items()]) if md else "")
            + "".join(f"<p class='warn'>{esc(w)}</p>" for w in ident.get("warnings", []))
            + _img(home / "identification" / "frequencies.png", "measured and model frequencies")
            + ("<p>The full identification report: <a href='identification/report.html'>"
               "<code>identification/report.html</code></a>.</p>"
               if (home / "identification" / "report.html").is_file() else ""))))
    act = read_force_loop_response(folder, missing_ok=True) or {}
    if problem.inertial is not None:
        secs.append(ms.inertial_actuator_section(problem))
    elif act:
        secs.append(("The actuator", (
            f"<p>Two pneumatic muscles per pair, exact-linearisation force loop: −3 dB bandwidth "
            f"{act.get('bandwidth_hz', float('nan')):.1f} Hz; reduced model (1 + a s)/(1 + b s + c s²)·e^(−sθ) with "
            f"a = {1e3 * act['equivalent_a_s']:.2f} ms, b = {1e3 * act['equivalent_b_s']:.2f} ms, "
            f"c = {1e6 * act['equivalent_c_s2']:.1f} ms², θ = {1e3 * act['equivalent_delay_s']:.2f} ms; maximum muscle force "
            f"{act.get('max_muscle_force_N', float('nan')):.0f} N.</p>"
            + _img(folder / "actuator" / "force_loop_frf.png", "force-loop frequency response"))))
    tc = read_tuned_controller(folder / "tuning.json")[0] if (folder / "tuning.json").is_file() else None
    tun = _doc(tc)  # the figures the tuning reports; the controller itself is tc's, typed
    if tun and (tun.get("loop") or {}).get("kind") == MULTIMODE_KIND:
        secs.append(multimode_controller_section(tc.choice(problem), tun, _img, folder))
    elif tun:
        p = tc.params
        cert = tun.get("certificate") or {}
        ho = tun.get("heldout") or {}
        secs.append(("The tuned controller and its certificates", (
            table(["quantity", "value"], [
                ["variant", p.variant], ["gain", f"{p.gains_Ns_per_m[0]:.0f} N s/m (sign {p.signs[0]:+.0f})"],
                ["delay", f"{1e3 * p.delay_s:.1f} ms"],
                ["filter", f"{p.highpass_hz:g}–{p.lowpass_hz:.3g} Hz"
                 + ("" if p.default_filter else f", structure {esc(p.structure)}")],
                ["loop", (tun.get("loop") or {}).get("kind", "single")],
                ["objective", _objective_text(tun.get("objective"))],
                ["mode-1 damping, open loop", f"{100 * tun['open_loop_zeta1']:.2f} %"],
                ["mode-1 damping, empty bridge", f"{100 * tun['nominal_zeta1']:.2f} %"],
                ["mode-1 damping, worst case", f"{100 * tun['worst_case_zeta1']:.2f} % ({esc(tun['worst_scenario']['name'])})"],
                ["scenario space", _space_text(tun.get("scenario_space"))],
                ["evidence for the worst case", _evidence_text(tun.get("worst_case_evidence"), ho)],
                ["other modes, lowest", f"{100 * tun['min_other_zeta']:.3f} %"],
                ["force at the design response", f"{tun['force_amplitude_at_design_response_N']:.0f} of {tun['force_available_N']:.0f} N"],
                *([["stroke at the design response", f"{1e3 * tun['stroke_at_design_response_m']:.1f} of "
                    f"{1e3 * tun['stroke_limit_m']:g} mm held ({100 * tun['stroke_ratio']:.0f} %)"
                    + (f"; held at {tun['stroke_limit_reason']}" if tun.get("stroke_limit_reason") else "")]]
                  if tun.get("stroke_limit_m") else []),
                ["held-out scenarios", f"{ho.get('count', 0)}, constraints {'hold' if ho.get('all_constraints_hold') else 'VIOLATED'}"
                 if ho else "not checked"],
                ["saturation certificate", esc(cert.get("message", "not computed"))],
                ["margin to the floor", esc(describe_tolerance(tun.get("margins")))],
                ["margin to instability", esc(describe_instability_margins(tun.get("loop_margins")))],
                ["declared uncertainty", esc(_uncertainty_text(tun.get("uncertainty")))],
                ["jitter margin", esc(_jitter_text(tun.get("jitter_margin")))],
            ])
            + _structure_search_table(tun.get("structure_search"), tun.get("binding"))
            + _img(folder / "tuning_plane.png", "worst-case mode-1 damping over gain and delay")
            + _img(folder / "loop_margins.png", "the loop's Bode plot with its margins to instability, and its "
                                                "Nyquist plot with the saturation certificate's sector line")
            + _img(folder / "margins.png", "each mode's worst damping against extra loop delay and gain: the "
                                           "margins to the floor")
            + _img(folder / "root_locus.png", "root locus across the empty deck, the worst scenario and the "
                                              "scenarios whose other modes bind")
            + _img(folder / "damping_per_mode.png", "damping of every mode in every scenario"))))
    sim = _doc(read_simulation_summary(folder, missing_ok=True))
    if sim:
        from ribbonopt.report.verdict_section import verdict_section
        from ribbonopt.simulate.verdict import study_verdict

        secs.insert(0, verdict_section(study_verdict(sim["cases"], problem.simulation.code_options(),
                                                     problem.study.comfort_goal)))
        rows = []
        for c in sim.get("cases", []):
            u, k = c["runs"]["uncontrolled"], c["runs"]["controlled"]
            rows.append([c["case"], f"{u['peak_acceleration_m_per_s2']:.3f}", f"{k['peak_acceleration_m_per_s2']:.3f}",
                         f"{c.get('reduction_peak_percent', 0):.0f} %", f"{u['comfort_class']} → {k['comfort_class']}",
                         ms.inertial_run_cell(k) if modal else f"{k['muscle_force_min_N']:.0f}–{k['muscle_force_max_N']:.0f}",
                         "yes" if k.get("within_model_range", True) and u.get("within_model_range", True) else "no"])
        from ribbonopt.codes import code_title

        code = problem.simulation.design_code
        what = ("The retained modes with the proof-mass actuators, their stroke and force limits acting, and the "
                "designed controller at its sample rate (docs/modal-bridge.md)" if modal else
                "Nonlinear plate chain with the muscles, their air and valves, and the generated controller at 1 kHz "
                "(docs/simulate.md)")
        secs.append(("Simulation and comfort", (
            f"<p>{what}; loads and verdicts by <code>{esc(code)}</code>: {esc(code_title(code))}. Peak "
            "midspan acceleration (m/s²) and HiVoSS comfort classes (shown under every code, for comparison; the "
            "verdict above is the code's):</p>"
            + table(["load case", "uncontrolled", "controlled", "reduction", "HiVoSS class",
                     "actuator" if modal else "muscle force (N)", "within model range"], rows)
            + _img(folder / "simulation" / "comfort_summary.png", "peak acceleration per load case")
            + "".join(_img(folder / "simulation" / c["case"] / "acceleration.png", f"{c['case']}: midspan acceleration")
                      for c in sim.get("cases", [])))))
    if modal and problem.inertial is not None and tc is not None and len(tc.choice(problem).channels) == 1:
        secs.append(ms.hivoss_steady_state_section(problem, tc.params))
    man = _doc(read_manifest(folder / "controller", missing_ok=True))
    if man:
        hc = _js(folder / "host_check.json")  # the study's C-against-twin run (study/pipeline.py)
        secs.append(("Generated code", (
            table(["item", "value"], [["generator", man["generator"]], ["problem SHA-256", man["problem_sha256"]],
                                      ["tuning SHA-256", man.get("tuning_sha256") or "–"],
                                      ["state (double / float)", f"{man['state_bytes_double']} / {man['state_bytes_float']} B"],
                                      ["median step (host)", f"{hc['median_step_ns']:.0f} ns" if hc else
                                       "not measured: no C compiler where the study ran"],
                                      ["C vs Python twin", _twin_text(hc) if hc else
                                       "not run: no C compiler where the study ran"]])
            + table(["file", "SHA-256"], [[k, v] for k, v in man["files"].items()]))))
    where = f" Its results: {folder}." if study_folder is not None and home != folder else ""
    return page(f"Design report: {problem.name}", secs, subtitle=f"Problem file {problem.source_file}.{where}")


def _twin_text(hc: dict) -> str:
    if "max_command_difference_N" in hc:  # inertial actuators: the coil commands
        return f"{hc['twin_steps']} steps, max command difference {hc['max_command_difference_N']:.2g} N"
    return f"{hc['twin_steps']} steps, max spool difference {hc['max_spool_difference']:.2g}"


def _structure_search_table(rows, binding=None) -> str:
    """The structures the tuner chose among (tuning.json ``structure_search``), the chosen one
    marked, and what binds the chosen design (``binding``)."""
    if not rows:
        return ""

    def fmt(v, spec, scale=1.0):
        return "–" if v is None else format(scale * v, spec)

    body = []
    for r in rows:
        cost = r.get("c_cost") or {}
        if not r.get("feasible"):
            body.append([esc(r["structure"]), "no useful design", "–", "–", "–", "–", "–", esc(r.get("reason", ""))])
            continue
        ranking = "–" if r.get("ranking_worst_case_zeta1") is None else f"{100 * r['ranking_worst_case_zeta1']:.2f} %"
        if r.get("worst_case_zeta1") is None:  # ranked, not among the finalists tuned in full
            body.append([esc(r["structure"]), "not a finalist", ranking, "–", "–",
                         f"{cost.get('operations', '–')} ops, {cost.get('bytes', '–')} B", f"{r['time_s']:.0f} s",
                         "not run"])
            continue
        body.append([esc(r["structure"]) + (" (chosen)" if r.get("chosen") else ""),
                     f"{100 * r['worst_case_zeta1']:.2f} %", ranking,
                     f"+{fmt(r.get('extra_delay_margin_ms'), '.1f')} ms, −{fmt(r.get('less_delay_margin_ms'), '.1f')} ms"
                     if r.get("less_delay_margin_ms") is not None else f"+{fmt(r.get('extra_delay_margin_ms'), '.1f')} ms",
                     f"×{fmt(r.get('gain_up_margin'), '.2f')}",
                     f"{cost.get('operations', '–')} ops, {cost.get('bytes', '–')} B",
                     f"{r['time_s']:.0f} s", "checks hold" if r.get("checks_hold") else "checks VIOLATED"])
    return ("<p>Filter structures over the same scenarios and declared uncertainty: each ranked by its "
            "quick design on the initial design set (ranking ζ₁: the start scan and IPOPT, no adversarial "
            "rounds), the finalists tuned in full (worst-case ζ₁ over the grown design set, margins: extra "
            "and less loop delay, and gain, every mode above its floor on the nominal rows; C cost: the "
            "filter's operations per sample and its coefficients and state in float):</p>"
            + table(["structure", "worst-case ζ₁", "ranking ζ₁", "delay margin", "gain margin", "C cost", "time",
                     "checks"], body)
            + ("<p>What binds the chosen design: " + esc("; ".join(binding)) + ".</p>" if binding else ""))


def _objective_text(obj) -> str:
    """What the tuner maximised, and its worst value when it is not ζ₁ itself."""
    if not obj or obj.get("kind", "worst_zeta1") == "worst_zeta1":
        return "worst-case mode-1 damping ratio"
    v, w = obj.get("worst_value"), obj.get("reference_rad_s")
    if v is None or w is None:
        return esc(str(obj.get("kind")))
    return f"worst-case mode-1 decay rate {v * w:.3f} 1/s (= {100 * v:.2f} % at ω₁ = {w:.3f} rad/s)"


def _space_text(space) -> str:
    if not space:
        return "–"
    lo, hi = space["mass_range_kg"]
    return (f"up to {space['max_count']} persons of {lo:g}–{hi:g} kg, at most {space['max_crowd_density_per_m2']:g} P/m² "
            f"on {space['deck_width_m']:g} m (neighbours ≥ {space['min_spacing_m']:.2f} m apart)")


def _uncertainty_text(unc) -> str:
    if not unc:
        return "none declared: the model as fitted"
    parts = []
    bc, pc = unc.get("box_check"), unc.get("plant_check")
    if unc.get("corners"):
        d, g = unc["extra_loop_delay_ms"], unc["actuator_gain_range"]
        parts.append(f"loop delay {d[0]:+g} … {d[1]:+g} ms and gain × {g[0]:g} … {g[1]:g}"
                     + (f": {bc['checks']} LAPACK checks, floors {'hold' if bc['all_floors_hold'] else 'VIOLATED'}"
                        if bc else ""))
    if unc.get("plant_variants"):
        parts.append(f"{len(unc['plant_variants'])} vertices of the bridge, force-loop and timing box"
                     + (f": {pc['checks']} checks, worst ζ₁ {100 * pc['worst_zeta1']:.2f} % ({pc['worst_row']}), floors "
                        f"{'hold' if pc['all_floors_hold'] else 'VIOLATED'}" if pc else ""))
        parts += [interior_search_text(pc.get("interior_search"))] if pc and pc.get("interior_search") else []
    return "; ".join(parts)


def interior_search_text(found: dict) -> str:
    """The compass searches into the box of plants (tuning.json's interior_search)."""
    z, m = found.get("zeta1"), found.get("margin")
    out = []
    if z:
        out.append(f"inside the box, compass searches from the {z['starts']} worst vertex rows ({z['evaluations']} "
                   f"rebuilt plants) reached ζ₁ {100 * z['worst_zeta1']:.2f} % at {z['found']}")
    if m:
        out.append(f"the least margin of another mode to its floor they reached is {100 * m['worst_margin_other_modes']:+.5f} "
                   f"pp at {m['found']}")
    return "; ".join(out)


def _jitter_text(jm) -> str:
    if not jm:
        return "not computed"
    return (f"any pattern of 0 … {jm['certified_whole_samples']} samples of extra delay is stable "
            f"({jm['margin_ms']:.2f} ms, least on {jm['scenario']})"
            + (f"; declared ±{jm['declared_jitter_ms']:g} ms {'covered' if jm['declared_jitter_covered'] else 'NOT covered'}"
               if jm.get("declared_jitter_ms") else ""))


def _evidence_text(ev, ho) -> str:
    """How the worst case was found and how much worse an unseen scenario came out."""
    if not ev or not ev.get("count"):
        return "adversarial search only (no closing scan)"
    # a scan scenario whose loop LAPACK finds unstable (where the mode-1 continuation gave
    # up) has ζ₁ = −inf, which the JSON holds as null: said as such, not as a number
    unconverged = ev.get("shortfall_pp") is None or ev.get("worst_zeta1") is None
    tail = ("on at least one scenario the closed loop is unstable (its eigenvalues by LAPACK, where the "
            "continuation gave up on mode 1): VIOLATED" if unconverged else
            "nowhere below the reported worst case" if ev["shortfall_pp"] == 0 else
            f"{ev['shortfall_pp']:.3f} pp below the reported worst case")
    worst = "not computed" if unconverged else f"{100 * ev['worst_zeta1']:.2f} %"
    n_ho = ho.get("count", 0) if ho else 0
    return esc(f"adversarial search over the declared space; then a closing scan of {ev['count']} scenarios "
               f"({ev['method']}: worst ζ₁ {worst}) and {n_ho} held-out ones: {tail}")
