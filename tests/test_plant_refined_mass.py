"""The sampled plant's refined mass solve (issue 39): each Runge–Kutta stage solves with
the sample's first M(q) and one refinement by its own M(q) v. The simulated peaks are
those of the engine that forms and solves every stage's own M (``refine_mass=False``),
within the refinement's bound, and both are within the step's stated accuracy of an
independent integrator (DOP853 at 1e-11 on the unsplit continuous model)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.loads import LoadCase
from ribbonopt.simulate.plant import bridge_plant

#: ‖I - M(q₀)⁻¹ M(q)‖ ≲ 1e-4 over a sample, so one refinement leaves ≲ 1e-8 of the
#: acceleration (plant.py); the peaks over a few seconds may not move more than that
REFINED_REL = 1e-8
#: docs/simulate.md: a free decay from 2 cm is within 1e-3 of its peak of DOP853 on the
#: unsplit model over 0.3 s (the split's coupling error; 4x finer substeps change it by
#: 2e-9 of the peak)
STEP_REL = 1e-3


@pytest.fixture(scope="module")
def sim(default_problem):
    return Simulator(default_problem, None, backend="python")


@pytest.fixture(scope="module")
def sim_b():
    """Set-up B: two more pairs on anchored tendons (the three-mode problem's bridge too)."""
    from ribbonopt.problem.loader import load_problem

    return Simulator(load_problem(Path(__file__).parents[1] / "problems" / "tub_setup_b.toml"), None, backend="python")


def _run(plant, sim, case: LoadCase, n: int) -> np.ndarray:
    """Midspan acceleration at each sample of ``case``, the valves shut (no controller)."""
    load = sim.load(case)
    x, u = sim.initial_state(case, load), np.zeros(plant.n_muscles)
    out = np.empty(n)
    for k in range(n):
        fk, mk = load.force[k], load.m_ped_at(k)
        y, *handed = plant.outputs(x, u, fk, mk)  # the exact-solve plant hands no factor
        out[k] = float(y[-1])
        x = np.asarray(plant.step_given_qdd(x, u, fk, mk, *handed)).ravel()
    return out


CASES = (LoadCase("free", 2.0, initial_amplitude_m=0.02), LoadCase("walk", 2.0, pacing_hz=1.33))


#: set-up A's free decay and B's walk by default (each bridge, each kind of load once);
#: the other two pairs in the slow set
PAIRS = [pytest.param("a", CASES[0], id="free-a"), pytest.param("b", CASES[1], id="walk-b"),
         pytest.param("a", CASES[1], id="walk-a", marks=pytest.mark.slow),
         pytest.param("b", CASES[0], id="free-b", marks=pytest.mark.slow)]


@pytest.mark.parametrize("setup, case", PAIRS)
def test_refined_solve_keeps_the_peaks_of_the_exact_one(request, setup, case):
    sim = request.getfixturevalue("sim" if setup == "a" else "sim_b")
    md = sim.model
    exact = bridge_plant(sim.problem, md.chain, md.C, md.p, md.op.q, refine_mass=False)
    a_new, a_old = (_run(p, sim, case, 1500) for p in (sim.plant, exact))
    peak = np.max(np.abs(a_old))
    assert peak > 0.05  # the case moves the deck
    assert abs(np.max(np.abs(a_new)) / peak - 1) < REFINED_REL
    assert np.max(np.abs(a_new - a_old)) / peak < REFINED_REL


def test_step_within_its_accuracy_of_dop853(sim):
    """The error against DOP853 on the unsplit model is the split step's own (the air sees
    the contraction frozen over a sample), the refinement adding nothing to it."""
    md, case, steps = sim.model, CASES[0], 300
    exact = bridge_plant(sim.problem, md.chain, md.C, md.p, md.op.q, refine_mass=False)
    pl = sim.plant
    load = sim.load(case)
    x0 = sim.initial_state(case, load)
    u, f, mped = np.zeros(pl.n_muscles), load.force[0], load.m_ped_at(0)
    rhs = lambda t, z: np.asarray(pl.xdot(z, u, f, mped)).ravel()
    sol = solve_ivp(rhs, (0.0, (steps - 1) * sim.Ts), x0, method="DOP853", rtol=1e-11, atol=1e-13,
                    t_eval=np.arange(steps) * sim.Ts)
    ref = np.array([float(pl.outputs(sol.y[:, k], u, f, mped)[0][-1]) for k in range(steps)])
    peak = np.max(np.abs(ref))
    assert peak > 0.05
    err_new, err_old = (np.max(np.abs(_run(p, sim, case, steps) - ref)) / peak for p in (pl, exact))
    assert err_new < STEP_REL
    assert abs(err_new - err_old) < REFINED_REL
