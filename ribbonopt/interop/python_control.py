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
    from ribbonopt.control.plant.sampled import continuous_plant, sample_plant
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
    """The loops of one scenario in python-control's negative-feedback convention.

    The runtime applies ``+δF`` from the controller on top of the plant (positive
    feedback, docs/control.md); python-control, like the textbooks, closes ``L`` as
    ``L / (1 + L)``. So ``open`` is ``L = −K∘P``: ``control.feedback(open_ss, 1)`` has the
    poles of ``closed``, and ``control.margin(open)`` gives the margins to instability
    that ribbonopt reports (tuning.json ``loop_margins``: the gain margin nearest 1, the
    phase margin nearest 0°, at the same frequencies; tests/test_interop.py).
    """

    bridge: object  # control.StateSpace, continuous
    plant: object  # discrete, dt = Ts: bridge, force loops and their delay
    controller: object  # discrete: filter, delay line, gain matrix
    #: L = −K∘P broken at the controller's channel, as FrequencyResponseData on the tuner's
    #: grid (dense at every mode), computed from the factored loop: a state space with the
    #: delay line, turned into a transfer function as control.margin does, loses all
    #: precision (a 150-sample shift register's characteristic polynomial), and evaluating
    #: it point by point takes minutes. None for several target modes (a MIMO loop).
    open: object
    open_ss: object  # L = −K∘P as a discrete StateSpace (poles, feedback, simulation)
    closed: object  # the plant under the controller, as the runtime closes it


def _channel_response(plant, channel, w_rad_per_sample):
    """G(e^{iω}) of the loop broken at a channel (positive feedback): −σ g H(z) D(z) wᵀP(z)b,
    the single loop being b = e_pair, w = e_sensor."""
    import numpy as np

    from ribbonopt.control.checks.certify import channel_controller_response
    from ribbonopt.control.loop.transfer import residue_plant

    n_p, n_s = plant.G0.shape[1], plant.C.shape[0]
    b, wt = np.asarray(channel.force_distribution, float), np.asarray(channel.modal_filter, float)
    z = np.exp(1j * np.asarray(w_rad_per_sample))
    P = sum(b[i] * wt[j] * residue_plant(plant, i, j).value(z) for i in range(n_p) for j in range(n_s)
            if b[i] != 0 and wt[j] != 0)
    return channel_controller_response(channel.params, z) * P


def control_loops(problem, choice, loop_model, scenario=None) -> ControlLoops:
    from ribbonopt.codegen.config import runtime_config
    from ribbonopt.control.checks.certify import frequency_grid
    from ribbonopt.control.plant.sampled import continuous_plant, sample_plant
    from ribbonopt.model.analysis import analyse_model

    ct = _control()
    m = loop_matrices(problem, choice, loop_model, scenario)
    bridge, plant, ctrl = (to_statespace(m[k]) for k in ("bridge", "plant", "controller"))
    open_ss = -ct.series(plant, ctrl)
    frd = None
    if len(choice.channels) == 1:  # one loop to break; several channels make a MIMO loop
        sp = sample_plant(continuous_plant(analyse_model(problem, scenario), loop_model),
                          runtime_config(problem, choice).sample_time_s)
        w = frequency_grid(sp, 20000)  # the grid of tuning.json's loop_margins
        frd = ct.frd(-_channel_response(sp, choice.channels[0], w), w / sp.Ts, name="open_loop")
    return ControlLoops(bridge, plant, ctrl, frd, open_ss, ct.feedback(plant, ctrl, sign=1))
