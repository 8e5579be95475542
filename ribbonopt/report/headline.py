"""The README's headline figure: ``python -m ribbonopt.report.headline docs/img/headline.png``.

Tunes the default problem, then simulates a pedestrian walking across at the first
natural frequency, uncontrolled and controlled, and plots the midspan acceleration.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["headline_figure"]


def headline_figure(problem_path: str = "problems/tub_setup_a.toml"):
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.controller import TunedController, tuning_document
    from ribbonopt.control.tuner.tuning import tune
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.report.simulation_figures import acceleration_figure
    from ribbonopt.simulate.case import Simulator
    from ribbonopt.simulate.loads import LoadCase

    problem = load_problem(problem_path)
    res = tune(problem, equivalent_loop(problem).equivalent, compare_nominal=False, certify=False)
    choice = TunedController.from_json(tuning_document(problem, res), "headline").choice(problem)
    sim = Simulator(problem, choice,
                    noise_rms_m_per_s2=problem.simulation.sensor_noise_m_per_s2)
    out = sim.simulate(LoadCase("walk", 30.0, name=f"{problem.name}: a pedestrian walking across, controlled by delayed "
                                                    f"{res.params.variant} feedback,"))
    return acceleration_figure(out)


if __name__ == "__main__":
    from ribbonopt.io.atomic import save_figure

    target = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/img/headline.png")
    save_figure(target, headline_figure(), dpi=90)
    print(f"wrote {target}")
