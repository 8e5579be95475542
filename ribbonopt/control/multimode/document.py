"""The multivariable tuning's file (``tuning.json`` with ``loop.kind = "multimode"``):
what :func:`multimode_document` writes; :mod:`ribbonopt.control.controller` reads it,
as it reads every tuning file.

The controller is under ``controller`` (one entry per channel); the design record
(every design scenario with its ζ per mode, the force-loop model) is what export
re-verifies; the Pareto front, the held-out and the full-eigenvalue checks are reports.
"""

from __future__ import annotations

import math

from ribbonopt.control.controller import MULTIMODE_KIND
from ribbonopt.io.atomic import json_safe
from ribbonopt.problem.hashing import problem_hash

__all__ = ["multimode_document"]


def multimode_document(problem, result, loop) -> dict:
    """The multimode tuning file's content: the controller, the design record export re-verifies
    (the design scenarios as built, ζ per scenario and mode, the force-loop model ``loop``)
    and the reports; non-finite numbers as None."""
    P, sc = result.design, result.score
    ev = sc.evaluation
    sp = problem.tuning
    names = P.scenario_names
    # the scenarios as built, so that a re-verification rebuilds the same plants
    # and the corner of the declared loop box each was designed at (the re-verification's loop)
    corners = [(0, 1.0)] * len(result.scenarios) if result.corners is None else result.corners
    scen = [{"name": s.name, "masses_kg": list(s.masses_kg), "positions_m": list(s.positions_m),
             **({} if (k, g) == (0, 1) else {"extra_delay_samples": int(k), "gain_factor": float(g)})}
            for s, (k, g) in zip(result.scenarios, corners)]
    js = {"problem": problem.name, "problem_sha256": problem_hash(problem),
          "loop": {"kind": MULTIMODE_KIND, "target_modes": list(sp.target_modes),
                   "weights": list(P.weights), "shared_delay": sp.shared_delay},
          "sample_time_s": P.bank.Ts, "controller": result.controller.to_json(),
          "worst_case": {"objective": sc.objective, "per_mode": list(result.worst_per_mode),
                         "worst_scenario_per_mode": list(result.worst_scenario_per_mode),
                         "open_loop_per_mode": list(result.open_loop_worst)},
          "binding": list(result.binding),
          "floors_per_mode": [None if not math.isfinite(f) else f for f in P.floors],
          "force_ratio_per_pair": [float(x) for x in P.force_ratios(result.controller).max(axis=0)],
          "force_available_per_pair_N": list(P.f_avail_N),
          "scenarios": names, "design_scenarios": scen, "zeta_per_scenario": ev.zeta.tolist(),
          "frequency_hz_per_scenario": ev.frequency_hz.tolist(),
          "heldout": result.heldout, "uncertainty": result.uncertainty, "full_eigenvalue_check": None if result.full is None else result.full.to_json(),
          "certificate": None if result.certificate is None else result.certificate.to_json(),
          "continuous_check": result.continuous,
          "pareto": None if result.pareto is None else result.pareto.to_json(),
          "rounds": result.rounds, "added_scenarios": list(result.added), "starts": list(result.starts),
          "solver": result.solver, "seconds": result.seconds,
          "force_loop_model": {"a_s": loop.a_s, "b_s": loop.b_s, "c_s2": loop.c_s2, "delay_s": loop.delay_s}}
    return json_safe(js)
