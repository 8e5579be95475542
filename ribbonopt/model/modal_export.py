"""Write a plate-chain problem's own modes as a modal problem (``[bridge] kind = "modal"``).

The stations are the chain's joints and the interpolation piecewise linear: a rigid
plate moves as the straight line between its joints, so at the empty deck's operating
point the modal bridge carries a pedestrian exactly as the chain does. What it does not
carry is the chain's geometric stiffening under extra weight (a crowd sags the ribbon and
raises its horizontal force): a modal bridge adds mass only (docs/modal-bridge.md).

``python -m ribbonopt.model.modal_export problems/tub_setup_a.toml OUT.toml`` writes it.
"""

from __future__ import annotations

import sys

import numpy as np

from ribbonopt.model.analysis import ModelResult, analyse_model
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["modal_problem_text"]


def _list(xs, quantum: float = 0.0) -> str:
    """Ten significant digits; with ``quantum``, rounded to its multiples first, so that
    what is rounding (an eigenvector's 1e-16 at a node, a finite difference's 1e-12) is
    written as 0 and the file does not change with the last bits of a solve."""
    xs = np.asarray(xs, float)
    if quantum > 0:
        xs = np.round(xs / quantum) * quantum + 0.0  # + 0.0: no "-0"
    return "[" + ", ".join(f"{float(x):.10g}" for x in xs) + "]"


#: unit-peak shapes and modal forces per newton: digits below this are the solver's rounding
_SHAPE_QUANTUM = 1e-12
#: the weight stiffening, relative to its largest entry (the probe's sag solve converges to ~1e-12)
_STIFFENING_RELATIVE_QUANTUM = 1e-9


#: The small mass (kg) whose effect on the chain's stiffness gives its first-order
#: stiffening per kg: 1.8 % of a plate, linear to 0.2 % in frequency up to TC1's 1125 kg
#: (tests/test_modal_bridge.py)
_PROBE_KG = 10.0


def weight_stiffening(problem: Problem, res: ModelResult, n: int) -> np.ndarray:
    """Per joint, the modal stiffness (N/m per kg, n × n, unit-peak shapes) a mass standing
    there adds to the plate chain: the sag and horizontal force it changes, to first order."""
    Phi = res.modes.shapes[:, :n]
    K0 = Phi.T @ res.linear.K @ Phi
    out = []
    for x in res.chain.layout.joint_positions_m:
        r = analyse_model(problem, PedestrianScenario("probe", (_PROBE_KG,), (float(x),)), chain=res.chain)
        out.append((Phi.T @ r.linear.K @ Phi - K0) / _PROBE_KG)
    return np.array(out)


#: [tuning] ranges of the plate chain's own parameters, which a modal bridge refuses
_PLATE_CHAIN_RANGES = ("prestress_range_N", "bearing_stiffness_range_N_per_m", "mass_scale_range")


def modal_problem_text(problem: Problem, res: ModelResult | None = None, n_modes: int | None = None,
                       actuator: str = "inertial", stiffening: bool = True) -> str:
    """The TOML of ``problem`` with its bridge replaced by the empty deck's modes (all, or
    the first ``n_modes``); sensors and scenarios stay. ``actuator = "inertial"``: the
    actuators become inertial at the same positions; ``"muscle_pair"``: the same muscle
    pairs, each by its modal forces (participation φᵀB at the empty deck), with the
    problem's [muscle], [force_control], [tuning] and [simulation] tables. ``stiffening``:
    the chain's first-order stiffening under weight at each joint (:func:`weight_stiffening`)."""
    res = res or analyse_model(problem, PedestrianScenario("empty"))
    n = res.modes.shapes.shape[1] if n_modes is None else n_modes
    x = res.chain.layout.joint_positions_m
    deck = res.chain.layout.interpolation_matrix(x) @ res.modes.shapes[:, :n]  # unit-peak shapes at the joints
    b = problem.bridge
    out = ["#:schema ../docs/schemas/problem.schema.json",
           f"# {problem.name} written as a modal bridge by ribbonopt.model.modal_export: the plate chain's",
           "# own empty-deck modes (shapes at its joints, unit peak; modal masses of those shapes).",
           f'name = "{problem.name}_modal"',
           f'description = "{problem.description} — as its own {n} modes (modal bridge)"',
           "", "[bridge]", 'kind = "modal"', f"length_m = {b.length_m:.10g}", f"deck_width_m = {b.deck_width_m:g}",
           'interpolation = "linear"            # rigid plates: straight between joints',
           f"stations_m = {_list(x)}",
           f'source = "modes of the plate-chain model of {problem.name} (ribbonopt.model.modal_export)"']
    if stiffening:
        G = weight_stiffening(problem, res, n)
        out += ["# per joint, the modal stiffness a kg standing there adds (the ribbon's sag and force change)",
                "weight_stiffening_N_per_m_per_kg = ["]
        q = _STIFFENING_RELATIVE_QUANTUM * float(np.max(np.abs(G)))
        out += ["  [" + ", ".join(_list(row, q) for row in Gs) + "]," for Gs in G]
        out += ["]"]
    for j in range(n):
        out += ["", "[[bridge.modes]]", f"frequency_hz = {res.modes.frequencies_hz[j]:.10g}",
                f"damping_percent = {100 * res.damping_ratios[j]:.10g}",
                f"modal_mass_kg = {res.modes.modal_masses_kg[j]:.10g}", f"shape = {_list(deck[:, j], _SHAPE_QUANTUM)}"]
    out += ["", "[actuator]", f'kind = "{actuator}"']
    for j, a in enumerate(problem.actuators):
        out += ["", "[[actuators]]", f'name = "{a.name}"', f"position_m = {a.position_m:.10g}"]
        if actuator == "muscle_pair":
            out += [f"pretension_N = {a.pretension_N:.10g}",
                    f"modal_forces_N_per_N = {_list(res.modes.participation[:n, j], _SHAPE_QUANTUM)}  # per unit-peak mode"]
    for s in problem.sensors:
        out += ["", "[[sensors]]", f'name = "{s.name}"', f"position_m = {s.position_m:.10g}", f'kind = "{s.kind}"']
    for sc in problem.scenarios:
        out += ["", "[[scenarios]]", f'name = "{sc.name}"']
        if sc.masses_kg:
            out += [f"masses_kg = {_list(sc.masses_kg)}", f"positions_m = {_list(sc.positions_m)}"]
    text = "\n".join(out) + "\n"
    if actuator == "muscle_pair":
        from ribbonopt.io.toml_write import dumps

        keep = {k: problem.raw[k] for k in ("muscle", "force_control", "tuning", "simulation") if k in problem.raw}
        if "tuning" in keep:  # a modal bridge has no prestress, bearings or plates to vary: the loop's box stays
            keep["tuning"] = {k: v for k, v in keep["tuning"].items() if k not in _PLATE_CHAIN_RANGES}
        text += "\n" + dumps(keep)
    return text


def main(argv=None) -> int:
    from ribbonopt.io.atomic import write_text
    from ribbonopt.problem.loader import load_problem

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m ribbonopt.model.modal_export PROBLEM.toml OUT.toml", file=sys.stderr)
        return 2
    write_text(args[1], modal_problem_text(load_problem(args[0])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
