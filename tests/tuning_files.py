"""Tuning files as the tuner writes them, for tests that export or simulate a given controller."""

from __future__ import annotations


def tuning_json(problem, params, **over):
    """A tuning file for ``params`` (single loop, midspan pair and sensor) as the tuner
    writes it, with the design record that export re-verifies (ζ₁ of the empty deck and
    of the worst scenario)."""
    from ribbonopt.actuator.pneumatics import LoopModel
    from ribbonopt.codegen.config import problem_hash
    from ribbonopt.control.bank import build_plants
    from ribbonopt.control.directions import single_loop
    from ribbonopt.control.evaluate import evaluate
    from ribbonopt.problem.schema import PedestrianScenario

    loop = LoopModel(0.008, 0.008, 2.4e-5, 0.002)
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
