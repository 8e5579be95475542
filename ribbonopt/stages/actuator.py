"""The actuator stage: the force loop's frequency and step response, ``actuator/``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_force_loop_response"]


def write_force_loop_response(problem, folder: Path, *, figures: bool | str = True) -> dict:
    """The force loop at the operating point (``response.json``'s content)."""
    from ribbonopt.actuator.force_control import (ForceController, force_loop_response, operating_force_N,
                                                  simulate_force_loop)
    from ribbonopt.io.atomic import figure_format, json_safe, save_figure, write_json
    from ribbonopt.model.analysis import analyse_model

    problem.require_plate_chain("the muscles' force loop ('actuator response')")
    ms = problem.muscle
    ctrl = ForceController(ms.force_map, ms.muscle, ms.control)
    F0 = operating_force_N(problem)
    k0 = ms.operating_contraction_pct
    modes = analyse_model(problem).modes.frequencies_hz
    resp = force_loop_response(ctrl, F0, k0)
    t = np.arange(0, 1.0, ms.control.sample_time_s)
    f_max = float(ms.force_map.force(ms.muscle.max_pressure_bar, k0))
    cases = []
    for name, F1 in (("step +200 N", F0 + 200.0), (f"step to 2× the maximum ({2 * f_max:.0f} N): saturation", 2 * f_max)):
        ref = np.where(t >= 0.1, F1, F0)
        cases.append((name, ref, simulate_force_loop(ctrl, t, ref, np.full(len(t), k0))))
    lag = resp.phase_lag_at(modes)
    out = Path(folder) / "actuator"
    js = {"problem": problem.name, **resp.to_json(),
          "mode_frequencies_hz": modes.tolist(), "phase_lag_at_modes_deg": lag.tolist(),
          "max_muscle_force_N": f_max, "step_overshoot_N": float(cases[0][2]["force_N"][:, 0].max() - (F0 + 200.0))}
    js = json_safe(js)  # a bandwidth above the analysed range is written as null
    fmt = figure_format(figures)
    if fmt:
        from ribbonopt.report.actuator_figures import response_figure, step_figure

        save_figure(out / "force_loop_frf.png", response_figure(resp, modes[:3]), fmt=fmt)
        save_figure(out / "force_loop_steps.png", step_figure(t, cases), fmt=fmt)
    write_json(out / "response.json", js)
    return js
