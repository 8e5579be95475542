"""The pieces of a tuning file that both re-verifications read (one loop,
:mod:`ribbonopt.codegen.verify`; several target modes,
:mod:`ribbonopt.codegen.verify_multimode`): its numbers, its design scenarios, its
force-loop model and the tolerance the rebuilt loop is held to.

Kept apart so that neither re-verification imports the other's private helpers.
"""

from __future__ import annotations

import math

from ribbonopt.errors import ProblemError
from ribbonopt.problem.schema import PedestrianScenario

__all__ = ["REVERIFY_TOLERANCE", "MAX_DESIGN_SCENARIOS", "finite_number", "recorded_scenario", "recorded_force_loop"]

#: ζ of the rebuilt loop against the tuning's record, relative.
REVERIFY_TOLERANCE = 0.01

#: More design scenarios than this in a tuning file are refused (the tuner writes tens).
MAX_DESIGN_SCENARIOS = 2000


def finite_number(d: dict, key: str, source: str, where: str = "") -> float:
    """``d[key]`` as a float; ProblemError naming ``where + key`` unless it is a finite
    int or float (a boolean is not a number here)."""
    v = d.get(key) if isinstance(d, dict) else None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProblemError(f"value {v!r} must be a finite number", file=source, key=where + key)
    return float(v)


def recorded_scenario(d, length_m: float, source: str, key: str) -> PedestrianScenario:
    """A design scenario of the tuning file (masses and positions of one length, every
    pedestrian on the deck of ``length_m`` and of 0 … 1000 kg); ProblemError naming ``key``."""
    ok = (isinstance(d, dict) and isinstance(d.get("masses_kg"), list) and isinstance(d.get("positions_m"), list)
          and len(d["masses_kg"]) == len(d["positions_m"])
          and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                  for x in d["masses_kg"] + d["positions_m"]))
    if not ok:
        raise ProblemError("a scenario must hold masses_kg and positions_m, lists of finite numbers of one length",
                           file=source, key=key)
    if any(not (0 <= x <= length_m) for x in d["positions_m"]) or any(not (0 <= m <= 1000) for m in d["masses_kg"]):
        raise ProblemError(f"a pedestrian is off the deck (0 … {length_m:g} m) or has a mass outside 0 … 1000 kg",
                           file=source, key=key)
    return PedestrianScenario(str(d.get("name", "worst")), tuple(map(float, d["masses_kg"])),
                              tuple(map(float, d["positions_m"])))


def recorded_force_loop(tuning: dict, source: str):
    """The tuning file's force-loop model (its numbers checked by the content check), if
    it is a plausible force loop; ProblemError otherwise."""
    from ribbonopt.actuator.pneumatics import LoopModel

    fl = tuning["force_loop_model"]
    loop = LoopModel(float(fl["a_s"]), float(fl["b_s"]), float(fl["c_s2"]), float(fl["delay_s"]))
    if not (0 <= loop.delay_s <= 1 and loop.b_s > 0 and loop.c_s2 >= 0 and abs(loop.a_s) <= 10):
        raise ProblemError("force_loop_model is not a plausible force loop (delay 0 … 1 s, b_s > 0, c_s2 ≥ 0)",
                           file=source, key="force_loop_model")
    return loop
