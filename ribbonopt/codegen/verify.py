"""A tuning result is re-verified before it becomes firmware, not trusted.

1. **Content, exactly typed:** numbers are numbers (a boolean is not), the loop is a
   table, 0 < high-pass < low-pass < Nyquist, gain, delay and low-pass inside the
   problem's ``[tuning]`` bounds, the sample time the problem's, the sign ±1, the
   acceleration variant's reference frequency the one the tuner designs with.
2. **The closed loop again:** the plants of the empty deck and of the recorded worst
   scenario are rebuilt from the problem with the recorded force-loop model, closed with
   the controller as it will be exported, and every mode must be damped and ζ₁ equal the
   tuning's recorded values within 1 %. A one-character edit that flips the feedback
   sign, or a gain pasted from elsewhere, fails here with exit 2.

The check works on the controller's parameters; the runtime coefficients (Tustin filter,
Lagrange delay taps, gain matrix) are derived from them by :func:`runtime_config` and
checked against the Python twin by the tests.
"""

from __future__ import annotations

import math

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["check_tuning_content", "reverify", "REVERIFY_TOLERANCE"]

#: ζ₁ of the rebuilt loop against the tuning's record, relative.
REVERIFY_TOLERANCE = 0.01


def _num(d: dict, key: str, source: str, where: str = ""):
    v = d.get(key) if isinstance(d, dict) else None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProblemError(f"value {v!r} must be a finite number", file=source, key=where + key)
    return float(v)


def check_tuning_content(problem: Problem, tuning: dict, source: str) -> None:
    sp = problem.tuning
    for k in ("gain_Ns_per_m", "sign", "delay_s", "sample_time_s"):
        _num(tuning, k, source)
    f = tuning.get("filter")
    if not isinstance(f, dict):
        raise ProblemError(f"value {f!r} must be a table", file=source, key="filter")
    hp, lp, ref = (_num(f, k, source, "filter.") for k in ("highpass_hz", "lowpass_hz", "reference_hz"))
    Ts = float(tuning["sample_time_s"])
    if abs(Ts - sp.sample_time_s) > 1e-12:
        raise ProblemError(f"value {Ts!r} s is not the problem's sample time {sp.sample_time_s!r} s", file=source,
                           key="sample_time_s")
    nyq = 0.5 / Ts
    if not (0 < hp < lp < nyq):
        raise ProblemError(f"the filter needs 0 < highpass_hz < lowpass_hz < Nyquist ({nyq:g} Hz); "
                           f"got {hp!r} and {lp!r} Hz", file=source, key="filter")
    from ribbonopt.control.structure import ControllerParams

    ref_tuner = ControllerParams.__dataclass_fields__["reference_hz"].default
    if abs(ref - ref_tuner) > 1e-9 * ref_tuner:
        raise ProblemError(f"value {ref!r} Hz is not the reference frequency the tuner designs with ({ref_tuner:g} Hz)",
                           file=source, key="filter.reference_hz")
    for key, v, (lo, hi) in (("gain_Ns_per_m", tuning["gain_Ns_per_m"], sp.gain_bounds_Ns_per_m),
                             ("delay_s", tuning["delay_s"], sp.delay_bounds_s),
                             ("filter.lowpass_hz", lp, sp.lowpass_bounds_hz)):
        if not (lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9)):
            raise ProblemError(f"value {v!r} is outside the problem's bounds [{lo:g}, {hi:g}]", file=source, key=key)
    if tuning["sign"] not in (-1, 1):
        raise ProblemError(f"value {tuning['sign']!r} must be 1 or -1", file=source, key="sign")
    loop = tuning.get("loop")
    if loop is not None and not (isinstance(loop, dict) and loop.get("kind") in ("single", "modal")):
        raise ProblemError(f"value {loop!r} must be a table with kind 'single' or 'modal'", file=source, key="loop")
    w = tuning.get("worst_scenario")
    if not (isinstance(w, dict) and isinstance(w.get("masses_kg"), list) and isinstance(w.get("positions_m"), list)
            and len(w["masses_kg"]) == len(w["positions_m"])
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                    for x in w["masses_kg"] + w["positions_m"])):
        raise ProblemError("worst_scenario must hold masses_kg and positions_m, lists of numbers of one length",
                           file=source, key="worst_scenario")
    _num(tuning, "worst_case_zeta1", source)
    fl = tuning.get("force_loop_model")
    for k in ("a_s", "b_s", "c_s2", "delay_s"):
        _num(fl, k, source, "force_loop_model.")


def reverify(problem: Problem, tuning: dict, choice, source: str) -> dict:
    """ζ of the empty deck and of the recorded worst scenario, rebuilt; ProblemError when
    the loop is unstable or ζ₁ differs from the record by more than 1 %."""
    from ribbonopt.actuator.pneumatics import LoopModel
    from ribbonopt.control.bank import build_plants
    from ribbonopt.control.directions import LoopDirections, single_loop
    from ribbonopt.control.evaluate import evaluate

    fl = tuning["force_loop_model"]
    loop = LoopModel(float(fl["a_s"]), float(fl["b_s"]), float(fl["c_s2"]), float(fl["delay_s"]))
    na, ns = len(problem.actuators), len(problem.sensors)
    if choice.input_weights is not None:
        dirs = LoopDirections("modal", tuple(choice.input_weights), tuple(choice.output_weights))
    else:
        dirs = single_loop(na, ns, choice.actuator, choice.sensor)
    w = tuning["worst_scenario"]
    L = problem.bridge.length_m
    if any(not (0 <= x <= L) for x in w["positions_m"]) or any(m < 0 for m in w["masses_kg"]):
        raise ProblemError("worst_scenario has a pedestrian off the deck or a negative mass", file=source,
                           key="worst_scenario")
    scs = [PedestrianScenario("empty"), PedestrianScenario(str(w.get("name", "worst")), tuple(map(float, w["masses_kg"])),
                                                         tuple(map(float, w["positions_m"])))]
    plants = build_plants(problem, scs, loop, choice.params.sample_time_s, directions=dirs)
    ev = evaluate(plants.bank, choice.params)
    z = np.asarray(ev.zeta)
    recorded = {}
    names = tuning.get("scenarios")
    zs = tuning.get("zeta_per_scenario")
    if isinstance(names, list) and "empty" in names and isinstance(zs, list):
        try:
            recorded["empty"] = float(zs[names.index("empty")][0])
        except (TypeError, ValueError, IndexError):
            raise ProblemError("zeta_per_scenario does not match scenarios", file=source, key="zeta_per_scenario") from None
    recorded["worst"] = float(tuning["worst_case_zeta1"])
    got = {"empty": float(z[0, 0]), "worst": float(z[1, 0])}
    if not np.all(z > 0):
        i, j = np.unravel_index(int(np.argmin(z)), z.shape)
        raise ProblemError(f"the exported loop would leave mode {j + 1} undamped on the {('empty deck', 'worst scenario')[i]} "
                           f"(ζ = {100 * z[i, j]:.3g} %): the tuning does not describe a stable design", file=source,
                           key="gain_Ns_per_m")
    for k, v in recorded.items():
        if abs(got[k] - v) > REVERIFY_TOLERANCE * abs(v):
            raise ProblemError(f"re-verification: the exported loop gives ζ₁ = {100 * got[k]:.4g} % on the "
                               f"{'empty deck' if k == 'empty' else 'worst scenario'}, the tuning records {100 * v:.4g} % "
                               f"(allowed {100 * REVERIFY_TOLERANCE:g} %): the file was changed or is not this design",
                               file=source, key="zeta_per_scenario" if k == "empty" else "worst_case_zeta1")
    return {"zeta1_empty": got["empty"], "zeta1_worst": got["worst"], "recorded": recorded}
