"""The continuation's pieces by value (mutation testing of control/loop/evaluate.py found them
unheld, issue 17): the plant's derivative, which Newton and the NLP's pole gradients use,
against finite differences and the plant's closed form at every transport delay; and
the warm-started evaluation against a fresh one in every field it returns."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from test_plant_uncertainty import DESIGN, SCENARIOS, _plants

from ribbonopt.control.loop.evaluate import evaluate, evaluate_from


@pytest.fixture(scope="module")
def bank(default_problem):
    return _plants(default_problem).bank


def _closed_form(bank, z, m):
    """P(z) = z^{-m} Σ (r0 + r1/z)/(z − p), the residue plant written out."""
    zz = z[..., None]  # (S, modes, 1) against the poles (S, 1, n_poles)
    r0, r1, p = (x[:, None, :] for x in (bank.r0, bank.r1, bank.poles))
    return (((r0 + r1 / zz) / (zz - p)).sum(-1)) * z ** (-m)


@pytest.mark.parametrize("m", [0, 1, 2, 5])
def test_the_plant_and_its_derivative_at_every_transport_delay(bank, m):
    b = dataclasses.replace(bank, m=m)
    rng = np.random.default_rng(3)
    # points 2–4 % off the unit circle at the structural poles' angles, where the tuner
    # works (closer, the lightly damped poles make finite differences unreliable)
    r = np.where(rng.random(b.structural_z.shape) < 0.5, 0.97, 1.02) + 0.01 * rng.random(b.structural_z.shape)
    z = np.exp(1j * np.angle(b.structural_z)) * r
    P, dP = b.value_and_derivative(z)
    np.testing.assert_allclose(P, _closed_form(b, z, m), rtol=1e-10)
    # fourth-order central differences: near a lightly damped pole the plant curves hard
    h = 1e-5 * np.abs(z)
    f = lambda k: _closed_form(b, z + k * h, m)
    fd = (-f(2) + 8 * f(1) - 8 * f(-1) + f(-2)) / (12 * h)
    np.testing.assert_allclose(dP, fd, rtol=1e-6)


def test_a_warm_start_gives_what_a_fresh_evaluation_gives(bank):
    prev = evaluate(bank, DESIGN)
    near = DESIGN.with_(gains_Ns_per_m=(1.05 * DESIGN.gains_Ns_per_m[0],), delay_s=DESIGN.delay_s + 0.002)
    fresh = evaluate(bank, near)
    warm = evaluate_from(bank, near, prev.z, params_prev=DESIGN)
    assert fresh.converged.all() and warm.converged.all()
    np.testing.assert_allclose(warm.z, fresh.z, rtol=0, atol=1e-10)
    np.testing.assert_allclose(warm.zeta, fresh.zeta, rtol=0, atol=1e-9)
    np.testing.assert_allclose(warm.frequency_hz, fresh.frequency_hz, rtol=1e-9)
    # and the frequencies are the structure's: mode 1 of the empty deck near 1.33 Hz
    assert 1.0 < warm.frequency_hz[0, 0] < 1.6
    assert len(SCENARIOS) == warm.z.shape[0]


def test_a_batch_of_designs_is_each_design_evaluated_alone(bank):
    """The start scan and the grid benchmark evaluate many (gain, delay, low-pass) at once;
    each row must be that design's own poles."""
    from ribbonopt.control.loop.evaluate import evaluate_batch

    gains, delays, lowpass = [4000.0, 5737.0, 7000.0], [0.150, 0.1595, 0.170], [1.2, 1.6, 2.4]
    batch = evaluate_batch(bank, DESIGN, gains, delays, lowpass)
    for i, (g, d, f) in enumerate(zip(gains, delays, lowpass)):
        alone = evaluate(bank, DESIGN.with_(gains_Ns_per_m=(g,), delay_s=d, lowpass_hz=f))
        assert batch.converged[i].all() and alone.converged.all()
        np.testing.assert_allclose(batch.z[i], alone.z, rtol=0, atol=1e-10)
    # the three designs differ: the batch did not evaluate one of them three times
    assert np.ptp(batch.zeta[:, 0, 0]) > 1e-3


def test_rows_with_different_transport_delays_keep_them_when_stacked_and_subset(default_problem):
    """Plants whose loop delays fall in different samples (a timing variant across a
    sample boundary) share one bank through its per-row extra delay: each row must give
    the poles of its plant built alone, and so must any subset of rows."""
    from conftest import force_loop
    from ribbonopt.control.plant.variants import PlantVariant

    loop = force_loop(default_problem)
    Ts = 1e-3
    # offsets that put the loop's delay on either side of a sample boundary
    k = int(loop.delay_s // Ts)
    offsets = [(k + 0.3) * Ts - loop.delay_s, (k + 1.3) * Ts - loop.delay_s]
    variants = [PlantVariant(loop_delay_offset_s=o) for o in offsets]
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.control.loop.directions import loop_directions as _directions
    from ribbonopt.model.analysis import build_chain

    ch = build_chain(default_problem)
    dirs = _directions(default_problem, ch, 0, 0)
    sc = SCENARIOS[0]
    mixed = build_plants(default_problem, [sc, sc], loop, Ts, chain=ch, directions=dirs, variants=variants)
    assert mixed.bank.extra_delay is not None and set(mixed.bank.delay_shift) == {0, 1}
    z_mixed = evaluate(mixed.bank, DESIGN).zeta
    for i, v in enumerate(variants):
        alone = build_plants(default_problem, [sc], loop, Ts, chain=ch, directions=dirs, variants=[v])
        z_alone = evaluate(alone.bank, DESIGN).zeta[0]
        np.testing.assert_allclose(z_mixed[i], z_alone, rtol=0, atol=1e-9)
        np.testing.assert_allclose(evaluate(mixed.bank.subset([i]), DESIGN).zeta[0], z_alone, rtol=0, atol=1e-9)
    assert abs(z_mixed[0, 0] - z_mixed[1, 0]) > 1e-5  # a sample more of delay is another loop (9e-5 here)


#: Designs on set-up B whose continuation, without the step control (no step taken again
#: after a suspect corrector), converges on another root: found by a seeded search of 800
#: designs over the tuning bounds, (variant, sign, gain N s/m, delay s, low-pass Hz).
JUMPING_DESIGNS_B = [
    ("velocity", -1.0, 11847.59, 0.309558, 1.140067),
    ("velocity", 1.0, 12582.44, 0.384989, 27.66945),
    ("acceleration", -1.0, 6746.089, 0.0225372, 22.48618),
    ("acceleration", -1.0, 11314.33, 0.224684, 4.182519),
    ("acceleration", -1.0, 12993.85, 0.120599, 29.36838),
    # … and two on which only the bend test (a corrector far off a short tangent step)
    # sees it: each of the other safeguards alone let no design of the 800 jump
    ("acceleration", 1.0, 14132.16, 0.164868, 18.22336),
    ("acceleration", 1.0, 10331.6, 0.286376, 27.34177),
]


@pytest.fixture(scope="module")
def bank_b():
    from conftest import force_loop
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.control.plant.scenarios import ScenarioSpace, design_scenarios
    from ribbonopt.control.loop.directions import loop_directions as _directions
    from ribbonopt.model.analysis import build_chain
    from ribbonopt.problem.loader import load_problem

    from conftest import DEFAULT_PROBLEM

    p = load_problem(DEFAULT_PROBLEM.parent / "tub_setup_b.toml")
    ch = build_chain(p)
    space = ScenarioSpace(p.bridge.length_m, p.tuning.max_pedestrians, p.tuning.pedestrian_mass_range_kg)
    return p.tuning, build_plants(p, design_scenarios(space, n_random=4, seed=3), force_loop(p),
                                  p.tuning.sample_time_s, chain=ch, directions=_directions(p, ch, 0, 0)).bank


@pytest.mark.parametrize("variant, sign, gain, delay, lowpass", JUMPING_DESIGNS_B)
def test_the_step_control_keeps_each_pole_on_its_own_root(bank_b, variant, sign, gain, delay, lowpass):
    """Set-up B's close modes: six steps without the step control end on another root (a
    converged one: the residual test cannot tell), the tuner's continuation does not. The
    reference is the same path in 240 steps without step control, where no step comes
    near another root (it agrees with 120 steps to 1e-12)."""
    from ribbonopt.control.loop.evaluate import evaluate_batch
    from ribbonopt.control.loop.structure import ControllerParams

    spec, bank = bank_b
    base = ControllerParams((1.0,), 0.1, spec.highpass_hz, 2.0, variant=variant, signs=(sign,),
                            sample_time_s=spec.sample_time_s)
    args = (bank, base, [gain], [delay], [lowpass])
    fine = evaluate_batch(*args, steps=240, newton=8, refinements=0)
    assert fine.converged.all()
    np.testing.assert_allclose(evaluate_batch(*args, steps=120, newton=8, refinements=0).z, fine.z, rtol=0, atol=1e-12)
    bare = evaluate_batch(*args, refinements=0)
    assert np.abs(bare.z - fine.z).max() > 1e-3  # without the step control it does jump (or this tests nothing)
    tuned = evaluate_batch(*args)
    assert tuned.converged.all()
    np.testing.assert_allclose(tuned.z, fine.z, rtol=0, atol=1e-10)
