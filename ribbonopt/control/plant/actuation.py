"""How each actuator kind joins the bridge's state space (``[actuator] kind``).

``muscle_pair``: the reduced force loop in series in front of each pair's tension input
(the bridge does not feed back into it). ``inertial``: the proof mass and its suspension
coupled both ways to the deck at the attachment point, the amplifier (the loop model) in
front of the coil. Each returns (A, B, C, D) with the bridge's states first and the
command (N) per actuator as the input, the loop's delay left to the sampling.
"""

from __future__ import annotations

import numpy as np
import scipy.signal as sig

from ribbonopt.actuator.inertial import attach_inertial
from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.registry import KindRecipe, recipe

__all__ = ["ACTUATION", "loop_ss"]


def loop_ss(m: LoopModel):
    """(A, B, C, D) of (1 + a s)/(1 + b s + c s²), the delay aside."""
    num = [m.a_s, 1.0] if m.a_s else [1.0]  # no leading zero: scipy warns of it
    if m.c_s2 > 0:
        return sig.tf2ss(num, [m.c_s2, m.b_s, 1.0])
    return sig.tf2ss(num, [m.b_s, 1.0])


def _series(res, loop: LoopModel):
    ss = res.state_space
    Ab, Bb, Cb, Db = ss.A, ss.B, ss.C, ss.D
    nb, na = Ab.shape[0], Bb.shape[1]
    Al, Bl, Cl, Dl = loop_ss(loop)
    nl = Al.shape[0]
    Aa, Ba, Ca, Da = (np.kron(np.eye(na), X) for X in (Al, Bl, Cl, Dl))  # one force loop per pair
    A = np.block([[Ab, Bb @ Ca], [np.zeros((nl * na, nb)), Aa]])
    return A, np.vstack([Bb @ Da, Ba]), np.hstack([Cb, Db @ Ca]), Db @ Da


def _inertial(res, loop: LoopModel):
    ss = res.state_space
    # a point force's generalised-force column is the point's displacement row (reciprocity)
    return attach_inertial(ss.A, ss.B, ss.C, ss.D, res.linear.B.T, res.problem.inertial, loop_ss(loop))


#: ``Problem.actuator_kind`` → how its loop joins the bridge.
ACTUATION = {"muscle_pair": _series, "inertial": _inertial}

recipe(KindRecipe(
    "actuator kind", "control/plant/actuation.py: ACTUATION",
    "how the actuator's states join the bridge's: (A, B, C, D) of the bridge with one actuator per pair",
    ("actuator/<name>.py", "control/plant/actuation.py", "problem/<name>_reader.py", "problem/loader.py",
     "control/tuner/floors.py"),
    ("docs/modal-bridge.md", "docs/problem-format.md"),
    "its spec and physics in its own module and its ACTUATION entry; its [actuator] reader in its own module, "
    "named in problem/loader.py's ACTUATOR_READERS; its force range in floors.py",
    "the tuner's plants, the scenario bank and the checks",
    optional="for the C export, its output in codegen/config.py (RuntimeConfig.actuator_kind), the templates' "
             "branch (RO_INERTIAL is the inertial one's), codegen/twin.py and codegen/build.py's host run; for the "
             "time simulation, simulate/modal.py (a modal bridge)",
    evidence="inertial was added this way beside muscle_pair"))
