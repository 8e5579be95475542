"""The design codes' pedestrian loads on a modal bridge, sampled as generalised forces.

The same loads as :func:`ribbonopt.simulate.loads.load_history` places on the plate
chain, from the same code models (:mod:`ribbonopt.codes`), on the retained modes: a
point load F at x is the generalised force φ(x) F, a load per m² over the deck the
integral of φ signed with mode 1. The people's mass: a walker or runner moving along
is one mass at its place each sample (:func:`ribbonopt.simulate.modal.simulate_modal`'s
``moving``), people who stay where they are (a group on the spot, a crowd, people
standing through a free decay) a :class:`PedestrianScenario`, so the damping follows
``[damping] pedestrians`` as in the tuner's scenarios.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ribbonopt.codes import crowd_load, person_load
from ribbonopt.codes.uk_na import effective_span_m
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario
from ribbonopt.simulate.loads import DEFAULT_JUMP_HZ, STEP_LENGTH_M, LoadCase, harmonic_series

__all__ = ["ModalLoad", "modal_load"]


@dataclass(frozen=True)
class ModalLoad:
    force_N: np.ndarray  # (samples, modes) generalised forces held over each sample
    standing: PedestrianScenario  # people who stay where they are (their mass)
    moving: tuple[float, np.ndarray] | None  # (mass kg, position per sample, NaN off the deck)
    description: dict
    pacing_hz: float | None


def _spread(name: str, mass_kg: float, count: float, length_m: float) -> PedestrianScenario:
    n = max(1, int(round(count)))
    return PedestrianScenario(name, (mass_kg * count / n,) * n, tuple(float(x) for x in (np.arange(n) + 0.5) * length_m / n))


def modal_load(case: LoadCase, problem, Ts: float) -> ModalLoad:
    """The sampled load of ``case`` on ``problem``'s modal bridge under its design code."""
    empty = analyse_model(problem, PedestrianScenario("empty"))
    layout = empty.chain.layout
    sim = problem.simulation
    code = sim.code_options()
    L = problem.bridge.length_m
    n_s = int(round(case.duration_s / Ts))
    t = np.arange(n_s) * Ts
    F = np.zeros((n_s, layout.shapes.shape[1]))
    G = case.pedestrian_mass_kg * problem.bridge.gravity_m_per_s2
    f1, zeta1 = float(empty.modes.frequencies_hz[0]), float(empty.damping_ratios[0])
    if case.kind == "free":
        x0 = 0.5 * L if case.position_m is None else case.position_m
        sc = PedestrianScenario("standing", (case.pedestrian_mass_kg,) * case.standing_count,
                                (x0,) * case.standing_count)
        return ModalLoad(F, sc, None, {"kind": "free", "initial_mode": case.initial_mode,
                                       "initial_amplitude_m": case.initial_amplitude_m,
                                       "standing_count": case.standing_count, "standing_at_m": x0}, None)
    f = case.pacing_hz or {"run": 2 * f1, "jump": DEFAULT_JUMP_HZ}.get(case.kind, f1)
    xs = (np.arange(200) + 0.5) * L / 200
    rows = layout.interpolation_matrix(xs)
    shape = rows @ empty.modes.shapes[:, 0]
    s_eff = effective_span_m(shape, xs)
    if case.kind in ("walk", "run", "jump"):
        pl = person_load(code, case.kind, f, G, zeta=zeta1, effective_span=s_eff)
        if case.kind == "jump":
            x0 = 0.5 * L if case.position_m is None else case.position_m
            F = (case.group_size * harmonic_series(pl.harmonics, f, t))[:, None] * layout.interpolation_row(x0)[None, :]
            sc = PedestrianScenario("jumping", (case.pedestrian_mass_kg,) * case.group_size, (x0,) * case.group_size)
            return ModalLoad(F, sc, None, {"kind": "jump", "pacing_hz": f, "group_size": case.group_size,
                                           "position_m": x0, "weight_N": G, **pl.description}, f)
        v_default = pl.speed_m_per_s if pl.speed_m_per_s is not None else STEP_LENGTH_M[case.kind] * f
        v = v_default if case.speed_m_per_s is None else case.speed_m_per_s
        x0 = (0.0 if v > 0 else 0.5 * L) if case.position_m is None else case.position_m
        x = x0 + v * t
        on = (x >= 0) & (x <= L)
        F = layout.interpolation_matrix(np.clip(x, 0, L)) * (harmonic_series(pl.harmonics, f, t) * on)[:, None]
        mass = case.pedestrian_mass_kg * pl.persons
        desc = {"kind": case.kind, "pacing_hz": f, "speed_m_per_s": v, "start_m": x0,
                "time_on_deck_s": float(on.sum() * Ts), "weight_N": G, "persons": pl.persons, **pl.description}
        if v > 0:
            return ModalLoad(F, PedestrianScenario("empty"), (mass, np.where(on, x, np.nan)), desc, f)
        sc = PedestrianScenario("on the spot", (case.pedestrian_mass_kg,) * pl.persons, (x0,) * pl.persons)
        return ModalLoad(F, sc, None, desc, f)
    if case.traffic_class is not None:
        code = replace(code, hivoss_traffic_class=case.traffic_class)
    width = sim.deck_width_m or problem.bridge.deck_width_m
    area = L * width
    cl = crowd_load(code, f, area_m2=area, zeta=zeta1, span_m=L, effective_span=s_eff)
    sc = _spread("crowd", case.pedestrian_mass_kg, cl.persons, L)
    if case.pacing_hz is None:  # the codes load at the occupied bridge's own f1
        f = float(analyse_model(problem, sc).modes.frequencies_hz[0])
        cl = crowd_load(code, f, area_m2=area, zeta=zeta1, span_m=L, effective_span=s_eff)
    w_vec = (rows * (np.sign(shape) * width * L / 200)[:, None]).sum(axis=0)  # N per (N/m²)
    F = (cl.amplitude_N_per_m2 * np.cos(2 * np.pi * f * t))[:, None] * w_vec[None, :]
    return ModalLoad(F, sc, None, {"kind": "crowd", "pacing_hz": f, "deck_area_m2": area,
                                   "load_amplitude_N_per_m2": cl.amplitude_N_per_m2, **cl.description}, f)
