"""A tuning result is re-verified before it becomes firmware, not trusted.

1. **Content, exactly typed:** numbers are numbers (a boolean is not), the loop is a
   table, 0 < high-pass < low-pass < Nyquist, gain, delay and low-pass inside the
   problem's ``[tuning]`` bounds, the sample time the problem's, the sign ±1, the
   acceleration variant's reference frequency the one the tuner designs with.
2. **The closed loop again, from the numbers that will be written:** the runtime
   configuration (Tustin filter coefficients, Lagrange delay taps, gain matrix) is closed
   around the sampled plant of every design scenario the tuning file records (all
   sensors and pairs, the recorded force-loop model), and each loop must be stable and
   its ζ₁ equal the tuning's record within 1 %. A one-character edit that flips the
   feedback sign, a gain pasted from elsewhere, or a defect between the tuner's
   parameters and the runtime numbers fails here with exit 2.
"""

from __future__ import annotations

import dataclasses
import math

from ribbonopt.codegen.recorded import (MAX_DESIGN_SCENARIOS, REVERIFY_TOLERANCE, finite_number, recorded_force_loop,
                                        recorded_scenario)
from ribbonopt.codegen.verify_multimode import check_multimode_content, reverify_multimode
from ribbonopt.control.plant_variants import NOMINAL, variant_from_record
from ribbonopt.errors import ProblemError
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["check_tuning_content", "reverify", "recorded_scenarios", "load_verified_controller", "verified_choice",
           "REVERIFY_TOLERANCE"]

def check_tuning_content(problem: Problem, tuning: dict, source: str) -> None:
    sp = problem.tuning
    for k in ("gain_Ns_per_m", "sign", "delay_s", "sample_time_s"):
        finite_number(tuning, k, source)
    f = tuning.get("filter")
    if not isinstance(f, dict):
        raise ProblemError(f"value {f!r} must be a table", file=source, key="filter")
    hp, lp, ref = (finite_number(f, k, source, "filter.") for k in ("highpass_hz", "lowpass_hz", "reference_hz"))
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
    finite_number(tuning, "worst_case_zeta1", source)
    fl = tuning.get("force_loop_model")
    for k in ("a_s", "b_s", "c_s2", "delay_s"):
        finite_number(fl, k, source, "force_loop_model.")


def _corner(d: dict, source: str, key: str) -> tuple[int, float]:
    """A design row's uncertainty corner: (extra loop delay in samples, gain factor)."""
    k, g = d.get("extra_delay_samples", 0), d.get("gain_factor", 1.0)
    if not (isinstance(k, int) and not isinstance(k, bool) and -1000 <= k <= 1000):
        raise ProblemError(f"extra_delay_samples {k!r} must be a whole number of samples within ±1000", file=source,
                           key=key)
    if not (isinstance(g, (int, float)) and not isinstance(g, bool) and 0.1 <= g <= 10):
        raise ProblemError(f"gain_factor {g!r} must be a number in 0.1 … 10", file=source, key=key)
    return int(k), float(g)


def recorded_scenarios(problem: Problem, tuning: dict, source: str) -> list[tuple]:
    """(scenario, recorded ζ₁, key of the record, loop corner, plant variant) for every design scenario the tuning
    file describes in full, and its worst case. Files without ``design_scenarios`` give
    the empty deck (when recorded) and the worst case."""
    L = problem.bridge.length_m
    names, zs = tuning.get("scenarios"), tuning.get("zeta_per_scenario")
    out = []
    design = tuning.get("design_scenarios")
    if design is not None:
        if not (isinstance(design, list) and 0 < len(design) <= MAX_DESIGN_SCENARIOS):
            raise ProblemError(f"design_scenarios must be a list of 1 … {MAX_DESIGN_SCENARIOS} scenarios", file=source,
                               key="design_scenarios")
        if not (isinstance(zs, list) and len(zs) == len(design)):
            raise ProblemError("zeta_per_scenario must have one row per design scenario", file=source,
                               key="zeta_per_scenario")
        for i, d in enumerate(design):
            sc = recorded_scenario(d, L, source, f"design_scenarios[{i}]")
            try:
                z1 = float(zs[i][0])
            except (TypeError, ValueError, IndexError):
                raise ProblemError(f"row {i} is not a list of numbers", file=source, key="zeta_per_scenario") from None
            out.append((sc, z1, f"zeta_per_scenario[{i}]", _corner(d, source, f"design_scenarios[{i}]"),
                        variant_from_record(d, source, f"design_scenarios[{i}]")))
    elif isinstance(names, list) and "empty" in names and isinstance(zs, list):
        try:
            out.append((PedestrianScenario("empty"), float(zs[names.index("empty")][0]), "zeta_per_scenario", (0, 1.0),
                        NOMINAL))
        except (TypeError, ValueError, IndexError):
            raise ProblemError("zeta_per_scenario does not match scenarios", file=source,
                               key="zeta_per_scenario") from None
    out.append((recorded_scenario(tuning["worst_scenario"], L, source, "worst_scenario"),
                float(tuning["worst_case_zeta1"]), "worst_case_zeta1", _corner(tuning["worst_scenario"], source, "worst_scenario"),
                variant_from_record(tuning["worst_scenario"], source, "worst_scenario")))
    return out


def reverify(problem: Problem, tuning: dict, choice, source: str, progress=None) -> dict:
    """Close every recorded design scenario's sampled plant with the controller exactly
    as it will be written (:func:`~ribbonopt.codegen.config.runtime_config`, through
    :mod:`ribbonopt.codegen.runtime_loop`); ProblemError when a loop is unstable or its ζ₁
    differs from the tuning's record by more than 1 %. ``progress(done, total)`` is
    called after each scenario."""
    from ribbonopt.codegen.config import runtime_config
    from ribbonopt.codegen.runtime_loop import runtime_loop_poles
    from ribbonopt.control.plant import continuous_plant, sample_plant
    from ribbonopt.model.analysis import analyse_model, build_chain

    loop = recorded_force_loop(tuning, source)
    from ribbonopt.control.certify import at_corner

    cfg = runtime_config(problem, choice)
    chain = build_chain(problem)
    checked = []
    todo = recorded_scenarios(problem, tuning, source)
    for sc, recorded, key, (k, g), v in todo:
        # a row on another plant (a vertex of the declared box of plants): that plant, rebuilt
        res = analyse_model(problem, sc, chain=chain, p=None if v.nominal else v.parameters(problem.bridge))
        plant = sample_plant(continuous_plant(res, loop if v.nominal else v.loop(loop)), cfg.sample_time_s)
        # a row at an uncertainty corner: the same controller with its loop shifted, as the tuner did
        c = cfg if (k, g) == (0, 1.0) else runtime_config(problem, dataclasses.replace(
            choice, params=at_corner(choice.params, k, g)))
        poles = runtime_loop_poles(plant, c)
        where = "the empty deck" if not sc.masses_kg else f"scenario {sc.name!r}"
        if not poles.spectral_radius < 1:
            raise ProblemError(f"the exported loop would be unstable on {where} (spectral radius "
                               f"{poles.spectral_radius:.6f}): the tuning does not describe a stable design",
                               file=source, key="gain_Ns_per_m")
        if abs(poles.zeta1 - recorded) > REVERIFY_TOLERANCE * abs(recorded):
            raise ProblemError(f"re-verification: the exported loop gives ζ₁ = {100 * poles.zeta1:.4g} % on {where}, "
                               f"the tuning records {100 * recorded:.4g} % (allowed {100 * REVERIFY_TOLERANCE:g} %): "
                               "the file was changed or is not this design", file=source, key=key)
        checked.append({"scenario": sc.name, "zeta1": poles.zeta1, "recorded_zeta1": recorded,
                        "spectral_radius": poles.spectral_radius})
        if progress is not None:
            progress(len(checked), len(todo))
    return {"scenarios": checked}


def load_verified_controller(problem: Problem, path, progress=None):
    """(ControllerChoice, SHA-256 of the file) of a tuning file for ``problem``: read
    through its one reader, tuned for this problem, its content checked and every
    recorded design scenario re-verified (``progress(done, total)``)."""
    from ribbonopt.control.tuned_controller import read_tuned_controller

    tc, sha = read_tuned_controller(path)
    return verified_choice(problem, tc, progress), sha


def verified_choice(problem: Problem, tc, progress=None):
    """The ControllerChoice of a TunedController on ``problem``, after the hash, the
    content and every recorded design scenario are checked."""
    tc.check_problem(problem)
    choice = tc.choice(problem)
    if choice.multimode is not None:
        check_multimode_content(problem, tc.document, choice.multimode, tc.source)
        reverify_multimode(problem, tc.document, choice, tc.source, progress=progress)
        return choice
    check_tuning_content(problem, tc.document, tc.source)
    reverify(problem, tc.document, choice, tc.source, progress=progress)
    return choice
