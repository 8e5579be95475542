"""The closed-form static model (model/statics.py) against the symbolic one it replaced on
the model stage's path: the same ∂V/∂q, K, M, tendon lengths and Jacobian, and the same
sag, linear model and modes, to 1e-12 relative (issue 39: the model unchanged while built
without the symbolic Functions)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from ribbonopt.model.chain import nominal_parameters, plate_chain
from ribbonopt.model.equilibrium import operating_point
from ribbonopt.model.linear import linearise, modal_analysis
from ribbonopt.problem.loader import load_problem
from ribbonopt.problem.schema import ActuatorSpec, HandrailSpec

ROOT = Path(__file__).parents[1]
#: both routes compute exact derivatives of one potential; they differ by rounding only
REL = 1e-12


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _chains():
    """Set-ups A and B, both geometries, two post layouts, a local and an anchored tendon."""
    out = []
    for name in ("tub_setup_a.toml", "tub_setup_b.toml"):
        pr = load_problem(ROOT / "problems" / name)
        for geometry in ("small_angle", "exact"):
            b = dataclasses.replace(pr.bridge, geometry=geometry)
            out.append((f"{name}-{geometry}", plate_chain(b, pr.handrail, pr.actuators, pr.sensors)))
        acts = (ActuatorSpec("local", 3.1, "local"), ActuatorSpec("anchored", 7.0, anchors_m=(2.0, 11.0)))
        out.append((f"{name}-two-posts", plate_chain(dataclasses.replace(pr.bridge, geometry="exact"),
                                                     HandrailSpec(1.1, (0.2, 0.7)), acts, pr.sensors)))
    return out


CHAINS = _chains()


@pytest.mark.parametrize("label,chain", CHAINS, ids=[c[0] for c in CHAINS])
def test_statics_are_the_symbolic_model(label, chain):
    rng = np.random.default_rng(39)
    st = chain.statics
    for _ in range(3):
        # a sag of up to 0.3 m with a random shape, loaded by people and tendons
        q = -0.3 * rng.random(chain.n_dof)
        u = 2000 * rng.random(chain.n_actuators)
        p = nominal_parameters(chain.bridge) * (1 + 0.2 * rng.random(4))
        p[3] = 2e4 * (1 + rng.random())  # railing springs (the set-ups have none)
        m = 80 * rng.random(3 * chain.layout.n_plates)
        g, K = (np.asarray(a) for a in chain.gradient_and_stiffness(q, u, p, m))
        g2, K2 = st.gradient_and_stiffness(q, u, p, m)
        assert _rel(g2, g.ravel()) < REL and _rel(K2, K) < REL
        assert _rel(st.mass_matrix(q, p, m), chain.mass_matrix(q, p, m)) < REL
        v = rng.standard_normal(chain.n_dof)  # the simulator's O(N) product
        assert _rel(np.asarray(chain.mass_times(q, v, p, m)).ravel(), np.asarray(chain.mass_matrix(q, p, m)) @ v) < REL
        assert _rel(st.handrail_length_m(q), np.asarray(chain.handrail_length(q)).ravel()) < REL
        assert _rel(st.handrail_jacobian(q), chain.handrail_jacobian(q)) < REL
        assert abs(st.shortening_m(q) / float(chain.shortening(q)) - 1) < REL
        assert abs(st.horizontal_force_N(q, p) / float(chain.horizontal_force(q, p)) - 1) < REL


def _symbolic_route(chain, p, m_ped, u):
    """The model stage as it was: Newton on the symbolic ∇V, K; M and B symbolic; eigh."""
    from ribbonopt.model.equilibrium import _initial_guess

    q = _initial_guess(chain, p, m_ped)
    for _ in range(50):
        g, K = (np.asarray(a) for a in chain.gradient_and_stiffness(q, u, p, m_ped))
        dq = np.linalg.solve(K, -g.ravel())
        q = q + dq
        if np.linalg.norm(dq) <= 1e-14 * (1 + np.linalg.norm(q)):
            break
    M = np.asarray(chain.mass_matrix(q, p, m_ped))
    K = np.asarray(chain.stiffness(q, u, p, m_ped))
    return q, np.sqrt(sla.eigh(0.5 * (K + K.T), 0.5 * (M + M.T), eigvals_only=True))


@pytest.mark.parametrize("label,chain", CHAINS[:3], ids=[c[0] for c in CHAINS[:3]])
def test_sag_and_modes_unchanged(label, chain):
    rng = np.random.default_rng(7)
    p = nominal_parameters(chain.bridge)
    p[3] = 3e4
    m = 70 * rng.random(3 * chain.layout.n_plates)
    u = np.full(chain.n_actuators, 500.0)
    op = operating_point(chain, p, m, u)
    modes = modal_analysis(linearise(chain, op))
    q_ref, w_ref = _symbolic_route(chain, p, m, u)
    assert _rel(op.q, q_ref) < REL
    assert _rel(modes.omega_rad_s, w_ref) < REL
