"""Set-up B: a modal filter over three sensors and a force distribution over three pairs."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.codegen.config import runtime_config
from ribbonopt.control.controller import Controller
from ribbonopt.control.loop.directions import modal_loop, reduce_sampled
from ribbonopt.control.plant.sampled import continuous_plant, sample_plant
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.loader import load_problem
from ribbonopt.problem.schema import PedestrianScenario

LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.002)


@pytest.fixture(scope="module")
def setup_b():
    pr = load_problem("problems/tub_setup_b.toml")
    return pr, analyse_model(pr, PedestrianScenario("empty"))


def test_modal_filter_extracts_mode_1_and_nulls_the_next(setup_b):
    pr, res = setup_b
    d = modal_loop(res)
    rows = np.asarray(res.linear.sensor_rows)
    resp = np.asarray(d.output_weights) @ rows @ res.modes.shapes[:, :3]
    np.testing.assert_allclose(resp, [1.0, 0.0, 0.0], atol=1e-12)
    b = np.asarray(d.input_weights)
    assert np.max(np.abs(b)) == pytest.approx(1.0)
    np.testing.assert_allclose(b * np.max(np.abs(res.modes.participation[0])), res.modes.participation[0], rtol=1e-12)


def test_reduced_plant_is_the_weighted_mimo_plant(setup_b):
    pr, res = setup_b
    d = modal_loop(res)
    sp = sample_plant(continuous_plant(res, LOOP), 1e-3)
    red = reduce_sampled(sp, d)
    for z in (np.exp(1j * 2 * np.pi * 1.3e-3), np.exp(1j * 2 * np.pi * 4.1e-3) * 0.999):
        def tf(p):
            X = np.linalg.solve(z * np.eye(p.Ad.shape[0]) - p.Ad, p.G0 + p.G1 / z)
            return (p.C @ X + p.D) * z ** (-p.m)
        full = np.asarray(d.output_weights) @ tf(sp) @ np.asarray(d.input_weights)
        np.testing.assert_allclose(tf(red)[0, 0], full, rtol=1e-10)


def test_runtime_gain_matrix_is_sigma_g_b_w(setup_b):
    pr, res = setup_b
    d = modal_loop(res)
    p = ControllerParams((4000.0,), 0.25, 0.2, 1.0, "velocity", 1.33, (-1.0,), 1e-3)
    cfg = runtime_config(pr, Controller.modal(p, d.input_weights, d.output_weights, "test"))
    K = np.asarray(cfg.gain_Ns_per_m)
    np.testing.assert_allclose(K, -4000.0 * np.outer(d.input_weights, d.output_weights), rtol=1e-15)
    assert K.shape == (3, 3)


def test_nearly_uncoupled_mode_does_not_break_the_continuation(setup_b):
    """With one walker at 9.78 m the modal filter leaves mode 4 a residue 1e-9 of the
    strongest. Tracked, its root sat within round-off of the plant pole and the
    continuation reported a good design as not converged; it keeps its open-loop pole."""
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.control.loop.evaluate import evaluate
    from ribbonopt.control.loop.transfer import COUPLING_THRESHOLD

    pr, res = setup_b
    d = modal_loop(res)
    scs = [PedestrianScenario("empty"), PedestrianScenario("walker", (70.0,), (9.78,))]
    pl = build_plants(pr, scs, LOOP, 1e-3, directions=d)
    design = ControllerParams((4350.0,), 0.296, pr.tuning.highpass_hz, 1.03, variant="velocity", signs=(-1,))
    ev = evaluate(pl.bank, design)
    assert ev.converged.all()
    assert not pl.bank.coupled[1, 3] and pl.bank.coupled[1, 0]
    np.testing.assert_allclose(ev.z[1, 3], pl.bank.structural_z[1, 3])  # the open-loop pole
    sp = pl.sampled[1]
    from ribbonopt.control.loop.transfer import residue_plant
    rp = residue_plant(sp, 0, 0)
    res_all = np.abs(rp.r0 + rp.r1 / rp.poles)
    i4 = int(np.argmin(np.abs(rp.poles - rp.structural_z[3])))
    assert res_all[i4] < COUPLING_THRESHOLD * res_all.max()
