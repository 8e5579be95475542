"""The multivariable tuner's filter structures per channel and its declared loop box:
exact gradients against differences, a corner of the box on the channel bank against
LAPACK on the nominal plant closed by the shifted controller, one channel against the
single loop of the same structure, the runtime numbers against the design, and the
refusals of what the joint tuner does not take."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from test_multimode_evaluate import central_difference_zeta, setup_b_plants

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.codegen.config import IDENTITY_SECTION, runtime_config
from ribbonopt.codegen.runtime_loop import runtime_controller_ss
from ribbonopt.control.controller import Controller, TunedController
from ribbonopt.control.loop.directions import LoopDirections
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.multimode.bank import channel_bank
from ribbonopt.control.multimode.design import MultiDesignSet
from ribbonopt.control.multimode.evaluate import evaluate_multi, multi_gradient
from ribbonopt.control.multimode.full_check import full_check
from ribbonopt.control.multimode.nlp import channel_bounds
from ribbonopt.control.multimode.structure import Channel, MultiModeController
from ribbonopt.control.plant.bank import at_corners, build_plants
from ribbonopt.control.tuner.structures import structure_base
from ribbonopt.errors import ProblemError
from ribbonopt.problem.loader import parse_problem

ROOT = Path(__file__).resolve().parents[1]
LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.002)
TS = 1e-3
#: a structure per channel: a tuned-damping low-pass with a notch at mode 5, a Butterworth,
#: a first-order low-pass with a band-pass at its own mode (every kind with a further value)
STRUCTURES = ("second_order+notch@5", "butterworth2", "first_order+bandpass@3")
#: the box's corners used below: 10 samples less, 10 more, gain ×0.8 and ×1.2
CORNERS = ((-10, 1.2), (10, 0.8), (10, 1.2), (0, 0.8))


def _problem(tuning: dict, name="tub_setup_b.toml"):
    raw = tomllib.loads((ROOT / "problems" / name).read_text())
    raw["tuning"] = tuning
    return parse_problem(raw, file="t.toml", default_name="t")


@pytest.fixture(scope="module")
def setup_b():
    return setup_b_plants(_problem({"target_modes": [1, 2, 3]}))


def _controller(ch, freqs, structures=STRUCTURES, gains=(3000.0, 2000.0, 1000.0), delays=(0.0505, 0.0307, 0.0213),
                lp=(10.0, 12.0, 15.0), variants=("velocity", "acceleration", "velocity")):
    chans = []
    for m, g, d, f, v, r, text in zip(ch.modes, gains, delays, lp, variants, (1.34, 2.49, 3.86), structures):
        fields = structure_base(text, freqs).fields
        chans.append(Channel(m, g, d, f, v, 1.0, r, **fields))
    return MultiModeController(tuple(chans), ch.modal_filter, ch.force_distribution, 0.2, TS)


def _boxed(plants, rows=(0, 2, 3)):
    """Rows of ``plants`` at the corners of CORNERS, cycling."""
    cs = [CORNERS[i % len(CORNERS)] for i in range(len(rows))]
    return at_corners(plants, list(rows), cs)


def test_a_structured_channel_s_gradient_equals_central_differences(setup_b):
    """Every column, the filter values' too (a damping, a notch's frequency, width and
    depth, a band-pass's centre and damping), on plants at corners of the loop box."""
    *_, model, ch, plants = setup_b
    ctrl = _controller(ch, model.modes.frequencies_hz)
    pl = _boxed(plants)
    bank = channel_bank(pl.sampled, ctrl.W, ctrl.B, pl.corner_of)
    ev = evaluate_multi(bank, ctrl)
    assert ev.converged.all()
    _, dzeta = multi_gradient(bank, ctrl, ev)
    x = ctrl.vector()
    assert dzeta.shape[-1] == len(x) == sum(ctrl.sizes) == (3 + 1 + 3) + 3 + (3 + 2)
    for k in range(len(x)):
        h = 1.0 if x[k] > 100 else 1e-6 if x[k] < 0.1 else 1e-5 * max(1.0, abs(x[k]))
        fd = central_difference_zeta(bank, ctrl, ev.z, k, h)
        # central differences: O(h²) truncation and 1e-16/h round-off
        np.testing.assert_allclose(dzeta[..., k], fd, rtol=1e-4, atol=1e-5 * np.abs(fd).max() + 1e-12)


def test_the_force_demand_s_gradient_equals_central_differences(setup_b):
    *_, model, ch, plants = setup_b
    ctrl = _controller(ch, model.modes.frequencies_hz)
    P = MultiDesignSet(channel_bank(plants.sampled, ctrl.W, ctrl.B), (0, 1, 2), np.ones(3), np.full(7, -np.inf),
                       2 * np.pi * plants.open_loop_hz, np.full(3, 900.0), ctrl.B, 1.0, [])
    F, dF = P.channel_forces(ctrl)
    x = ctrl.vector()
    for k in range(len(x)):
        h = 1e-6 * max(1.0, abs(x[k]))
        up, dn = x.copy(), x.copy()
        up[k] += h
        dn[k] -= h
        fd = (P.channel_forces(ctrl.with_vector(up))[0] - P.channel_forces(ctrl.with_vector(dn))[0]) / (2 * h)
        np.testing.assert_allclose(dF[..., k], fd, rtol=1e-6, atol=1e-8 * np.abs(F).max())


def test_a_corner_on_the_channel_bank_is_the_shifted_controller_on_the_nominal_plant(setup_b):
    """Two routes to one loop: the continuation on M γ z^−k against LAPACK on the nominal
    plant closed by every channel k samples later and γ times stronger, its Lagrange
    lines as they run."""
    *_, model, ch, plants = setup_b
    ctrl = _controller(ch, model.modes.frequencies_hz, delays=(0.0605, 0.0407, 0.0313))
    pl = _boxed(plants, rows=(0, 1, 2, 3))
    ev = evaluate_multi(channel_bank(pl.sampled, ctrl.W, ctrl.B, pl.corner_of), ctrl)
    fc = full_check(pl.sampled, ctrl, ev, corners=pl.corner_of)
    assert fc.largest_pole_distance < 1e-8 and fc.zeta_difference < 1e-7
    # and the corner moves the poles: the nominal loop's are not the corner's
    nominal = evaluate_multi(channel_bank(pl.sampled, ctrl.W, ctrl.B), ctrl)
    assert np.abs(nominal.zeta[:, :3] - ev.zeta[:, :3]).max() > 1e-3


@pytest.mark.parametrize("text", ["butterworth3+notch@5", "second_order"])
def test_one_channel_with_a_structure_is_the_single_loop_of_that_structure(setup_b, text):
    """With the other gains at zero, channel j is the single modal loop (b_j, w_j) with
    the same structure: the single loop's continuation on its residue plant (its own
    filter code, control/loop/transfer.py) gives the same poles, at a corner of the box too."""
    pr, chain, model, ch, plants = setup_b
    for j in range(3):
        gains = [0.0, 0.0, 0.0]
        gains[j] = 2500.0
        ctrl = _controller(ch, model.modes.frequencies_hz, structures=(text,) * 3, gains=tuple(gains))
        d = LoopDirections("modal", ch.force_distribution[j], ch.modal_filter[j])
        siso = build_plants(pr, plants.scenarios, LOOP, TS, chain=chain, directions=d)
        siso = siso.join(at_corners(siso, [0, 1], [(10, 1.2), (-10, 0.8)]))
        multi = plants.join(at_corners(plants, [0, 1], [(10, 1.2), (-10, 0.8)]))
        ev = evaluate_multi(channel_bank(multi.sampled, ctrl.W, ctrl.B, multi.corner_of), ctrl)
        ref = evaluate(siso.bank, ctrl.channel_params(j))
        seen = siso.bank.coupled
        np.testing.assert_allclose(ev.z[seen], ref.z[seen], rtol=0, atol=1e-11)


def test_bounds_per_channel_follow_each_structure(setup_b):
    *_, model, ch, _ = setup_b
    f = model.modes.frequencies_hz
    ctrl = _controller(ch, f)
    fb = tuple(structure_base(t, f).filter_bounds for t in STRUCTURES)
    b = channel_bounds(((0.0, 1e4), (0.0, 0.4), (1.0, 6.0), fb), ctrl)
    assert [len(x) for x in b] == list(ctrl.sizes)
    # the notch's frequency within ±25 % of mode 5, the band-pass's of mode 3 (filters.py)
    assert b[0][4] == pytest.approx((0.75 * f[4], 1.25 * f[4]))
    assert b[2][3] == pytest.approx((0.75 * f[2], 1.25 * f[2]))
    with pytest.raises(ValueError, match="filter bounds"):
        channel_bounds(((0.0, 1e4), (0.0, 0.4), (1.0, 6.0), ((), (), ())), ctrl)


def test_the_runtime_numbers_of_structured_channels_are_the_designed_controller(setup_b):
    """Each channel its own biquads (padded with the identity section to one count):
    the runtime controller's frequency response equals the design's state space
    (control/multimode/structure.py, scipy's sections), sensors to pairs."""
    pr, _, model, ch, _ = setup_b
    ctrl = _controller(ch, model.modes.frequencies_hz)
    cfg = runtime_config(pr, Controller.of_modes(ctrl, "test"))
    assert cfg.n_sos == 2 and len(cfg.channel_sos) == 3
    assert cfg.sections(1)[-1] == IDENTITY_SECTION  # the Butterworth2 of channel 2 has one biquad
    assert cfg.sections(0) != cfg.sections(2)

    def response(ss, z):
        A, B, C, D = ss
        return C @ np.linalg.solve(z * np.eye(len(A)) - A, B) + D

    for f_hz in (1.3, 2.5, 3.9, 7.0, 10.0):
        z = np.exp(2j * np.pi * f_hz * TS)
        want = response(ctrl.state_space(), z)
        np.testing.assert_allclose(response(runtime_controller_ss(cfg), z), want, rtol=1e-8,
                                   atol=1e-10 * np.abs(want).max())


def test_the_tuning_file_s_channels_keep_their_structures(setup_b):
    *_, model, ch, _ = setup_b
    ctrl = _controller(ch, model.modes.frequencies_hz)
    js = {"loop": {"kind": "multimode"}, "controller": ctrl.to_json(), "problem_sha256": "0" * 64}
    back = TunedController.from_json(js, "t.json").multimode
    assert back == ctrl
    bad = ctrl.to_json()
    bad["channels"][2]["stages"][0]["kind"] = "comb"
    with pytest.raises(ProblemError, match=r"controller\.channels\[2\]\.stages\[0\]\.kind"):
        TunedController.from_json({**js, "controller": bad}, "t.json")


def test_the_loop_box_is_taken_and_what_is_not_is_refused_naming_its_key():
    sp = _problem({"target_modes": [1, 2, 3], "extra_loop_delay_ms": [-10, 10],
                   "actuator_gain_range": [0.8, 1.2], "structure": "butterworth2"}).tuning
    assert sp.loop_uncertain and sp.structure == ("butterworth2",)
    assert _problem({"target_modes": [1, 2], "structure": ["butterworth2", "first_order+notch@5"]}).tuning.multimode
    # one per channel may repeat (a candidate list of the single loop may not)
    assert _problem({"target_modes": [1, 2, 3], "structure": ["butterworth2", "butterworth2", "second_order"]}
                    ).tuning.structure == ("butterworth2", "butterworth2", "second_order")
    with pytest.raises(ProblemError, match="names a structure twice"):
        _problem({"structure": ["butterworth2", "butterworth2"]})
    with pytest.raises(ProblemError, match=r"\[tuning.structure\].*one structure for every channel or a list of 2"):
        _problem({"target_modes": [1, 2], "structure": "auto"})
    with pytest.raises(ProblemError, match=r"\[tuning.structure\].*a list of 3"):
        _problem({"target_modes": [1, 2, 3], "structure": ["butterworth2", "first_order"]})
    with pytest.raises(ProblemError, match=r"\[tuning.prestress_range_N\].*not yet the plant's uncertainty"):
        _problem({"target_modes": [1, 2], "prestress_range_N": [290000, 310000]})
    with pytest.raises(ProblemError, match=r"\[tuning.sample_jitter_ms\].*not yet the plant's uncertainty"):
        _problem({"target_modes": [1, 2], "sample_jitter_ms": 0.1})


def test_a_structure_naming_a_mode_the_model_lacks_is_a_problem_error():
    from ribbonopt.control.multimode.tuning import tune_multimode

    with pytest.raises(ProblemError, match=r"\[tuning.structure\].*the model has 7 modes"):
        tune_multimode(_problem({"target_modes": [1, 2], "structure": "butterworth2+notch@9"}), LOOP)


def test_the_joint_solve_keeps_a_fixed_value_and_its_bounds(setup_b):
    """A value the structure string fixes (``(depth=0.1)``) is no variable of the solve;
    the tuned ones stay in their bounds (a notch's frequency within ±25 % of mode 5)."""
    from ribbonopt.control.multimode.nlp import solve_joint

    *_, model, ch, plants = setup_b
    f = model.modes.frequencies_hz
    texts = ("butterworth2+notch@5(depth=0.1)",) * 3
    ctrl = _controller(ch, f, structures=texts, gains=(1500.0, 1000.0, 500.0), lp=(4.0, 5.0, 6.0))
    P = MultiDesignSet(channel_bank(plants.sampled, ctrl.W, ctrl.B), (0, 1, 2), np.ones(3),
                       np.where(np.arange(7) < 3, -np.inf, 0.0), 2 * np.pi * plants.open_loop_hz, np.full(3, 900.0),
                       ctrl.B, 1.0, [])
    fb = tuple(structure_base(t, f).filter_bounds for t in texts)
    sol = solve_joint(P, ctrl, ((0.0, 8000.0), (0.012, 0.3), (1.0, 6.0), fb), max_iter=4)
    assert sol.evaluations > 1
    for c, c0 in zip(sol.controller.channels, ctrl.channels):
        freq, width, depth = c.stages[0].values
        assert depth == 0.1 and 0.75 * f[4] - 1e-9 <= freq <= 1.25 * f[4] + 1e-9 and 0.02 <= width <= 1.0
        assert 1.0 <= c.lowpass_hz <= 6.0
    assert sol.controller.vector().tolist() != ctrl.vector().tolist()


def test_the_rounds_add_the_corners_that_break_the_design_and_no_row_twice(setup_b):
    """corner_violators: the nominal rows at the corners where the objective falls below
    the design set's, worst first, none already in the set; each one checked again on a
    bank built at that corner from its plant alone."""
    from ribbonopt.control.multimode.box import corner_violators, row_margins

    *_, model, ch, plants = setup_b
    ctrl = _controller(ch, model.modes.frequencies_hz, delays=(0.0605, 0.0407, 0.0313))
    box = list(CORNERS)
    have = plants.join(at_corners(plants, [0], [box[0]]))  # the empty deck at the first corner is in the set
    floors = np.full(7, -np.inf)
    P = MultiDesignSet(channel_bank(have.sampled, ctrl.W, ctrl.B, have.corner_of), (0, 1, 2), np.ones(3), floors,
                       2 * np.pi * have.open_loop_hz, np.full(3, 900.0), ctrl.B, 1.0, [])
    rows, corners = corner_violators(P, have, ctrl, box, 0.0, 0.0)
    assert rows and len(rows) == len(corners)
    assert (0, box[0]) not in list(zip(rows, corners))
    j_set = P.score(ctrl).objective
    m = []
    for r, c in zip(rows, corners):
        one = at_corners(have, [r], [c])
        ev = evaluate_multi(channel_bank(one.sampled, ctrl.W, ctrl.B, one.corner_of), ctrl)
        m.append(float(row_margins(P, ev, floors, j_set, 0.0, 0.0)[0]))
    assert max(m) < 0 and m == sorted(m)
