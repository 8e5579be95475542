"""The force loop's response is simulated once per process for the same inputs (a study's
actuator and tune stages both ask for it), and what a caller does to its copy stays there."""

import numpy as np

from ribbonopt.actuator import force_control as fc


def _ctrl(problem):
    ms = problem.muscle
    return fc.ForceController(ms.force_map, ms.muscle, ms.control)


def test_same_inputs_simulate_once_and_give_the_same_response(default_problem, monkeypatch):
    ctrl, k0 = _ctrl(default_problem), default_problem.muscle.operating_contraction_pct
    f = np.array([1.0, 5.0, 20.0])
    calls = []
    real = fc.simulate_force_loop
    monkeypatch.setattr(fc, "simulate_force_loop", lambda *a, **k: calls.append(1) or real(*a, **k))
    monkeypatch.setattr(fc, "_RESPONSES", {})
    a = fc.force_loop_response(ctrl, 400.0, k0, frequencies_hz=f, duration_s=0.4)
    a.gain[:] = -1.0  # the caller's copy
    b = fc.force_loop_response(ctrl, 400.0, k0, frequencies_hz=f, duration_s=0.4)
    assert len(calls) == 1
    assert np.all(b.gain > 0)
    fresh = fc._simulated_response(ctrl, 400.0, k0, 20.0, f, 0.4)  # the simulation itself, no memo
    assert b.equivalent == fresh.equivalent and np.array_equal(b.phase_deg, fresh.phase_deg)
    fc.force_loop_response(ctrl, 400.0, k0, amplitude_N=10.0, frequencies_hz=f, duration_s=0.4)
    assert len(calls) == 3  # the fresh one, then another amplitude: another response
