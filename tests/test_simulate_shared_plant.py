"""One compiled plant for every bridge of a problem (issue 39): the plant's constants
(each bridge's numbers, folded in as CasADi builds it) are an input of the compiled
plant (ribbonopt/simulate/lift.py), so the model, the vertices of the declared
uncertainty and the damping matrices of standing people share one library.

Held to the Python reference path (CasADi's virtual machine on each bridge's own plant
and the controller's Python twin) on two bridges far apart; and a simulation over every
vertex of set-up A's box compiles the plant once."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.controller import Controller
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.plant.variants import PlantVariant
from ribbonopt.simulate import engine
from ribbonopt.simulate.case import Simulator
from ribbonopt.simulate.engine import CompiledLoop, run_python
from ribbonopt.simulate.loads import LoadCase
from ribbonopt.simulate.uncertainty import VertexRuns, simulated_variants

DESIGN = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)


@pytest.fixture(scope="module")
def sim(default_problem):
    return Simulator(default_problem, Controller.single_loop(DESIGN, default_problem, source="test"))


def test_one_compiled_plant_runs_two_bridges_as_the_python_reference(sim, default_problem):
    """The model and a soft, heavy vertex (prestress -15 %, bearings x0.6, deck mass x1.1)
    on the model's compiled loop, each equal to the reference path on its own plant; the
    two bridges' responses differ by 5 % of the peak and more, so each bridge's numbers
    really reach the compiled plant."""
    b = default_problem.bridge
    soft = sim.at_variant(PlantVariant(prestress_N=0.85 * b.prestress_N,
                                       bearing_stiffness_N_per_m=0.6 * b.bearing_stiffness_N_per_m, mass_scale=1.1))
    assert soft.plant.lifted.key == sim.plant.lifted.key
    assert not np.allclose(soft.plant.lifted.constants, sim.plant.lifted.constants)
    loop = CompiledLoop(sim.plant, sim.packages["controlled"])  # the model's loop runs both
    case = LoadCase("walk", 0.6, pacing_hz=1.33)  # the same footfall on both bridges
    series = []
    for s in (sim, soft):
        load = s.load(case)
        x0 = s.initial_state(case, load)
        noise = np.zeros((load.force.shape[0], s.plant.n_sensors))
        c = loop.run(x0, load, noise, plant=s.plant)
        py = run_python(s.plant, ControllerTwin(s.configs["controlled"], default_problem.muscle), x0, load, noise)
        # bit for bit (docs/simulate.md): the lifted plant does the bridge's own arithmetic,
        # the constants read at run time (-ffp-contract=off, no reassociation)
        np.testing.assert_array_equal(c.y, py.y)
        np.testing.assert_array_equal(c.spool, py.spool)
        np.testing.assert_array_equal(c.status, py.status)
        assert np.max(np.abs(c.y[:, -1])) > 0.01  # the walker moves the deck
        series.append((c.y[:, -1], np.max(np.abs(c.y[:, -1]))))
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
    assert len({v.plant.lifted.constants.tobytes() for v in vertices._at.values()}) == 4  # four bridges ran
    assert len({sim.plant_for(sim.load(c)).lifted.constants.tobytes() for c in cases}) == 2  # two damping matrices
    plants = [k for k in asked if k[0] == "libplant"]
    assert len(set(plants)) == 1 and len(plants) == 2  # one source, asked by the two loops
    assert built.count("libplant") <= 1
    assert len({k for k in asked if k[0] == "libsimloop"}) == 2  # uncontrolled and controlled


def test_lifted_constants_keep_each_bridges_own_folding():
    """CasADi folds c1*(c2*x) into (c1*c2)*x and shares a node between equal integer
    constants, so the arithmetic depends on the numbers; the lifted function of one set
    of numbers, handed another set's constants, is that set's folded function bit for
    bit, and both lift to the same key whether or not their constants coincide. Numbers
    that fold to another graph ((3*x)/3 becomes x) lift to another key: a library of
    their own, never the wrong one."""
    import casadi as ca

    from ribbonopt.simulate.lift import lift_constants

    x = ca.SX.sym("x", 2)

    def built(a: float, b: float) -> ca.Function:
        # a and b as a bridge's numbers enter a plant: folded while the graph is built
        y = a * (b * x[0]) + 3.0 * x[1] / b - a * x[1] + ca.sin(a * x[0]) * b
        return ca.Function("f", [x], [y, x[0] * a], ["x"], ["y", "z"])

    one, other = built(0.1, 0.7), built(3.0, 5.0)  # the second: integers, 3 shared with the 3.0
    lo, lt = lift_constants([one]), lift_constants([other])
    assert lo.key == lt.key
    rng = np.random.default_rng(7)
    for xv in rng.standard_normal((20, 2)) * 3:
        want = [np.asarray(v) for v in other(xv)]
        got = [np.asarray(v) for v in lo.functions[0](xv, lt.constants)]
        assert all(np.array_equal(g, w) for g, w in zip(got, want))
    assert lift_constants([built(3.0, 3.0)]).key != lo.key
