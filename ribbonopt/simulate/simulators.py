"""The simulator of a problem's bridge kind: the plate chain's nonlinear loop with its
muscles (:class:`~ribbonopt.simulate.case.Simulator`) or a modal bridge's retained modes
with inertial actuators (:class:`~ribbonopt.simulate.modal_case.ModalSimulator`), each
with ``simulate(case)`` returning a :class:`~ribbonopt.simulate.case.SimulationResult`."""

from __future__ import annotations

from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.modal_case import ModalSimulator

__all__ = ["simulator_for"]


def simulator_for(problem, choice, *, backend: str = "c", noise_rms_m_per_s2: float = 0.0, seed: int = 0):
    """``backend`` is the plate chain's (a modal bridge is simulated in Python)."""
    if problem.bridge.kind == "modal":
        return ModalSimulator(problem, choice, noise_rms_m_per_s2=noise_rms_m_per_s2, seed=seed)
    return Simulator(problem, choice, backend=backend, noise_rms_m_per_s2=noise_rms_m_per_s2, seed=seed)
