"""python-control objects of the toolbox's systems (``pip install 'ribbonopt[control]'``).

>>> loops = control_loops(problem, choice, loop_model, scenario)       # doctest: +SKIP
>>> loops.closed.poles()                                                # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass

from ribbonopt.errors import ProblemError
from ribbonopt.interop.matrices import (Matrices, bridge_matrices, controller_matrices,
                                        sampled_plant_matrices)

__all__ = ["to_statespace", "ControlLoops", "control_loops", "loop_matrices"]


def _control():
    try:
        import control
    except ImportError:
        raise ProblemError("python-control is not installed: pip install 'ribbonopt[control]'") from None
    return control


def to_statespace(m: Matrices):
    """A ``control.StateSpace`` with the names and ``dt`` of ``m``."""
    ct = _control()
    return ct.ss(m.A, m.B, m.C, m.D, m.dt if m.dt > 0 else 0, inputs=list(m.inputs), outputs=list(m.outputs),
                 states=list(m.states), name=m.name.replace(" ", "_"))


def loop_matrices(problem, choice, loop_model, scenario=None) -> dict[str, Matrices]:
    """Matrices of the bridge, the sampled plant and the runtime controller of ``choice``
    on ``scenario`` (default: the problem's first), sampled at the controller's rate."""
    from ribbonopt.codegen.config import runtime_config
    from ribbonopt.control.plant import continuous_plant, sample_plant
    from ribbonopt.model.analysis import analyse_model

    model = analyse_model(problem, scenario)
    cfg = runtime_config(problem, choice)
    plant = sample_plant(continuous_plant(model, loop_model), cfg.sample_time_s)
    pairs = [a.name for a in problem.actuators]
    sensors = [s.name for s in problem.sensors]
    return {"bridge": bridge_matrices(model),
            "plant": sampled_plant_matrices(plant, [f"dF_{p}" for p in pairs], sensors, f"plant ({model.scenario.name})"),
            "controller": controller_matrices(cfg, sensors, pairs)}


@dataclass(frozen=True)
class ControlLoops:
    bridge: object  # control.StateSpace, continuous
    plant: object  # discrete, dt = Ts: bridge, force loops and their delay
    controller: object  # discrete: filter, delay line, gain matrix
    open: object  # controller ∘ plant, the loop broken at the pairs' force command
    closed: object  # the plant under feedback of the controller (δF = −K v̂ is inside it: sign +1)


def control_loops(problem, choice, loop_model, scenario=None) -> ControlLoops:
    ct = _control()
    m = loop_matrices(problem, choice, loop_model, scenario)
    bridge, plant, ctrl = (to_statespace(m[k]) for k in ("bridge", "plant", "controller"))
    # the runtime applies +K·v̂ on top of the plant (positive feedback); python-control, like
    # the textbooks, closes L under negative feedback: the open loop is therefore −K∘P
    return ControlLoops(bridge, plant, ctrl, -ct.series(plant, ctrl), ct.feedback(plant, ctrl, sign=1))
