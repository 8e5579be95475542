"""The simulate stage on a modal bridge with inertial actuators: the same files as the
plate chain's (``simulation/<case>/`` summary, time series, figures; ``summary.json``
over several cases), the actuators' stroke and force in place of the muscles'."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.io.atomic import figure_format
from ribbonopt.simulate.modal_case import ModalSimulator
from ribbonopt.simulate.uncertainty import not_simulated
from ribbonopt.stages.simulation_files import case_series, write_case, write_summary

__all__ = ["write_modal_simulations"]


def write_modal_simulations(problem, folder: Path, cases, choice, controller_label: str, *,
                            noise_rms_m_per_s2: float | None = None, figures: bool | str = True,
                            progress=None) -> list[dict]:
    """One summary per load case (``simulation.json`` with ``case``), as ``write_simulations``.

    A modal bridge declares no uncertainty of its own (its ranges are refused); the loop's
    declared delay and gain are the tuner's certificates' and said as not simulated."""
    say = progress or (lambda s: None)
    fmt = figure_format(figures)
    out_base = Path(folder) / "simulation"
    noise = problem.simulation.sensor_noise_m_per_s2 if noise_rms_m_per_s2 is None else noise_rms_m_per_s2
    sim = ModalSimulator(problem, choice, noise_rms_m_per_s2=noise, seed=problem.simulation.seed)
    left = not_simulated(problem) if choice is not None else []
    summaries = []
    for case in cases:
        res = sim.simulate(case, progress=say)
        js = {"problem": problem.name, "controller": controller_label, **res.to_json()}
        if left:
            js["uncertainty"] = {"covers": "", "vertices": [], "not_simulated": left}

        def proof_mass_figure(res):
            from ribbonopt.report.modal_figures import inertial_actuator_figure

            return inertial_actuator_figure(res, problem)

        summaries.append(write_case(out_base / case.label, res, js, case_series(res), fmt, proof_mass_figure, say))
    write_summary(out_base, problem.name, summaries, fmt)
    return summaries
