"""The plate-chain model of a stress ribbon, built symbolically in CasADi.

``plate_chain(bridge, handrail, actuators, sensors)`` returns a frozen
:class:`PlateChain` holding named ``casadi.Function`` objects. Generalised coordinates
``q`` are the heights of the N-1 inner joints (m, positive up); the end joints are fixed
vertically. The horizontal degree of freedom of the chain is dropped: the two bearings
move symmetrically, each by half of the chain's horizontal shortening Δ(q), which also
fixes the horizontal motion of every joint (the paper's assumption).

Inputs of the Functions (names are part of the interface):

``q``, ``qd``, ``qdd``
    joint heights (m), velocities (m/s), accelerations (m/s²), shape (N-1,)
``u``
    actuator-pair tensions (N), shape (n_actuators,)
``p``
    the parameters identification may fit, see :data:`PARAMETER_NAMES`
``m_ped``
    pedestrian point masses as per-plate moments (m0, m1, m2) = Σ m (1, ξ, ξ²),
    shape (3 N,), see :func:`ribbonopt.model.pedestrians.pedestrian_moments`.

The equations of motion are ``M(q) qdd = rhs(q, qd, u, p, m_ped)`` (structural damping
is added on the linear level, see :mod:`ribbonopt.model.linear`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ribbonopt.geometry.layout import ChainLayout
from ribbonopt.geometry.parameters import PARAMETER_NAMES
from ribbonopt.geometry.tendons import tendon_members
from ribbonopt.model.statics import ChainStatics, chain_statics
from ribbonopt.problem.schema import ActuatorSpec, BridgeSpec, HandrailSpec, SensorSpec

__all__ = ["PARAMETER_NAMES", "PlateChain", "plate_chain", "nominal_parameters"]

def nominal_parameters(bridge: BridgeSpec) -> np.ndarray:
    """The parameter vector ``p`` of a bridge description, shape (4,)."""
    return np.array(
        [
            bridge.prestress_N,
            bridge.bearing_stiffness_N_per_m,
            1.0,
            bridge.railing_stiffness_Nm_per_rad,
        ]
    )


def _symbolic(name: str) -> property:
    """One of the chain's CasADi Functions, built (all together) on first use."""
    return property(lambda self: self._functions[name], doc=f"the chain's ``{name}`` casadi.Function (built on first use)")


@dataclass(frozen=True)
class PlateChain:
    """A built plate-chain model: layout, named Functions, and the specs it came from.

    Attributes
    ----------
    potential : Function ``(q, u, p, m_ped) -> V``
        strain energy of the bearings and railing springs, gravity, and the work of
        constant actuator tensions ``u`` (J).
    kinetic : Function ``(q, qd, p, m_ped) -> T`` (J).
    mass_matrix : Function ``(q, p, m_ped) -> M``, shape (N-1, N-1), kg.
    rhs : Function ``(q, qd, u, p, m_ped) -> f`` with ``M qdd = f`` (N).
    forward_dynamics : Function ``(q, qd, u, p, m_ped) -> qdd``.
    gradient : Function ``(q, u, p, m_ped) -> g`` = ∂V/∂q, zero at equilibrium.
    stiffness : Function ``(q, u, p, m_ped) -> K`` = ∂²V/∂q², N/m.
    handrail_length : Function ``(q) -> l``, length of each actuator's tendon path (m).
    handrail_jacobian : Function ``(q) -> dl_dq``, shape (n_actuators, N-1).
    horizontal_force : Function ``(q, p) -> H``, bearing force P + k Δ/2 (N).
    sensor_rows : ndarray (n_sensors, N-1); a sensor reads ``row @ q`` (or qd, qdd).
    """

    bridge: BridgeSpec
    handrail: HandrailSpec
    actuators: tuple[ActuatorSpec, ...]
    sensors: tuple[SensorSpec, ...]
    layout: ChainLayout
    sensor_rows: np.ndarray
    post_positions_m: np.ndarray
    #: the static model in closed form (sag, stiffness, mass at rest, tendons): what the
    #: model stage needs, without the symbolic build below
    statics: ChainStatics

    @cached_property
    def _functions(self) -> dict[str, ca.Function]:
        # built on first use: the symbolic build costs more than the sag, the linear model
        # and the modes together, and only the simulator and identification need it
        return _symbolic_functions(self.bridge, self.handrail, self.actuators, self.layout)

    potential = _symbolic("potential")
    kinetic = _symbolic("kinetic")
    mass_matrix = _symbolic("mass_matrix")
    #: (q, v, p, m_ped) → M(q) v, in O(N) operations
    mass_times = _symbolic("mass_times")
    rhs = _symbolic("rhs")
    forward_dynamics = _symbolic("forward_dynamics")
    gradient = _symbolic("gradient")
    stiffness = _symbolic("stiffness")
    #: (q, u, p, m_ped) → (∂V/∂q, K) in one call
    gradient_and_stiffness = _symbolic("gradient_and_stiffness")
    handrail_length = _symbolic("handrail_length")
    handrail_jacobian = _symbolic("handrail_jacobian")
    horizontal_force = _symbolic("horizontal_force")
    shortening = _symbolic("shortening")

    @property
    def n_dof(self) -> int:
        return self.layout.n_plates - 1

    @property
    def n_actuators(self) -> int:
        return len(self.actuators)

    @cached_property
    def midspan_row(self) -> np.ndarray:
        row = self.layout.interpolation_row(0.5 * self.layout.length_m)
        row.flags.writeable = False  # cached: shared by every scenario's model
        return row


def _plate_kinematics(dz: ca.SX, L: np.ndarray, geometry: str):
    """Per-plate angle, sine, cosine and horizontal shortening from height differences."""
    if geometry == "exact":
        s = dz / L
        c = ca.sqrt(1 - s**2)
        theta = ca.asin(s)
    else:  # the paper: θ = Δz/L, cos θ ≈ 1 - θ²/2
        theta = dz / L
        s = theta
        c = 1 - theta**2 / 2
    shortening = L * (1 - c)
    return theta, s, c, shortening


def plate_chain(
    bridge: BridgeSpec,
    handrail: HandrailSpec,
    actuators: tuple[ActuatorSpec, ...] = (),
    sensors: tuple[SensorSpec, ...] = (),
) -> PlateChain:
    """Build the plate-chain model: its static model now, its symbolic Functions on first use.

    Raises ``ValueError`` for an actuator or sensor that does not fit on the chain
    (the loader turns it into a :class:`ProblemError` naming the key).
    """
    layout = ChainLayout(tuple(np.asarray(bridge.plate_lengths_m, dtype=float)))
    nq = layout.n_plates - 1
    statics = chain_statics(layout, bridge, handrail, actuators)  # checks each actuator's tendon
    sensor_rows = np.array([layout.interpolation_row(s.position_m) for s in sensors]).reshape(len(sensors), nq)
    return PlateChain(bridge=bridge, handrail=handrail, actuators=tuple(actuators), sensors=tuple(sensors),
                      layout=layout, sensor_rows=sensor_rows,
                      post_positions_m=layout.post_positions_m(handrail.post_fractions), statics=statics)


def _symbolic_functions(bridge: BridgeSpec, handrail: HandrailSpec, actuators: tuple[ActuatorSpec, ...],
                        layout: ChainLayout) -> dict[str, ca.Function]:
    """The chain's named CasADi Functions (see :class:`PlateChain`)."""
    L = np.asarray(bridge.plate_lengths_m, dtype=float)
    N = len(L)
    nq = N - 1
    x_joint0 = layout.joint_positions_m
    m_plate0 = np.asarray(bridge.plate_masses_kg, dtype=float)
    I_plate0 = np.asarray(bridge.plate_inertias_kgm2, dtype=float)
    g = bridge.gravity_m_per_s2
    h = handrail.height_m

    q = ca.SX.sym("q", nq)
    qd = ca.SX.sym("qd", nq)
    u = ca.SX.sym("u", len(actuators))
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    m_ped = ca.SX.sym("m_ped", 3 * N)
    prestress, k_bearing, mass_scale, k_rail = (p[i] for i in range(4))

    z = ca.vertcat(0, q, 0)  # joint heights, shape (N+1,)
    dz = z[1:] - z[:-1]
    theta, sin_t, cos_t, short = _plate_kinematics(dz, L, bridge.geometry)
    delta = ca.sum1(short)
    # horizontal displacement of each joint: left bearing moves in by Δ/2
    X = ca.vertcat(delta / 2, delta / 2 - ca.cumsum(short))
    J_x = ca.jacobian(X, q)  # (N+1, nq)
    J_t = ca.jacobian(theta, q)  # (N, nq)
    gamma_x = ca.jtimes(ca.jtimes(X, q, qd), q, qd)  # convective horizontal accelerations
    gamma_t = ca.jtimes(ca.jtimes(theta, q, qd), q, qd)

    # joint mass matrix: plate centre = mean of its joints; pedestrians via moments
    mp = ca.reshape(m_ped, 3, N)
    m0, m1, m2 = mp[0, :].T, mp[1, :].T, mp[2, :].T
    m_plate = mass_scale * m_plate0
    I_plate = mass_scale * I_plate0
    a_diag = m_plate / 4 + (m0 - 2 * m1 + m2)  # joint i-1 of plate i
    b_diag = m_plate / 4 + m2  # joint i of plate i
    c_off = m_plate / 4 + (m1 - m2)
    Mj = ca.SX.zeros(N + 1, N + 1)
    for i in range(N):
        Mj[i, i] += a_diag[i]
        Mj[i + 1, i + 1] += b_diag[i]
        Mj[i, i + 1] += c_off[i]
        Mj[i + 1, i] += c_off[i]

    vz = ca.vertcat(0, qd, 0)
    vx = ca.mtimes(J_x, qd)
    omega = ca.mtimes(J_t, qd)
    T = 0.5 * (ca.dot(vz, ca.mtimes(Mj, vz)) + ca.dot(vx, ca.mtimes(Mj, vx)))
    T += 0.5 * ca.dot(I_plate * omega, omega)

    # potential: bearings (prestress + spring, per end u = Δ/2), railing springs, gravity
    V = prestress * delta + k_bearing * delta**2 / 4
    if N > 2:
        V += 0.5 * k_rail * ca.sumsqr(theta[1:] - theta[:-1])
    V += g * ca.sum1(m_plate * (z[:-1] + z[1:]) / 2)
    V += g * ca.sum1((m0 - m1) * z[:-1] + m1 * z[1:])

    # handrail: post tops at height h on the plate normals; members between posts
    post_x0 = layout.post_positions_m(handrail.post_fractions)
    tops = []
    for i in range(N):
        for f in handrail.post_fractions:
            px = (1 - f) * (x_joint0[i] + X[i]) + f * (x_joint0[i + 1] + X[i + 1]) - h * sin_t[i]
            pz = (1 - f) * z[i] + f * z[i + 1] + h * cos_t[i]
            tops.append((px, pz))
    member_len = [
        ca.sqrt((tops[k + 1][0] - tops[k][0]) ** 2 + (tops[k + 1][1] - tops[k][1]) ** 2)
        for k in range(len(tops) - 1)
    ]
    lengths = []
    for act in actuators:
        members = tendon_members(post_x0, act, layout.length_m)
        lengths.append(sum(member_len[k] for k in members))
    ell = ca.vertcat(*lengths) if lengths else ca.SX(0, 1)
    dl_dq = ca.jacobian(ell, q)

    V_total = V + (ca.dot(u, ell) if actuators else 0)
    grad = ca.gradient(V_total, q)
    K = ca.jacobian(grad, q)

    # Lagrange's equations for T = 1/2 Σ m |J q̇|² + ...: d/dt ∂T/∂q̇ - ∂T/∂q = M q̈ + b
    # Jᵀ w by reverse mode through X and θ: O(N), where the dense Jacobians' products are O(N²)
    bias = ca.jtimes(X, q, ca.mtimes(Mj, gamma_x), True) + ca.jtimes(theta, q, I_plate * gamma_t, True)
    rhs = -grad - bias

    Mq = Mj[1:-1, 1:-1]
    fn_kin = ca.Function("kin_parts", [q, p, m_ped], [Mq, J_x, Mj, J_t, I_plate])
    qm = ca.MX.sym("q", nq)
    pm = ca.MX.sym("p", len(PARAMETER_NAMES))
    mm = ca.MX.sym("m_ped", 3 * N)
    Mq_m, Jx_m, Mj_m, Jt_m, I_m = fn_kin(qm, pm, mm)
    M_mx = Mq_m + ca.mtimes(Jx_m.T, ca.mtimes(Mj_m, Jx_m)) + ca.mtimes(Jt_m.T, ca.mtimes(ca.diag(I_m), Jt_m))
    mass_matrix = ca.Function("mass_matrix", [qm, pm, mm], [M_mx], ["q", "p", "m_ped"], ["M"])
    # M(q) v without forming M: forward then reverse through the horizontal motion and the
    # angles, O(N) where forming M is O(N²) and solving with it O(N³) (the simulator's
    # stages refine a solve with the sample's first M by it)
    v = ca.SX.sym("v", nq)
    Mv = (ca.mtimes(Mj, ca.vertcat(0, v, 0))[1:-1] + ca.jtimes(X, q, ca.mtimes(Mj, ca.jtimes(X, q, v)), True)
          + ca.jtimes(theta, q, I_plate * ca.jtimes(theta, q, v), True))
    mass_times = ca.Function("mass_times", [q, v, p, m_ped], [Mv], ["q", "v", "p", "m_ped"], ["Mv"])
    rhs_fn = ca.Function("rhs", [q, qd, u, p, m_ped], [rhs], ["q", "qd", "u", "p", "m_ped"], ["rhs"])
    qdm = ca.MX.sym("qd", nq)
    um = ca.MX.sym("u", len(actuators))
    qdd_mx = ca.solve(M_mx, rhs_fn(qm, qdm, um, pm, mm))
    forward = ca.Function(
        "forward_dynamics", [qm, qdm, um, pm, mm], [qdd_mx], ["q", "qd", "u", "p", "m_ped"], ["qdd"]
    )

    return dict(
        potential=ca.Function("potential", [q, u, p, m_ped], [V_total], ["q", "u", "p", "m_ped"], ["V"]),
        kinetic=ca.Function("kinetic", [q, qd, p, m_ped], [T], ["q", "qd", "p", "m_ped"], ["T"]),
        mass_matrix=mass_matrix,
        mass_times=mass_times,
        rhs=rhs_fn,
        forward_dynamics=forward,
        gradient=ca.Function("gradient", [q, u, p, m_ped], [grad], ["q", "u", "p", "m_ped"], ["g"]),
        stiffness=ca.Function("stiffness", [q, u, p, m_ped], [K], ["q", "u", "p", "m_ped"], ["K"]),
        gradient_and_stiffness=ca.Function("gradient_and_stiffness", [q, u, p, m_ped], [grad, K],
                                           ["q", "u", "p", "m_ped"], ["g", "K"]),
        handrail_length=ca.Function("handrail_length", [q], [ell], ["q"], ["l"]),
        handrail_jacobian=ca.Function("handrail_jacobian", [q], [dl_dq], ["q"], ["dl_dq"]),
        horizontal_force=ca.Function(
            "horizontal_force", [q, p], [prestress + k_bearing * delta / 2], ["q", "p"], ["H"]
        ),
        shortening=ca.Function("shortening", [q], [delta], ["q"], ["delta"]),
    )
