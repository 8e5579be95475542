"""The model stage: problem → chain → operating point → linear model → modes → state space."""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.model.chain import PARAMETER_NAMES, PlateChain, nominal_parameters, plate_chain
from ribbonopt.model.equilibrium import OperatingPoint, operating_point
from ribbonopt.model.linear import LinearModel, Modes, StateSpace, damping_matrix, linearise, modal_analysis, state_space
from ribbonopt.model.modal import ModalBridge, modal_bridge, modal_linear, normalise_to_deck_peak
from ribbonopt.model.pedestrians import pedestrian_moments
from ribbonopt.problem.schema import PedestrianScenario, Problem
from ribbonopt.registry import KindRecipe, recipe

__all__ = ["ModelResult", "build_chain", "analyse_model", "scenario_moments", "structural_damping", "BRIDGE_KINDS",
           "BridgeKind"]


@dataclass(frozen=True)
class ModelResult:
    """Everything the model stage knows about one pedestrian scenario."""

    problem: Problem
    chain: PlateChain | ModalBridge  # the built bridge of its kind (BRIDGE_KINDS)
    scenario: PedestrianScenario
    p: np.ndarray
    op: OperatingPoint | None  # the sagged equilibrium; None: a modal bridge has no static model
    linear: LinearModel
    modes: Modes
    damping_ratios: np.ndarray
    C: np.ndarray
    state_space: StateSpace

    def comparison(self, configuration: str | None = None) -> dict | None:
        """Model against a frequency configuration, mode by mode (by index)."""
        conf = configuration or self.problem.compare_with
        if conf is None:
            return None
        meas = self.problem.measurement(conf)
        f = self.modes.frequencies_hz
        n = min(len(meas.values_hz), len(f))
        dev = [100 * (f[i] - meas.values_hz[i]) / meas.values_hz[i] for i in range(n)]
        return {"configuration": conf, "kind": meas.kind, "values_hz": list(meas.values_hz[:n]),
                "deviation_percent": dev, "source": meas.source}

    def to_json(self) -> dict:
        names = [a.name for a in self.problem.actuators]
        ss = self.state_space
        b = self.problem.bridge
        kind = {"plate_count": b.plate_count, "geometry": b.geometry,
                "parameters": dict(zip(PARAMETER_NAMES, map(float, self.p))),
                "midspan_sag_m": self.op.midspan_sag_m, "horizontal_force_N": self.op.horizontal_force_N,
                "shortening_m": self.op.shortening_m, "operating_point_q_m": self.op.q.tolist()} \
            if self.op is not None else {"bridge_kind": b.kind, "midspan_sag_m": None}
        return {
            "problem": self.problem.name,
            "scenario": self.scenario.name,
            **kind,
            "frequencies_hz": self.modes.frequencies_hz.tolist(),
            "mode_types": list(self.modes.types),
            "modal_masses_kg": self.modes.modal_masses_kg.tolist(),
            "damping_ratios": self.damping_ratios.tolist(),
            "actuator_participation": {
                n: self.modes.participation[:, j].tolist() for j, n in enumerate(names)
            },
            "actuator_participation_unit": ("modal force (N) per newton of pair tension" if self.op is not None else
                                            "modal force (N) per newton of point force") + ", unit-peak mode shapes",
            "comparison": self.comparison(),
            "state_space": {
                "A": ss.A.tolist(), "B": ss.B.tolist(), "C": ss.C.tolist(), "D": ss.D.tolist(),
                "states": list(ss.state_names), "inputs": list(ss.input_names), "outputs": list(ss.output_names),
            },
        }


def _build_plate_chain(problem: Problem) -> PlateChain:
    try:
        return plate_chain(problem.bridge, problem.handrail, problem.actuators, problem.sensors)
    except ValueError as exc:  # geometry that the loader could not check alone
        raise ProblemError(str(exc), file=problem.source_file) from None


def _plate_chain_linear(problem: Problem, chain: PlateChain, sc: PedestrianScenario, p: np.ndarray | None):
    p = nominal_parameters(problem.bridge) if p is None else np.asarray(p, float)
    m_ped = scenario_moments(problem, chain, sc)
    u0 = np.array([a.pretension_N for a in problem.actuators])
    op = operating_point(chain, p, m_ped, u0)
    lin = linearise(chain, op)
    modes = modal_analysis(lin)
    return p, op, lin, modes, structural_damping(problem, chain, p, m_ped, u0, lin, modes)


def _build_modal(problem: Problem) -> ModalBridge:
    return modal_bridge(problem.bridge, problem.actuators, problem.sensors)


def _modal_linear(problem: Problem, model: ModalBridge, sc: PedestrianScenario, p: np.ndarray | None):
    """``p`` is not used: the modes are given, with no parameters of a physical model behind them."""
    lin = modal_linear(model, sc.masses_kg, sc.positions_m)
    modes = normalise_to_deck_peak(modal_analysis(lin), lin)
    d = problem.damping
    if sc.masses_kg and d.pedestrians == "mass_only":  # the empty deck's diagonal damping, people add mass only
        C = np.diag(2 * np.asarray(d.ratios) * model.modal_masses_kg * model.omega_rad_s)
    else:
        C = damping_matrix(lin, modes, d.ratios, d.model, d.rayleigh_modes)
    return np.zeros(0), None, lin, modes, C


@dataclass(frozen=True)
class BridgeKind:
    """A kind of bridge model: how it is built from a problem, and how one scenario's
    linear model, modes and damping matrix follow (``linear(problem, model, scenario, p)
    -> (p, operating point or None, LinearModel, Modes, C)``)."""

    build: object
    linear: object


#: ``[bridge] kind`` → its model (docs/modal-bridge.md).
BRIDGE_KINDS = {"plate_chain": BridgeKind(_build_plate_chain, _plate_chain_linear),
                "modal": BridgeKind(_build_modal, _modal_linear)}

recipe(KindRecipe(
    "bridge kind", "model/analysis.py: BRIDGE_KINDS",
    "BridgeKind: build the bridge, and one scenario's linear model, modes and damping",
    ("model/<name>.py", "model/analysis.py", "problem/<name>_reader.py", "problem/loader.py", "problem/schema.py"),
    ("docs/modal-bridge.md", "docs/problem-format.md"),
    "the model in its own module and its BridgeKind entry; its [bridge] reader in its own module, named in "
    "problem/loader.py's BRIDGE_READERS; its spec (with kind and mode_count) in the schema",
    "scenarios, the tuner, the adversary and the held-out check (through analyse_model); stages written for "
    "the plate chain refuse it through Problem.require_plate_chain",
    evidence="modal was added this way beside plate_chain"))


def build_chain(problem: Problem) -> PlateChain | ModalBridge:
    """The problem's bridge model, of its kind (:data:`BRIDGE_KINDS`)."""
    return BRIDGE_KINDS[problem.bridge.kind].build(problem)


def scenario_moments(problem: Problem, chain: PlateChain, scenario: PedestrianScenario) -> np.ndarray:
    return pedestrian_moments(chain.layout, scenario.masses_kg, scenario.positions_m)


def _scenario(problem: Problem, name: str | None) -> PedestrianScenario:
    if name is None:
        return problem.scenarios[0] if problem.scenarios else PedestrianScenario("empty")
    for s in problem.scenarios:
        if s.name == name:
            return s
    allowed = [s.name for s in problem.scenarios]
    raise ProblemError(f"scenario {name!r} not defined; allowed: {allowed}", file=problem.source_file, key="scenarios")


#: per chain (by identity, dropped with the chain; a chain holds arrays and is not
#: hashable), the empty deck's damping matrix for each parameter vector and pre-tension
_DAMPING: dict[int, dict] = {}


def structural_damping(problem: Problem, chain: PlateChain, p: np.ndarray, m_ped: np.ndarray, u0: np.ndarray,
                       lin: LinearModel | None = None, modes: Modes | None = None) -> np.ndarray:
    """The structure's damping matrix with the pedestrians ``m_ped`` standing on the deck.

    The one convention for pedestrians and damping, ``[damping] pedestrians``, used by the
    tuner's scenarios (through :func:`analyse_model`) and the simulator's load cases:

    * ``keep_ratios`` (default): the listed modal ratios hold for the modes of the loaded
      deck (people bring the damping that keeps them; a standing person damps more than
      that, Shahabpoor, Pavic & Racic 2016);
    * ``mass_only``: the empty deck's damping matrix, people adding mass only, so a crowd
      that lowers ω₁ lowers ζ₁ too (ζ = c/(2 m ω)); the conservative bound.

    ``lin``/``modes``, the loaded deck's linear model, spare a linearisation.
    """
    d = problem.damping
    if np.any(m_ped) and d.pedestrians == "keep_ratios":
        if lin is None or modes is None:
            lin = linearise(chain, operating_point(chain, p, np.asarray(m_ped, float), u0))
            modes = modal_analysis(lin)
        return damping_matrix(lin, modes, d.ratios, d.model, d.rayleigh_modes)
    if not np.any(m_ped) and lin is not None and modes is not None:
        return damping_matrix(lin, modes, d.ratios, d.model, d.rayleigh_modes)
    # the empty deck's matrix, for a loaded deck under mass_only: built once per chain and p
    key = (np.asarray(p, float).tobytes(), np.asarray(u0, float).tobytes(), d)
    if id(chain) not in _DAMPING:
        _DAMPING[id(chain)] = {}
        weakref.finalize(chain, _DAMPING.pop, id(chain), None)
    cache = _DAMPING[id(chain)]
    if key not in cache:
        lin = linearise(chain, operating_point(chain, p, scenario_moments(problem, chain, PedestrianScenario("empty")), u0))
        if len(cache) > 64:  # an identification tries many p: keep memory bounded
            cache.clear()
        cache[key] = damping_matrix(lin, modal_analysis(lin), d.ratios, d.model, d.rayleigh_modes)
    return cache[key]


def analyse_model(
    problem: Problem,
    scenario: str | PedestrianScenario | None = None,
    *,
    chain: PlateChain | None = None,
    p: np.ndarray | None = None,
) -> ModelResult:
    """Run the model stage for one scenario (default: the first, usually the empty deck)."""
    chain = chain or build_chain(problem)
    sc = scenario if isinstance(scenario, PedestrianScenario) else _scenario(problem, scenario)
    p, op, lin, modes, C = BRIDGE_KINDS[problem.bridge.kind].linear(problem, chain, sc, p)
    n = lin.M.shape[0]
    Phi = modes.mass_normalised
    zeta = np.diag(Phi.T @ C @ Phi) / (2 * modes.omega_rad_s)
    ss = state_space(
        lin, C,
        sensor_names=tuple(s.name for s in problem.sensors),
        sensor_kinds=tuple(s.kind for s in problem.sensors),
        actuator_names=tuple(a.name for a in problem.actuators),
    )
    return ModelResult(problem, chain, sc, p, op, lin, modes, zeta[:n], C, ss)
