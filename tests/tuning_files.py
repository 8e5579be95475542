"""Tuning files as the tuner writes them, for tests that export or simulate a given controller."""

from __future__ import annotations


def tuning_json(problem, params, loop_model=None, **over):
    """A tuning file for ``params`` (single loop, midspan pair and sensor) as the tuner
    writes it, with the design record that export re-verifies (ζ₁ of the empty deck and
    of the worst scenario)."""
    from ribbonopt.actuator.pneumatics import LoopModel
    from ribbonopt.problem.hashing import problem_hash
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.control.loop.directions import single_loop
    from ribbonopt.control.loop.evaluate import evaluate
    from ribbonopt.problem.schema import PedestrianScenario

    loop = loop_model or LoopModel(0.008, 0.008, 2.4e-5, 0.002)
    worst = PedestrianScenario("one_walker", (75.0,), (6.52,))
    plants = build_plants(problem, [PedestrianScenario("empty"), worst], loop, 1e-3, directions=single_loop(1, 1, 0, 0))
    z = evaluate(plants.bank, params).zeta
    js = {"gain_Ns_per_m": params.gains_Ns_per_m[0], "sign": params.signs[0], "delay_s": params.delay_s,
          "sample_time_s": params.sample_time_s,
          "filter": {"variant": params.variant, "highpass_hz": params.highpass_hz, "lowpass_hz": params.lowpass_hz,
                     "reference_hz": params.reference_hz},
          "problem_sha256": problem_hash(problem), "actuator": "midspan", "sensor": "acc_midspan",
          "scenarios": ["empty", "one_walker"], "zeta_per_scenario": z.tolist(), "worst_case_zeta1": float(z[1, 0]),
          "worst_scenario": {"name": "one_walker", "masses_kg": [75.0], "positions_m": [6.52]},
          "force_loop_model": {"a_s": loop.a_s, "b_s": loop.b_s, "c_s2": loop.c_s2, "delay_s": loop.delay_s}}
    js.update(over)
    return {k: v for k, v in js.items() if v is not None}


def modal_tuning_json(problem, params, loop_model=None):
    """A tuning file of a modal loop (all sensors through the mode-1 modal filter, all
    pairs driven in proportion to their mode-1 participation) as the tuner writes it for
    set-up B, with the design record of the empty deck and one walker."""
    from ribbonopt.actuator.pneumatics import LoopModel
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.control.loop.directions import modal_loop
    from ribbonopt.control.loop.evaluate import evaluate
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.hashing import problem_hash
    from ribbonopt.problem.schema import PedestrianScenario

    loop = loop_model or LoopModel(0.0094, 0.0079, 2.9e-5, 0.00088)
    dirs = modal_loop(analyse_model(problem))
    worst = PedestrianScenario("one_walker", (75.0,), (6.52,))
    plants = build_plants(problem, [PedestrianScenario("empty"), worst], loop, params.sample_time_s, directions=dirs)
    z = evaluate(plants.bank, params).zeta
    return {"gain_Ns_per_m": params.gains_Ns_per_m[0], "sign": params.signs[0], "delay_s": params.delay_s,
            "sample_time_s": params.sample_time_s,
            "filter": {"variant": params.variant, "highpass_hz": params.highpass_hz, "lowpass_hz": params.lowpass_hz,
                       "reference_hz": params.reference_hz},
            "problem_sha256": problem_hash(problem), "actuator": "modal", "sensor": "modal", "loop": dirs.to_json(),
            "scenarios": ["empty", "one_walker"], "zeta_per_scenario": z.tolist(), "worst_case_zeta1": float(z[1, 0]),
            "worst_scenario": {"name": "one_walker", "masses_kg": [75.0], "positions_m": [6.52]},
            "force_loop_model": {"a_s": loop.a_s, "b_s": loop.b_s, "c_s2": loop.c_s2, "delay_s": loop.delay_s}}
