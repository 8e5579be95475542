"""The simulate stage: per load case ``simulation/<case>/`` (summary, time series, figures),
and ``simulation/summary.json`` over several cases."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.stages.simulation_files import case_series, write_case, write_summary
from ribbonopt.threads import Background

__all__ = ["write_simulations"]


def write_simulations(problem, folder: Path, cases, choice, controller_label: str, *, backend: str = "c",
                      noise_rms_m_per_s2: float | None = None, figures: bool | str = True, progress=None,
                      uncertainty: bool = True) -> list[dict]:
    """One summary per load case (what ``simulation.json`` holds, with ``case``).

    ``uncertainty``: each case also at every vertex of the bridge's declared uncertainty
    (:mod:`ribbonopt.simulate.uncertainty`), its peaks' range in the case's ``uncertainty``."""
    from ribbonopt.io.atomic import figure_format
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
    def simulated(case) -> tuple:
        res = sim.simulate(case, progress=say)
        js = {"problem": problem.name, "controller": controller_label, **res.to_json()}
        unc = vertices.record(case, js["runs"], say)
        if unc is not None:
            js["uncertainty"] = unc
        return res, js

    def muscles_figure(res):
        from ribbonopt.report.simulation_figures import actuator_figure

        return actuator_figure(res, problem)

    # the next case simulates on a thread of its own while this one's figures are drawn:
    # the compiled loop releases the GIL, so on two cores the two overlap (each case's
    # numbers are those of the plain loop: the simulator is used by that thread alone)
    summaries = []
    pending = Background(simulated, cases[0]) if cases else None
    for i, case in enumerate(cases):
        res, js = pending.result()
        pending = Background(simulated, cases[i + 1]) if i + 1 < len(cases) else None
        series = case_series(res)
        for r in res.runs:
            series[f"{r.label}_spool"] = r.series.spool
            series[f"{r.label}_force_ref_N"] = r.series.force_ref_N
            series[f"{r.label}_status"] = r.series.status
        summaries.append(write_case(out_base / case.label, res, js, series, fmt, muscles_figure, say))
    write_summary(out_base, problem.name, summaries, fmt)
    return summaries
