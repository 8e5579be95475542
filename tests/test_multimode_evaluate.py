"""The multivariable loop's poles: continuation on det(I − Λ M) against LAPACK on the
exact closed loop, its gradient against differences, and the single loop as a limit."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.loop.closed_loop import close_loop, damping_of, z_to_s
from ribbonopt.control.loop.directions import LoopDirections
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.loop.transfer import loop_at
from ribbonopt.control.multimode.bank import channel_bank
from ribbonopt.control.multimode.channels import modal_channels
from ribbonopt.control.multimode.evaluate import evaluate_multi, evaluate_multi_from, multi_gradient
from ribbonopt.control.multimode.structure import Channel, MultiModeController
from ribbonopt.model.analysis import analyse_model, build_chain
from ribbonopt.problem.loader import load_problem
from ribbonopt.problem.schema import PedestrianScenario

LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.002)
TS = 1e-3


@pytest.fixture(scope="module")
def setup_b():
    return setup_b_plants(load_problem("problems/tub_setup_b.toml"))


def setup_b_plants(pr):
    """(problem, chain, empty-deck model, modes 1–3's channels, sampled plants of the
    problem's scenarios and a six-person group on the left half)."""
    chain = build_chain(pr)
    model = analyse_model(pr, PedestrianScenario("empty"), chain=chain)
    ch = modal_channels(model, [1, 2, 3])
    scs = list(pr.scenarios) + [PedestrianScenario("group_left", (80.0,) * 6, (1.0, 1.6, 2.2, 2.8, 3.4, 4.0))]
    plants = build_plants(pr, scs, LOOP, TS, chain=chain)
    return pr, chain, model, ch, plants


def _controller(ch, gains=(3000.0, 2000.0, 1000.0), delays=(0.0505, 0.0307, 0.0213), lp=(10.0, 12.0, 15.0),
                variants=("velocity", "acceleration", "velocity"), signs=(1.0, 1.0, 1.0)):
    chans = tuple(Channel(m, g, d, f, v, s, r) for m, g, d, f, v, s, r in
                  zip(ch.modes, gains, delays, lp, variants, signs, (1.34, 2.49, 3.86)))
    return MultiModeController(chans, ch.modal_filter, ch.force_distribution, 0.2, TS)


def test_modal_filter_rows_separate_the_three_lowest_modes(setup_b):
    _, _, model, ch, _ = setup_b
    Phi = np.asarray(model.linear.sensor_rows) @ model.modes.shapes[:, :3]
    np.testing.assert_allclose(np.array(ch.modal_filter) @ Phi, np.eye(3), atol=1e-12)
    for j, b in enumerate(ch.force_distribution):
        gamma = np.asarray(model.modes.participation[j])
        assert max(abs(x) for x in b) == pytest.approx(1.0)
        np.testing.assert_allclose(np.asarray(b) * np.max(np.abs(gamma)), gamma, rtol=1e-12, atol=1e-15)


def test_too_many_target_modes_for_the_sensors_is_refused(setup_b):
    _, _, model, _, _ = setup_b
    with pytest.raises(ValueError, match="3 sensor"):
        modal_channels(model, [1, 4])


def test_zero_gain_leaves_the_open_loop_poles(setup_b):
    *_, ch, plants = setup_b
    ctrl = _controller(ch, gains=(0.0, 0.0, 0.0))
    bank = channel_bank(plants.sampled, ctrl.W, ctrl.B)
    ev = evaluate_multi(bank, ctrl)
    # the correctors' Newton steps at zero gain round at about 50 ulp of |z| = 1 (1.1e-14 was
    # seen, over the 1e-14 this asked); the smallest gain of any design moves a pole 1e-6 or more
    np.testing.assert_allclose(ev.z, bank.structural_z, rtol=0, atol=1e-12)


@pytest.mark.parametrize("variant", ["velocity", "acceleration"])
def test_continuation_poles_are_eigenvalues_of_the_exact_closed_loop(setup_b, variant):
    """LAPACK on the closed loop with the controller's Lagrange delay lines (an
    independent path: no root finding, the delay as it runs); the ideal fractional delay
    of the continuation differs from the line by < 1e-9 at the bridge's frequencies."""
    *_, ch, plants = setup_b
    ctrl = _controller(ch, variants=(variant,) * 3)
    bank = channel_bank(plants.sampled, ctrl.W, ctrl.B)
    ev = evaluate_multi(bank, ctrl)
    assert ev.converged.all()
    ss = ctrl.state_space()
    for i, sp in enumerate(plants.sampled):
        lam = np.linalg.eigvals(close_loop(sp, ss, np.eye(3)).A)
        d = np.abs(ev.z[i][:, None] - lam[None, :])
        j = d.argmin(axis=1)
        assert d.min(axis=1).max() < 1e-8
        assert len(set(j)) == len(j)  # one eigenvalue per structural mode
        np.testing.assert_allclose(damping_of(z_to_s(lam[j], TS)), ev.zeta[i], atol=1e-7)
    if variant == "velocity":  # velocity feedback with little delay damps every target mode
        assert (ev.zeta[:, :3] > plants.open_loop_zeta[:, :3] + 0.005).all()


def test_gradient_equals_central_differences(setup_b):
    *_, ch, plants = setup_b
    ctrl = _controller(ch)
    bank = channel_bank(plants.sampled, ctrl.W, ctrl.B)
    ev = evaluate_multi(bank, ctrl)
    _, dzeta = multi_gradient(bank, ctrl, ev)
    for k in range(9):
        fd = central_difference_zeta(bank, ctrl, ev.z, k, (1.0, 1e-5, 1e-4)[k % 3])
        # central differences: O(h²) truncation and 1e-16/h round-off
        np.testing.assert_allclose(dzeta[..., k], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max() + 1e-13)


def central_difference_zeta(bank, ctrl, z, k: int, h: float) -> np.ndarray:
    """dζ/dx_k by central differences, each side continued from the poles ``z``."""
    x = ctrl.vector()
    up, dn = x.copy(), x.copy()
    up[k] += h
    dn[k] -= h
    return (evaluate_multi_from(bank, ctrl.with_vector(up), z).zeta
            - evaluate_multi_from(bank, ctrl.with_vector(dn), z).zeta) / (2 * h)


def test_one_channel_alone_is_the_single_modal_loop(setup_b):
    """With the other gains at zero, channel j is the single loop (b_j, w_j): the
    single loop's continuation on its residue plant gives the same poles."""
    pr, chain, _, ch, plants = setup_b
    for j in range(3):
        gains = [0.0, 0.0, 0.0]
        gains[j] = 2500.0
        ctrl = _controller(ch, gains=tuple(gains))
        ev = evaluate_multi(channel_bank(plants.sampled, ctrl.W, ctrl.B), ctrl)
        d = LoopDirections("modal", ch.force_distribution[j], ch.modal_filter[j])
        siso = build_plants(pr, plants.scenarios, LOOP, TS, chain=chain, directions=d)
        ref = evaluate(siso.bank, ctrl.channel_params(j))
        seen = siso.bank.coupled
        np.testing.assert_allclose(ev.z[seen], ref.z[seen], rtol=0, atol=1e-11)
        # the single loop holds a mode below its coupling threshold (1e-6 of the strongest
        # residue) at the open-loop pole; the continuation follows it, and it barely moves
        np.testing.assert_allclose(ev.z[~seen], ref.z[~seen], rtol=0, atol=1e-7)


def test_warm_start_equals_continuation(setup_b):
    *_, ch, plants = setup_b
    ctrl = _controller(ch)
    bank = channel_bank(plants.sampled, ctrl.W, ctrl.B)
    ev = evaluate_multi(bank, ctrl)
    near = ctrl.with_vector(ctrl.vector() * 1.03)
    np.testing.assert_allclose(evaluate_multi_from(bank, near, ev.z).z, evaluate_multi(bank, near).z, atol=1e-12)


def test_a_mode_no_channel_sees_keeps_its_open_loop_damping(setup_b):
    """Mode 4 of the symmetric eight-plate chain has nodes at the quarter points and
    midspan, where set-up B's sensors and pairs are: the channels barely move it (the
    handrail tendons spread each pair's force over metres, so not exactly nothing). A
    group on one half breaks the symmetry, and the channels reach mode 4 there."""
    *_, ch, plants = setup_b
    ctrl = _controller(ch)
    ev = evaluate_multi(channel_bank(plants.sampled, ctrl.W, ctrl.B), ctrl)
    sym = [i for i, s in enumerate(plants.scenarios) if s.name != "group_left"]
    assert np.abs(ev.zeta[sym, 3] - plants.open_loop_zeta[sym, 3]).max() < 1e-5
    assert abs(ev.zeta[-1, 3] - plants.open_loop_zeta[-1, 3]) > 1e-4


def test_state_space_is_the_channels_transfer_matrix(setup_b):
    *_, ch, _ = setup_b
    ctrl = _controller(ch)
    A, B, C, D = ctrl.state_space()
    for f in (1.3, 2.5, 3.9):
        z = np.exp(2j * np.pi * f * TS)
        G = C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D
        lam = [-c.sign * c.gain_Ns_per_m * loop_at(ctrl.channel_params(j), np.array([z]))[0][0]
               for j, c in enumerate(ctrl.channels)]
        np.testing.assert_allclose(G, ctrl.B @ np.diag(lam) @ ctrl.W, rtol=1e-8)


def test_channel_terms_are_the_single_loops_filters(setup_b):
    """All channels at once (vectorised) against loop_at channel by channel."""
    *_, ch, _ = setup_b
    from ribbonopt.control.multimode.evaluate import _channel_terms

    ctrl = _controller(ch)
    z = np.exp((-0.3 + 2j * np.pi * np.array([[1.3, 2.5], [3.9, 0.4]])) * TS)
    K, dK = _channel_terms(ctrl, z)
    for j in range(3):
        k, dk = loop_at(ctrl.channel_params(j), z)
        np.testing.assert_allclose(K[..., j], k, rtol=1e-13)
        np.testing.assert_allclose(dK[..., j], dk, rtol=1e-12)


def test_adjugate_is_det_times_inverse_and_finite_where_singular():
    from ribbonopt.control.multimode.evaluate import _adjugate

    rng = np.random.default_rng(5)
    for c in (1, 2, 3, 4):
        R = rng.standard_normal((6, c, c)) + 1j * rng.standard_normal((6, c, c))
        np.testing.assert_allclose(_adjugate(R), np.linalg.det(R)[:, None, None] * np.linalg.inv(R), atol=1e-12)
    S = np.array([[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 5.0]]])  # rank 2
    adj = _adjugate(S)
    assert np.all(np.isfinite(adj)) and np.abs(S @ adj).max() < 1e-12 and np.abs(adj).max() > 1


def test_continuous_loop_with_exact_delays_agrees_with_the_sampled_design(setup_b):
    """As Ts → 0 the sampled loop tends to the continuous one with the exact delays. The
    sample-and-hold adds half a sample of lag, a phase of ω Ts / 2 at the mode, so the
    target modes' damping agrees within ζ ω Ts (0.2 pp at 3.9 Hz and 1 kHz)."""
    from ribbonopt.control.multimode.continuous import continuous_check_multi

    *_, ch, plants = setup_b
    ctrl = _controller(ch)
    ev = evaluate_multi(channel_bank(plants.sampled[:1], ctrl.W, ctrl.B), ctrl)
    s = np.log(ev.z[0, :3]) / TS
    out = continuous_check_multi(plants.sampled[0].cont, ctrl, s)
    for m in out["modes"]:
        w = 2 * np.pi * m["frequency_hz"]
        assert abs(m["zeta_continuous"] - m["zeta_discrete"]) < m["zeta_discrete"] * w * TS, m
        assert m["distance_rad_s"] < 0.05 * abs(s).max()
    # this controller destabilises a root that is no structural mode (3.4 ± 51 i rad/s):
    # the continuation does not follow it, LAPACK on the sampled loop finds it, and the
    # continuous loop has it too
    from ribbonopt.control.multimode.continuous import multi_dde, multi_dde_roots

    lam = np.linalg.eigvals(close_loop(plants.sampled[0], ctrl.state_space(), np.eye(3)).A)
    sd = z_to_s(lam[np.argmax(np.abs(lam))], TS)
    r = multi_dde_roots(*multi_dde(plants.sampled[0].cont, ctrl))
    sc = r[np.argmin(np.abs(r - sd))]
    assert sd.real > 0 and out["rightmost_real_part"] == pytest.approx(sc.real, rel=1e-9)
    assert abs(sc - sd) < abs(sd) * abs(sd) * TS  # within ω Ts of each other, relative
