"""The HiVoSS comfort question on a modal bridge: each traffic class's crowd in steady state.

HiVoSS loads a crowd as a harmonic load per m² at the loaded bridge's first frequency,
signed with mode 1's shape; its answer is the peak acceleration of that steady state.
On a linear closed loop that steady state is exact in the frequency domain, so no time
run is needed: the bridge with its inertial actuators (the tuner's continuous plant),
the crowd's mass standing on the deck (spread evenly), and the designed controller as its
discrete frequency response K(e^{iωTs}) behind a zero-order hold (e^{−iωTs/2} sinc(ωTs/2),
exact to O((ωTs)²) = 2e-4 at 2 Hz, 1 ms) and the amplifier's latency. The stroke and
the command of that steady state say whether the actuator's limits are reached;
:func:`ribbonopt.simulate.modal.simulate_modal` shows what happens in time when they are.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.codes import crowd_load, verdict
from ribbonopt.codes.uk_na import effective_span_m
from ribbonopt.control.loop.structure import ControllerParams, controller_ss
from ribbonopt.control.plant.sampled import continuous_plant
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["crowd_steady_state", "crowd_load_vector", "hivoss_comfort", "TRAFFIC_CLASSES_CHECKED"]

#: The classes a footbridge's comfort question is usually asked for (HiVoSS TC1–TC3).
TRAFFIC_CLASSES_CHECKED = ("TC1", "TC2", "TC3")


def _controller_response(params: ControllerParams, omega: float) -> complex:
    Ac, Bc, Cc, Dc = controller_ss(params)
    z = np.exp(1j * omega * params.sample_time_s)
    K = (Cc @ np.linalg.solve(z * np.eye(Ac.shape[0]) - Ac, Bc) + Dc)[0, 0]
    half = omega * params.sample_time_s / 2
    return complex(K * np.exp(-1j * half) * (math.sin(half) / half if half else 1.0))


def crowd_steady_state(problem: Problem, params: ControllerParams | None, scenario: PedestrianScenario,
                       load_vector: np.ndarray, f_hz: float) -> dict:
    """Amplitudes of the steady state under p(t) = cos(2π f t) × ``load_vector`` (generalised
    forces, N, one per retained mode): midspan acceleration, each actuator's stroke and
    command. ``params`` None: the actuators installed, no feedback."""
    res = analyse_model(problem, scenario)
    loop = equivalent_loop(problem).equivalent
    cont = continuous_plant(res, loop)
    lin, n = res.linear, res.linear.M.shape[0]
    N = cont.A.shape[0]
    w = 2 * math.pi * f_hz
    b_load = np.zeros(N)
    b_load[n:2 * n] = np.linalg.solve(lin.M, load_vector)
    A = cont.A.astype(complex)
    names_a, names_s = [a.name for a in problem.actuators], [s.name for s in problem.sensors]
    ia = names_a.index(problem.tuning.actuator) if problem.tuning.actuator else 0
    isen = names_s.index(problem.tuning.sensor) if problem.tuning.sensor else 0
    if params is not None:
        K = _controller_response(params, w) * np.exp(-1j * w * cont.delay_s)
        A = A + K * np.outer(cont.B[:, ia], cont.C[isen])
    x = np.linalg.solve(1j * w * np.eye(N) - A, b_load)
    na = len(problem.actuators)
    W = lin.B.T  # the attachments' displacement rows
    stroke = x[2 * n:2 * n + na] - W @ x[:n]
    command = (K * (cont.C[isen] @ x)) if params is not None else 0.0
    acc_mid = (1j * w) ** 2 * (res.chain.midspan_row @ x[:n])
    return {"midspan_acceleration_m_per_s2": float(abs(acc_mid)), "stroke_m": np.abs(stroke).tolist(),
            "command_N": float(abs(command)), "frequency_hz": f_hz}


def crowd_load_vector(problem: Problem, strips: int = 200) -> np.ndarray:
    """Generalised forces (N per N/m², one per mode) of a load per m² over the whole deck
    signed with the empty deck's mode 1, as HiVoSS places it."""
    L = problem.bridge.length_m
    width = problem.simulation.deck_width_m or problem.bridge.deck_width_m
    xs = (np.arange(strips) + 0.5) * L / strips
    empty = analyse_model(problem, PedestrianScenario("empty"))
    rows = empty.chain.layout.interpolation_matrix(xs)
    return (rows * (np.sign(rows @ empty.modes.shapes[:, 0]) * width * L / strips)[:, None]).sum(axis=0)


def hivoss_comfort(problem: Problem, params: ControllerParams | None,
                   classes: tuple[str, ...] = TRAFFIC_CLASSES_CHECKED) -> list[dict]:
    """Per traffic class: the crowd (HiVoSS, at the loaded first frequency), the steady
    peak midspan acceleration without and with the controller, the comfort class of each,
    and the actuator's stroke and command against its limits."""
    b, a = problem.bridge, problem.inertial
    L = b.length_m
    opts = dataclasses.replace(problem.simulation.code_options(), design_code="hivoss")
    width = problem.simulation.deck_width_m or b.deck_width_m
    xs = (np.arange(200) + 0.5) * L / 200
    empty = analyse_model(problem, PedestrianScenario("empty"))
    shape1 = empty.chain.layout.interpolation_matrix(xs) @ empty.modes.shapes[:, 0]
    load_vec = crowd_load_vector(problem)
    s_eff = effective_span_m(shape1, xs)  # HiVoSS does not use it; the UK NA's S_eff, as the load cases pass it
    out = []
    for tc in classes:
        o = dataclasses.replace(opts, hivoss_traffic_class=tc)
        f1, z1 = float(empty.modes.frequencies_hz[0]), float(empty.damping_ratios[0])
        cl = crowd_load(o, f1, area_m2=L * width, zeta=z1, span_m=L, effective_span=s_eff)
        n_int = max(1, int(round(cl.persons)))
        crowd = PedestrianScenario(f"crowd_{tc}", (problem.simulation.pedestrian_mass_kg * cl.persons / n_int,) * n_int,
                                   tuple((np.arange(n_int) + 0.5) * L / n_int))
        loaded = analyse_model(problem, crowd)
        f = float(loaded.modes.frequencies_hz[0])
        cl = crowd_load(o, f, area_m2=L * width, zeta=float(loaded.damping_ratios[0]), span_m=L, effective_span=s_eff)
        row = {"traffic_class": tc, "persons": cl.persons, "load_frequency_hz": f,
               "load_amplitude_N_per_m2": cl.amplitude_N_per_m2}
        for label, p in (("uncontrolled", None), ("controlled", params)):
            if label == "controlled" and params is None:
                continue
            ss = crowd_steady_state(problem, p, crowd, cl.amplitude_N_per_m2 * load_vec, f)
            v = verdict(o, ss["midspan_acceleration_m_per_s2"])
            row[label] = {**ss, "verdict": v,
                          "stroke_exceeded": a is not None and max(ss["stroke_m"]) > a.stroke_limit_m,
                          "force_exceeded": a is not None and ss["command_N"] > a.force_limit_N}
        out.append(row)
    return out
