"""The multivariable tuning's file (``tuning.json`` with ``loop.kind = "multimode"``):
what :func:`multimode_document` writes and :func:`parse_multimode` reads, exactly typed.

The controller is under ``controller`` (one entry per channel); the design record
(every design scenario with its ζ per mode, the force-loop model) is what export
re-verifies; the Pareto front, the held-out and the full-eigenvalue checks are reports.
"""

from __future__ import annotations

import math

from ribbonopt.control.multimode.structure import Channel, MultiModeController
from ribbonopt.errors import ProblemError
from ribbonopt.io.names import printable

__all__ = ["multimode_document", "parse_multimode", "MULTIMODE_KIND", "MAX_CHANNELS"]

MULTIMODE_KIND = "multimode"
MAX_CHANNELS = 6


def multimode_document(problem, result, loop) -> dict:
    from ribbonopt.io.atomic import json_safe
    from ribbonopt.problem.hashing import problem_hash

    P, sc = result.design, result.score
    ev = sc.evaluation
    sp = problem.tuning
    names = P.scenario_names
    # the scenarios as built, so that a re-verification rebuilds the same plants
    scen = [{"name": s.name, "masses_kg": list(s.masses_kg), "positions_m": list(s.positions_m)}
            for s in result.scenarios]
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
          "heldout": result.heldout, "full_eigenvalue_check": None if result.full is None else result.full.to_json(),
          "certificate": None if result.certificate is None else result.certificate.to_json(),
          "continuous_check": result.continuous,
          "pareto": None if result.pareto is None else result.pareto.to_json(),
          "rounds": result.rounds, "added_scenarios": list(result.added), "starts": list(result.starts),
          "solver": result.solver, "seconds": result.seconds,
          "force_loop_model": {"a_s": loop.a_s, "b_s": loop.b_s, "c_s2": loop.c_s2, "delay_s": loop.delay_s}}
    return json_safe(js)


def _number(d, key, source, where, *, minimum=None, positive=False):
    v = d.get(key) if isinstance(d, dict) else None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProblemError(f"value {printable(repr(v))} must be a finite number", file=source, key=where + key)
    if (positive and not v > 0) or (minimum is not None and v < minimum):
        raise ProblemError(f"value {v!r} must be {'> 0' if positive else f'≥ {minimum:g}'}", file=source,
                           key=where + key)
    return float(v)


def _numbers(d, key, source, where) -> tuple[float, ...]:
    v = d.get(key)
    if not (isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                              and math.isfinite(x) for x in v)):
        raise ProblemError(f"value {printable(repr(v), 60)} must be a non-empty list of finite numbers", file=source,
                           key=where + key)
    return tuple(float(x) for x in v)


def parse_multimode(js: dict, source: str) -> MultiModeController:
    """The controller of a multimode tuning file; ProblemError naming the field for
    anything missing, mistyped or out of range."""
    c = js.get("controller")
    if not isinstance(c, dict):
        raise ProblemError("a multimode tuning needs a 'controller' table; re-run 'ribbonopt tune'", file=source,
                           key="controller")
    hp = _number(c, "highpass_hz", source, "controller.", positive=True)
    Ts = _number(c, "sample_time_s", source, "controller.", positive=True)
    chans = c.get("channels")
    if not (isinstance(chans, list) and 1 <= len(chans) <= MAX_CHANNELS):
        raise ProblemError(f"value {printable(repr(chans), 60)} must be a list of 1 … {MAX_CHANNELS} channels",
                           file=source, key="controller.channels")
    out, W, B = [], [], []
    for i, ch in enumerate(chans):
        w = f"controller.channels[{i}]."
        if not isinstance(ch, dict):
            raise ProblemError("must be a table", file=source, key=w[:-1])
        mode = ch.get("mode")
        if isinstance(mode, bool) or not isinstance(mode, int) or mode < 1:
            raise ProblemError(f"value {printable(repr(mode))} must be a mode number ≥ 1", file=source, key=w + "mode")
        variant = ch.get("variant")
        if variant not in ("velocity", "acceleration"):
            raise ProblemError(f"value {printable(repr(variant))} is not one of 'velocity', 'acceleration'",
                               file=source, key=w + "variant")
        sign = _number(ch, "sign", source, w)
        if sign not in (-1.0, 1.0):
            raise ProblemError(f"value {sign:g} must be 1 or -1", file=source, key=w + "sign")
        lp = _number(ch, "lowpass_hz", source, w, positive=True)
        if not hp < lp < 0.5 / Ts:
            raise ProblemError(f"value {lp!r} Hz must lie between highpass_hz ({hp:g}) and Nyquist ({0.5 / Ts:g} Hz)",
                               file=source, key=w + "lowpass_hz")
        out.append(Channel(mode, _number(ch, "gain_Ns_per_m", source, w, minimum=0.0),
                           _number(ch, "delay_s", source, w, minimum=0.0), lp, variant, sign,
                           _number(ch, "reference_hz", source, w, positive=True)))
        W.append(_numbers(ch, "modal_filter", source, w))
        B.append(_numbers(ch, "force_distribution", source, w))
    if len({len(x) for x in W}) != 1 or len({len(x) for x in B}) != 1:
        raise ProblemError("every channel needs a modal_filter of the same length (one per sensor) and a "
                           "force_distribution of the same length (one per pair)", file=source,
                           key="controller.channels")
    if len({ch.mode for ch in out}) != len(out):
        raise ProblemError("two channels target the same mode", file=source, key="controller.channels")
    return MultiModeController(tuple(out), tuple(W), tuple(B), hp, Ts)
