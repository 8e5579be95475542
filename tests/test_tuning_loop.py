"""The exact closed loop: against an independent characteristic-equation solve,
continuous vs discrete, and mode tracking that a filter pole cannot fool."""

import numpy as np
import pytest
from scipy.optimize import fsolve

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.loop.closed_loop import track_modes
from ribbonopt.control.loop.continuous import dde_roots
from ribbonopt.control.checks.continuous import continuous_mode1
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.loop.structure import ControllerParams, lagrange_taps
from ribbonopt.problem.schema import PedestrianScenario

LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.002)


def _newton_root(m, c, k, g, tau, s0):
    f = lambda x: [np.real(ch(x[0] + 1j * x[1])), np.imag(ch(x[0] + 1j * x[1]))]  # noqa: E731
    ch = lambda s: m * s**2 + c * s + k + g * s * np.exp(-s * tau)  # noqa: E731
    x = fsolve(f, [s0.real, s0.imag], xtol=1e-12)
    return x[0] + 1j * x[1]


@pytest.mark.parametrize("g,tau", [(200.0, 0.01), (800.0, 0.05), (-300.0, 0.2)])
def test_single_mode_delay_equation_against_newton(g, tau):
    """m s² + c s + k + g s e^{-sτ} = 0: spectral DDE roots against Newton, to 1e-6."""
    m, c, k = 2000.0, 2 * 0.0022 * 2000 * 8.36, 2000 * 8.36**2
    A0 = np.array([[0, 1], [-k / m, -c / m]])
    A1 = np.array([[0, 0], [0, -g / m]])
    roots = dde_roots(A0, A1, tau, N=40)
    s0 = -0.0022 * 8.36 + 1j * 8.36
    s_dde = roots[np.argmin(np.abs(roots - s0))]
    s_newton = _newton_root(m, c, k, g, tau, s_dde)
    zeta = lambda s: -s.real / abs(s)  # noqa: E731
    assert abs(zeta(s_dde) - zeta(s_newton)) < 1e-6
    assert abs(s_dde - s_newton) < 1e-6 * abs(s_newton)


def test_lagrange_line_is_exact_at_nodes_and_continuous():
    for d in (3.0, 3.5, 4.0 - 1e-12):
        n0, w = lagrange_taps(d)
        assert w.sum() == pytest.approx(1.0)
        assert (n0 + np.arange(4)) @ w == pytest.approx(d)  # reproduces a ramp exactly
    n0, w = lagrange_taps(4.0)
    full = np.zeros(10)
    full[n0:n0 + 4] = w
    assert full[4] == pytest.approx(1.0) and np.allclose(np.delete(full, 4), 0)


@pytest.fixture(scope="module")
def nominal(default_problem):
    return build_plants(default_problem, [PedestrianScenario("empty")], LOOP, 1e-3)


DESIGN = ControllerParams((5500.0,), 0.16, 0.2, 1.8, variant="acceleration", signs=(-1,))


def test_continuation_equals_full_eigenvalues(nominal):
    """Root continuation (ideal fractional delay) against LAPACK on the exact loop."""
    sp = nominal.sampled[0]
    for p in (DESIGN, DESIGN.with_(delay_s=0.1634), DESIGN.with_(variant="velocity", lowpass_hz=4.0, delay_s=0.01)):
        ev = evaluate(nominal.bank, p)
        md = track_modes(sp, p)
        np.testing.assert_allclose(ev.zeta[0], md.zeta, atol=2e-8)
        assert md.mac.min() > 0.9


def test_discrete_approaches_continuous_as_Ts_shrinks(default_problem):
    # the continuous loop is one loop whatever the sampling: its DDE's ζ₁ (the 4 s of this
    # test) is solved once, on the plant the sampled ones are all made from
    pls = {Ts: build_plants(default_problem, [PedestrianScenario("empty")], LOOP, Ts) for Ts in (2e-3, 1e-3, 5e-4)}
    cont = pls[1e-3].sampled[0].cont
    z_c = continuous_mode1(cont, DESIGN)["zeta1_continuous"]
    errs = []
    for Ts, pl in pls.items():
        c = pl.sampled[0].cont
        assert c.delay_s == cont.delay_s and all(np.array_equal(getattr(c, k), getattr(cont, k)) for k in "ABCD")
        errs.append(abs(evaluate(pl.bank, DESIGN.with_(sample_time_s=Ts)).zeta[0, 0] - z_c))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.3 * errs[0]  # about first order in Ts
    assert errs[1] < 2e-3  # at the default 1 kHz within 0.2 percentage points


def test_filter_pole_near_mode1_does_not_fool_tracking(nominal):
    """A low-pass corner just above mode 1 puts a real filter pole at |s| ≈ ω₁: matching
    by nearest frequency takes it for mode 1; tracking by eigenvector does not."""
    sp = nominal.sampled[0]
    w1 = abs(sp.cont.open_loop_poles[0])
    p = ControllerParams((6000.0,), 0.0, 0.2, 1.1 * w1 / (2 * np.pi), variant="acceleration", signs=(1,))
    md = track_modes(sp, p)
    ev = evaluate(nominal.bank, p)
    assert abs(md.s[0] - np.log(ev.z[0, 0]) / 1e-3) < 1e-6 * w1  # the two trackers agree
    assert abs(md.s[0].imag) > 0.9 * w1  # and what they follow is still an oscillating mode
    cand = md.all_s[md.all_s.imag >= 0]
    nearest = cand[np.argmin(np.abs(np.abs(cand) - w1))]
    assert abs(nearest - md.s[0]) > 0.5 * w1  # nearest frequency picks another pole …
    assert abs(nearest.imag) < 1e-6 * w1  # … the filter's real one


def test_warm_start_along_parameter_path_equals_continuation(default_problem, monkeypatch):
    """When IPOPT's trial point is too far for one Newton jump, the poles follow the
    line in (g, τ, f_lp) in checked steps, and land on the continuation's poles."""
    import ribbonopt.control.loop.evaluate as E
    from ribbonopt.control.plant.scenarios import ScenarioSpace, random_scenarios

    space = ScenarioSpace(default_problem.bridge.length_m, 15, (70.0, 80.0))
    pl = build_plants(default_problem, [PedestrianScenario("empty")] + random_scenarios(space, 4, 5), LOOP, 1e-3)
    z_from = evaluate(pl.bank, DESIGN).z
    for far in (DESIGN.with_(gains_Ns_per_m=(8000.0,)), DESIGN.with_(gains_Ns_per_m=(2000.0,), delay_s=0.2, lowpass_hz=3.0)):
        assert E._newton_jump(pl.bank, far, z_from, 8) is None  # one jump is refused …
        full = evaluate(pl.bank, far)
        with monkeypatch.context() as m:  # … and the path, not a restart from g = 0, gets there
            m.setattr(E, "evaluate", lambda *a, **k: pytest.fail("fell back to the continuation from g = 0"))
            warm = E.evaluate_from(pl.bank, far, z_from, params_prev=DESIGN)
        np.testing.assert_allclose(warm.z, full.z, rtol=0, atol=1e-12)


def test_antinode_crowd_lowers_its_mode_below_random_crowds(default_problem):
    """The adversary's antinode crowds: for modes 2–7, the heaviest full crowd at a mode's
    antinodes lowers that mode's frequency below 100 random full crowds (seeded)."""
    from ribbonopt.control.plant.scenarios import ScenarioSpace
    from ribbonopt.control.tuner.adversary import antinode_crowds
    from ribbonopt.model.analysis import analyse_model, build_chain

    chain = build_chain(default_problem)
    space = ScenarioSpace(default_problem.bridge.length_m, 15, (70.0, 80.0))
    crowds = antinode_crowds(default_problem, chain, space)
    assert all(len(c.masses_kg) == 15 and set(c.masses_kg) == {80.0} for c in crowds)
    f_anti = np.array([analyse_model(default_problem, c, chain=chain).modes.frequencies_hz for c in crowds])
    rng = np.random.default_rng(0)
    f_rand = np.array([analyse_model(default_problem, PedestrianScenario("r", (80.0,) * 15,
                                                                          tuple(np.sort(rng.uniform(0.05, 12.95, 15)))),
                                     chain=chain).modes.frequencies_hz for _ in range(100)])
    for j in range(1, min(7, len(crowds))):
        assert f_anti[j, j] < f_rand[:, j].min(), f"mode {j + 1}"


def test_the_closing_scans_lapack_fallback_is_the_continuations_mode_1(nominal):
    """Where the mode-1 continuation gives up, the closing scan takes ζ₁ from the loop's
    eigenvalues (LAPACK) nearest the tracked pole; on a loop where the continuation did
    converge, that route gives the continuation's ζ₁ (two independent computations of one
    pole), and an unstable loop is −inf (a violation, never a number)."""
    from ribbonopt.control.checks.final import lapack_mode1_zeta

    sp = nominal.sampled[0]
    for p in (DESIGN, DESIGN.with_(delay_s=0.1634)):
        ev = evaluate(nominal.bank, p)
        assert ev.converged[0, 0]
        assert lapack_mode1_zeta([sp], p)[0] == pytest.approx(ev.zeta[0, 0], abs=2e-8)
    unstable = DESIGN.with_(gains_Ns_per_m=(40 * DESIGN.gains_Ns_per_m[0],), signs=(1,))
    assert lapack_mode1_zeta([sp], unstable)[0] == -np.inf


def test_a_start_on_a_plant_pole_bit_for_bit_is_not_a_lost_pole(nominal):
    """e^{sTs} of an open-loop mode can equal LAPACK's eigenvalue of A_d bit for bit (set-up
    B's identified bridge at one vertex, mode 5); P is infinite there. The continuation
    starts just off it and finds the same closed-loop poles as from the rounding-off start:
    every pole converged, ζ equal to 1e-9."""
    import dataclasses

    from ribbonopt.control.loop.evaluate import start_poles

    b = nominal.bank
    j = np.argmin(np.abs(b.poles[0][None, :] - b.structural_z[0][:, None]), axis=1)
    exact = dataclasses.replace(b, structural_z=b.poles[:, j].copy())
    assert np.all(start_poles(exact) != exact.structural_z) and np.all(start_poles(b) == b.structural_z)
    for p in (DESIGN, DESIGN.with_(variant="velocity", lowpass_hz=4.0, delay_s=0.01)):
        ev, ref = evaluate(exact, p), evaluate(b, p)
        assert ev.converged.all() and ref.converged.all()
        np.testing.assert_allclose(ev.zeta, ref.zeta, atol=1e-9)
