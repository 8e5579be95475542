"""A bridge given by its retained modes (``[bridge] kind = "modal"``).

Generalised coordinates are the retained modes' amplitudes η (one per mode), each shape
scaled to unit peak at the stations (its modal mass rescaled to match, m/a² for a shape
divided by a). The deck's vertical displacement at x is φ(x)ᵀ η with φ(x) read between
stations by a not-a-knot cubic spline (``interpolation = "cubic_spline"``, the default: a
bending shape is smooth, C², and a spline through 9 stations of a half sine is within
3e-4 of it where piecewise-linear is 1.9e-2 off, tests/test_modal_bridge.py) or piecewise
linear (``"linear"``: for shapes with kinks, e.g. at a hinge or an intermediate support).

Pedestrians add point masses, kinetic energy ½ Σ m (φ(x)ᵀ η̇)², so in the retained basis

    M(people) = diag(m_i) + Σ_p m_p φ(x_p) φ(x_p)ᵀ,   K = diag(m_i ω_i²)

and the loaded modes are the generalised eigenproblem of that pair: exact within the
retained modes (Rayleigh–Ritz), the modes not retained being the only approximation.
A cable-supported deck also stiffens under weight; where the problem gives that
(``weight_stiffening_N_per_m_per_kg``: per station, the modal stiffness added per kg
standing there), K gains Σ_p m_p G(x_p), G linear between stations: first order in the
weight, and for rigid plates exact in how a point's weight splits between two joints.
A point force F at x_a is the generalised force φ(x_a) F; a sensor at x_s reads φ(x_s)ᵀ η.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.interpolate import CubicSpline

from ribbonopt.model.linear import LinearModel, Modes
from ribbonopt.problem.schema import ActuatorSpec, ModalBridgeSpec, SensorSpec

__all__ = ["ModalLayout", "ModalBridge", "modal_bridge", "modal_linear", "normalise_to_deck_peak"]


@dataclass(frozen=True)
class ModalLayout:
    """The deck's displacement as rows over the modal coordinates: φ(x)ᵀ."""

    stations_m: np.ndarray  # (n_stations,)
    shapes: np.ndarray  # (n_stations, n_modes), unit peak at the stations
    interpolation: str
    length_m: float
    stiffening: np.ndarray | None = None  # (n_stations, n, n) N/m per kg, for the unit-peak shapes

    def stiffening_at(self, positions_m) -> np.ndarray:
        """(people, n, n): the stiffness added per kg at each position, linear between stations."""
        x = np.clip(np.asarray(positions_m, float), 0.0, self.length_m)
        i = np.clip(np.searchsorted(self.stations_m, x, side="right") - 1, 0, len(self.stations_m) - 2)
        xi = (x - self.stations_m[i]) / (self.stations_m[i + 1] - self.stations_m[i])
        return (1 - xi)[:, None, None] * self.stiffening[i] + xi[:, None, None] * self.stiffening[i + 1]

    @cached_property
    def _spline(self):
        return CubicSpline(self.stations_m, self.shapes, axis=0) if self.interpolation == "cubic_spline" else None

    def interpolation_matrix(self, positions_m) -> np.ndarray:
        """Rows φ(x)ᵀ at each position, shape (len(positions), n_modes)."""
        x = np.clip(np.atleast_1d(np.asarray(positions_m, float)), 0.0, self.length_m)
        if self._spline is not None:
            return np.asarray(self._spline(x)).reshape(len(x), self.shapes.shape[1])
        return np.column_stack([np.interp(x, self.stations_m, self.shapes[:, j]) for j in range(self.shapes.shape[1])])

    def interpolation_row(self, position_m: float) -> np.ndarray:
        return self.interpolation_matrix([position_m])[0]

    @cached_property
    def _mirror(self) -> tuple[np.ndarray, np.ndarray]:
        s = np.linspace(0.0, self.length_m, 201)
        return self.interpolation_matrix(s), self.interpolation_matrix(self.length_m - s)

    def mirror_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows at 201 points along the deck and at their mirror images (mode types)."""
        return self._mirror


@dataclass(frozen=True)
class ModalBridge:
    """A built modal bridge: the role the plate chain plays for ``kind = "plate_chain"``."""

    bridge: ModalBridgeSpec
    actuators: tuple[ActuatorSpec, ...]
    sensors: tuple[SensorSpec, ...]
    layout: ModalLayout
    omega_rad_s: np.ndarray  # (n,)
    modal_masses_kg: np.ndarray  # (n,), of the unit-peak shapes
    actuator_rows: np.ndarray  # (n_actuators, n): a point force's generalised force, transposed
    sensor_rows: np.ndarray  # (n_sensors, n)
    midspan_row: np.ndarray  # (n,)

    @property
    def n_dof(self) -> int:
        return len(self.omega_rad_s)

    @property
    def n_actuators(self) -> int:
        return len(self.actuators)


def modal_bridge(bridge: ModalBridgeSpec, actuators, sensors) -> ModalBridge:
    raw = np.array([m.shape for m in bridge.modes], float).T  # (stations, modes)
    peak_idx = np.argmax(np.abs(raw), axis=0)
    a = raw[peak_idx, np.arange(raw.shape[1])]  # signed peak: the largest entry becomes +1
    shapes = raw / a
    masses = np.array([m.modal_mass_kg for m in bridge.modes]) / a**2
    G = None
    if bridge.weight_stiffening_N_per_m_per_kg is not None:  # the shapes divided by a: G_ij / (a_i a_j)
        G = np.asarray(bridge.weight_stiffening_N_per_m_per_kg, float) / np.outer(a, a)[None]
    layout = ModalLayout(np.asarray(bridge.stations_m, float), shapes, bridge.interpolation, bridge.length_m, G)
    n = shapes.shape[1]
    rows = lambda xs: layout.interpolation_matrix(xs) if len(xs) else np.zeros((0, n))  # noqa: E731
    return ModalBridge(
        bridge=bridge, actuators=tuple(actuators), sensors=tuple(sensors), layout=layout,
        omega_rad_s=2 * np.pi * np.array([m.frequency_hz for m in bridge.modes]),
        modal_masses_kg=masses,
        actuator_rows=_actuator_rows(actuators, rows, a),
        sensor_rows=rows([s.position_m for s in sensors]),
        midspan_row=layout.interpolation_row(bridge.length_m / 2),
    )


def _actuator_rows(actuators, rows, a: np.ndarray) -> np.ndarray:
    """Per actuator, its generalised forces per newton for the unit-peak shapes: given
    (``modal_forces_N_per_N``, for the shapes as given, so divided by their scaling a) or
    a point force's φ(x)."""
    out = rows([x.position_m for x in actuators])
    for j, x in enumerate(actuators):
        if x.modal_forces_N_per_N is not None:
            out[j] = np.asarray(x.modal_forces_N_per_N, float) / a
    return out


def modal_linear(model: ModalBridge, masses_kg, positions_m) -> LinearModel:
    """The retained modes' M and K with point masses on the deck (module docstring)."""
    if len(masses_kg) != len(positions_m):
        raise ValueError(f"{len(masses_kg)} pedestrian masses but {len(positions_m)} positions")
    M = np.diag(model.modal_masses_kg)
    if len(masses_kg):
        Phi = model.layout.interpolation_matrix(positions_m)  # (people, n)
        M = M + Phi.T @ (np.asarray(masses_kg, float)[:, None] * Phi)
    K = np.diag(model.modal_masses_kg * model.omega_rad_s**2)
    if len(masses_kg) and model.layout.stiffening is not None:
        K = K + np.einsum("p,pij->ij", np.asarray(masses_kg, float), model.layout.stiffening_at(positions_m))
    return LinearModel(M=0.5 * (M + M.T), K=K, B=model.actuator_rows.T.copy(), sensor_rows=model.sensor_rows,
                       midspan_row=model.midspan_row, mirror_rows=model.layout.mirror_rows(), op=None)


def normalise_to_deck_peak(modes: Modes, lin: LinearModel) -> Modes:
    """``modes`` rescaled to unit peak deck displacement along the deck (201 points), as the
    plate chain's shapes are (its coordinates are deck heights; these are amplitudes)."""
    fwd, _ = lin.mirror_rows
    deck = fwd @ modes.shapes
    k = np.argmax(np.abs(deck), axis=0)
    a = deck[k, np.arange(deck.shape[1])]
    shapes = modes.shapes / a
    return dataclasses.replace(modes, shapes=shapes, modal_masses_kg=modes.modal_masses_kg / a**2,
                               participation=modes.participation / a[:, None])
