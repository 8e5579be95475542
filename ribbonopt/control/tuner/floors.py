"""The damping floors the tuners keep every other mode above, and each pair's force range
(shared by the single loop's tuner and the joint one, :mod:`ribbonopt.control.multimode`)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ribbonopt.actuator.inertial import available_force_N as inertial_force_N
from ribbonopt.actuator.pair import MusclePair
from ribbonopt.control.tuner.stroke import held_stroke_limit_m
from ribbonopt.problem.schema import Problem, TuningSpec

__all__ = ["available_force_N", "available_force_along", "mode_floors", "design_floors", "FLOOR_BACKOFF"]


def available_force_N(problem: Problem, actuator: int, *, stroke_constrained: bool = False) -> float:
    """The force a pair can add or take away around its pre-tension (N), the smaller side;
    an inertial actuator's force amplitude at the bridge's first mode (coil or stroke limit,
    the deck held still; the stroke the one the single-loop tuner holds, the stroke
    limiter's start with the limiter on), or its coil's limit alone where the tuner holds
    its stroke as a constraint of its own (``stroke_constrained``, control/tuner/stroke.py)."""
    if problem.inertial is not None:
        if stroke_constrained:
            return float(problem.inertial.force_limit_N)
        held = replace(problem.inertial, stroke_limit_m=held_stroke_limit_m(problem.inertial)[0])
        return inertial_force_N(held, 2 * np.pi * problem.bridge.modes[0].frequency_hz)
    m = problem.muscle
    act = problem.actuators[actuator]
    pair = MusclePair(m.force_map, m.muscle, act.pretension_N, m.operating_contraction_pct, m.control.min_force_N)
    lo, hi = pair.control_range_N()
    return float(min(-lo, hi))


#: Design the other modes this far above their floors (capped at their open-loop damping):
#: the optimum sits on the floors of the design set, and unseen scenarios must not cross them.
FLOOR_BACKOFF = 0.001


def design_floors(spec: TuningSpec, open_loop_zeta: np.ndarray) -> np.ndarray:
    """Per mode: the floor the design set holds, :data:`FLOOR_BACKOFF` above :func:`mode_floors`."""
    f = mode_floors(spec, open_loop_zeta)
    return np.minimum(f + FLOOR_BACKOFF, np.maximum(f, open_loop_zeta.min(axis=0)))


def mode_floors(spec: TuningSpec, open_loop_zeta: np.ndarray) -> np.ndarray:
    """Per mode: the damping no scenario may fall below (mode 1 is the objective)."""
    ol = open_loop_zeta.min(axis=0)
    if spec.other_mode_margin is not None:
        return np.maximum(ol - spec.other_mode_margin, 0.0)
    return np.minimum(ol, spec.min_other_damping)


def available_force_along(problem: Problem, d, *, stroke_constrained: bool = False) -> float:
    """The virtual command's range (N) along the loop's force distribution ``d``
    (:class:`~ribbonopt.control.loop.directions.LoopDirections`): the pair that reaches its
    limit first decides."""
    return float(min(available_force_N(problem, a, stroke_constrained=stroke_constrained) / abs(b)
                     for a, b in enumerate(d.input_weights) if b != 0))
