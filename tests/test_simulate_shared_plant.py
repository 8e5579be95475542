"""One compiled plant for every bridge of a problem (issue 39): the bridge's parameters
(p, the damping matrix, the handrail lengths at the operating point, the pre-tensions)
are an input of the compiled plant, so the model, the vertices of the declared
uncertainty and the damping matrices of standing people share one library.

Held to the Python reference path (CasADi's virtual machine on the plant with the
parameters folded in as constants, as it was built before they were inputs, and the
controller's Python twin) on two bridges far apart; and a simulation over every vertex
of set-up A's box compiles the plant once."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.controller import Controller
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.plant.variants import PlantVariant
from ribbonopt.simulate import engine
from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.engine import run_python
from ribbonopt.simulate.loads import LoadCase
from ribbonopt.simulate.uncertainty import VertexRuns, simulated_variants

DESIGN = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
#: the compiled loop against the Python twin, as tests/test_simulate.py holds them (the two
#: evaluate the same arithmetic in another order: rounding, carried over the samples)
C_VS_PYTHON_RTOL = 1e-9


@pytest.fixture(scope="module")
def sim(default_problem):
    return Simulator(default_problem, Controller.single_loop(DESIGN, default_problem, source="test"))


def test_one_compiled_plant_runs_two_bridges_as_the_python_reference(sim, default_problem):
    """The model and a soft, heavy vertex (prestress -15 %, bearings x0.6, deck mass x1.1)
    on the one compiled loop, each against the reference path at its own parameters; the
    two bridges' responses differ by far more than that tolerance, so the parameters
    really reach the compiled plant."""
    b = default_problem.bridge
    soft = sim.at_variant(PlantVariant(prestress_N=0.85 * b.prestress_N,
                                       bearing_stiffness_N_per_m=0.6 * b.bearing_stiffness_N_per_m, mass_scale=1.1))
    assert soft.plant.structure is sim.plant.structure
    assert not np.allclose(soft.plant.parameters, sim.plant.parameters)
    loop = sim.loop("controlled")
    case = LoadCase("walk", 0.6, pacing_hz=1.33)  # the same footfall on both bridges
    series = []
    for s in (sim, soft):
        load = s.load(case)
        x0 = s.initial_state(case, load)
        noise = np.zeros((load.force.shape[0], s.plant.n_sensors))
        c = loop.run(x0, load, noise, parameters=s.plant.parameters)
        py = run_python(s.plant, ControllerTwin(s.configs["controlled"], default_problem.muscle), x0, load, noise)
        scale = np.max(np.abs(py.y), axis=0)
        np.testing.assert_allclose(c.y, py.y, rtol=C_VS_PYTHON_RTOL, atol=1e-12)
        np.testing.assert_array_equal(c.status, py.status)
        assert np.max(np.abs(c.y[:, -1])) > 0.01  # the walker moves the deck
        series.append((c.y[:, -1], scale[-1]))
    (a, peak), (a_soft, _) = series
    assert np.max(np.abs(a - a_soft)) > 0.05 * peak


def test_every_vertex_and_damping_matrix_shares_one_compiled_plant(default_problem, monkeypatch):
    """Set-up A's box (prestress and bearing stiffness: 4 vertices), a free decay and a
    decay with people standing (another damping matrix) at the model and each vertex:
    one plant library is asked of the build cache (and built at most once: the test's
    other loops may have left it there), and one loop library per controller."""
    asked, built = [], []
    real = engine.cached_library

    def counting(prefix, sources, build, **kw):
        asked.append((prefix, hash(tuple(sorted(sources.items())))))

        def counted_build(work, out):
            built.append(prefix)
            build(work, out)

        return real(prefix, sources, counted_build, **kw)

    monkeypatch.setattr(engine, "cached_library", counting)
    sim = Simulator(default_problem, Controller.single_loop(DESIGN, default_problem, source="test"))
    variants = simulated_variants(default_problem)
    assert len(variants) == 4
    vertices = VertexRuns(sim, variants)
    cases = (LoadCase("free", 0.05), LoadCase("free", 0.05, standing_count=3, name="standing"))
    for case in cases:
        res = sim.simulate(case)
        rec = vertices.record(case, {r.label: r.metrics for r in res.runs})
        assert len(rec["vertices"]) == 4
    assert len({v.plant.parameters.tobytes() for v in vertices._at.values()}) == 4  # four bridges ran
    assert len({sim.plant_for(sim.load(c)).parameters.tobytes() for c in cases}) == 2  # two damping matrices
    plants = [k for k in asked if k[0] == "libplant"]
    assert len(set(plants)) == 1 and len(plants) == 2  # one source, asked by the two loops
    assert built.count("libplant") <= 1
    assert len({k for k in asked if k[0] == "libsimloop"}) == 2  # uncontrolled and controlled
