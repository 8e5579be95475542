"""The simulate stage: per load case ``simulation/<case>/`` (summary, time series, figures),
and ``simulation/summary.json`` over several cases."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.stages.series import npz_bytes

__all__ = ["write_simulations"]


def write_simulations(problem, folder: Path, cases, choice, controller_label: str, *, backend: str = "c",
                      noise_rms_m_per_s2: float | None = None, figures: bool | str = True, progress=None,
                      uncertainty: bool = True) -> list[dict]:
    """One summary per load case (what ``simulation.json`` holds, with ``case``).

    ``uncertainty``: each case also at every vertex of the bridge's declared uncertainty
    (:mod:`ribbonopt.simulate.uncertainty`), its peaks' range in the case's ``uncertainty``."""
    from ribbonopt.io.atomic import figure_format, save_figure, write_bytes, write_json
    from ribbonopt.simulate.case import Simulator

    if problem.bridge.kind == "modal":
        from ribbonopt.stages.simulate_modal import write_modal_simulations

        return write_modal_simulations(problem, folder, cases, choice, controller_label,
                                       noise_rms_m_per_s2=noise_rms_m_per_s2, figures=figures, progress=progress)
    problem.require_plate_chain("'ribbonopt simulate' (the design codes' load cases)")
    say = progress or (lambda s: None)
    fmt = figure_format(figures)
    out_base = Path(folder) / "simulation"
    noise = problem.simulation.sensor_noise_m_per_s2 if noise_rms_m_per_s2 is None else noise_rms_m_per_s2
    sim = Simulator(problem, choice, backend=backend, noise_rms_m_per_s2=noise, seed=problem.simulation.seed)
    from ribbonopt.simulate.uncertainty import VertexRuns, box_text, simulated_variants

    vertices = VertexRuns(sim, simulated_variants(problem) if uncertainty and choice is not None else [],
                          skipped="" if uncertainty else box_text(problem, counted=False))
    summaries = []
    for case in cases:
        res = sim.simulate(case, progress=say)
        js = {"problem": problem.name, "controller": controller_label, **res.to_json()}
        unc = vertices.record(case, js["runs"], say)
        if unc is not None:
            js["uncertainty"] = unc
        d = out_base / case.label
        series = {"t_s": res.runs[0].series.t_s}
        for r in res.runs:
            for k, (lo, hi) in res.slices.items():
                series[f"{r.label}_{k}"] = r.series.y[:, lo:hi]
            series[f"{r.label}_spool"] = r.series.spool
            series[f"{r.label}_force_ref_N"] = r.series.force_ref_N
            series[f"{r.label}_status"] = r.series.status
        if fmt:
            from ribbonopt.report.simulation_figures import acceleration_figure, actuator_figure, spectrum_figure

            say(f"{case.label}: figures")
            save_figure(d / "acceleration.png", acceleration_figure(res), fmt=fmt)
            save_figure(d / "spectrum.png", spectrum_figure(res), fmt=fmt)
            save_figure(d / "actuator.png", actuator_figure(res, problem), fmt=fmt)
        write_bytes(d / "timeseries.npz", npz_bytes(series))
        write_json(d / "simulation.json", js)
        summaries.append({**js, "case": case.label})
    if len(summaries) > 1:
        if fmt:
            from ribbonopt.report.simulation_figures import comfort_figure

            save_figure(out_base / "comfort_summary.png", comfort_figure(summaries), fmt=fmt)
        write_json(out_base / "summary.json", {"problem": problem.name, "cases": summaries})
    return summaries
