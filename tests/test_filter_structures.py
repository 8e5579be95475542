"""Filter structures beyond today's first-order low-pass (control/loop/filters.py): each
stage's response against its textbook property, the Tustin sections against H(s(z)),
the tuner's exact gradients in every filter value against finite differences, the
state space against the transfer function, and today's structure untouched."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as sig

from test_plant_uncertainty import DESIGN, _plants

from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.loop.filters import (AUTO_STRUCTURES, FILTER_KINDS, FilterStage, StructureError,
                                            parse_structure, stage_response)
from ribbonopt.control.loop.sensitivity import pole_gradient
from ribbonopt.control.loop.structure import (ControllerParams, controller_ss, filter_discrete, filter_sections,
                                              filter_tf)
from ribbonopt.control.loop.transfer import filter_at
from ribbonopt.control.tuner.structures import c_cost, structure_base

MODES_HZ = (1.33, 2.54, 3.85, 5.34, 6.98, 8.67, 10.09)  # the paper's eight-plate model


def _design(text: str, base: ControllerParams = DESIGN) -> ControllerParams:
    return structure_base(text, MODES_HZ).apply(base)


@pytest.fixture(scope="module")
def bank(default_problem):
    return _plants(default_problem).bank


@pytest.mark.parametrize("n", [2, 3, 4])
def test_a_butterworth_low_pass_is_maximally_flat_and_3_db_down_at_its_corner(n):
    f = 4.0
    w = 2 * np.pi * f * np.array([1e-3, 1.0, 10.0])
    H, _, _ = stage_response(f"butterworth{n}", (f,), 1j * w, grad=False)
    np.testing.assert_allclose(np.abs(H), 1 / np.sqrt(1 + (w / (2 * np.pi * f)) ** (2 * n)), rtol=1e-12)


def test_a_notch_has_its_depth_at_its_centre_and_unit_gain_far_from_it():
    H, _, _ = stage_response("notch", (7.0, 0.2, 0.1), 2j * np.pi * np.array([7.0, 0.01, 1000.0]), grad=False)
    np.testing.assert_allclose(np.abs(H), [0.1, 1.0, 1.0], rtol=1e-4)
    H, _, _ = stage_response("bandpass", (1.33, 0.7), 2j * np.pi * np.array([1.33]), grad=False)
    np.testing.assert_allclose(H, [1.0], rtol=1e-12)  # unit gain and no phase at its centre


@pytest.mark.parametrize("text", AUTO_STRUCTURES[1:])
def test_the_tustin_sections_are_the_filter_at_every_frequency(text):
    p = _design(text)
    z = np.exp(2j * np.pi * np.array([0.3, 1.33, 7.0, 10.0, 100.0]) * p.sample_time_s)
    H, dH = filter_at(p, z)
    prod = np.ones_like(z)
    for b, a in filter_sections(p):
        assert a[0] == 1.0 and len(a) <= 4
        prod = prod * sig.freqz(b, a, worN=np.angle(z))[1]
    np.testing.assert_allclose(prod, H, rtol=1e-9)
    num, den = filter_tf(p)  # and the continuous H(s) at s(z)
    s = 2 / p.sample_time_s * (z - 1) / (z + 1)
    np.testing.assert_allclose(np.polyval(num, s) / np.polyval(den, s), H, rtol=1e-8)
    h = 1e-7 * np.abs(z)
    np.testing.assert_allclose(dH, (filter_at(p, z + h)[0] - filter_at(p, z - h)[0]) / (2 * h), rtol=1e-5)


def test_the_state_space_is_the_filter_delay_and_gain():
    p = _design("butterworth3+notch@5+notch@7")
    A, B, C, D = controller_ss(p)
    z = np.exp(2j * np.pi * np.array([1.33, 6.98, 10.0]) * p.sample_time_s)
    K = np.array([(C @ np.linalg.solve(zk * np.eye(len(A)) - A, B) + D)[0, 0] for zk in z])
    H, _ = filter_at(p, z)
    d = p.delay_s / p.sample_time_s
    # the Lagrange line against z^-d: 1e-9 at the bridge's frequencies (transfer.py)
    np.testing.assert_allclose(K, -p.signs[0] * p.gains_Ns_per_m[0] * H * z ** (-d), rtol=1e-6)


@pytest.mark.parametrize("text", ["butterworth3+notch@5", "second_order+bandpass@1", "butterworth2+notch@5+notch@7"])
def test_the_damping_gradient_in_every_filter_value_is_the_finite_difference(bank, text):
    p = _design(text, DESIGN.with_(gains_Ns_per_m=(3000.0,), lowpass_hz=2.0))
    ev, _, dzeta = pole_gradient(bank, p)
    assert ev.converged.all()
    theta = np.r_[p.gains_Ns_per_m[0], p.delay_s / p.sample_time_s, p.lowpass_hz, p.filter_values]
    assert dzeta.shape[-1] == len(theta) == 3 + len(p.filter_values)

    def at(th):
        q = p.with_(gains_Ns_per_m=(th[0],), delay_s=th[1] * p.sample_time_s, lowpass_hz=th[2]).with_filter_values(th[3:])
        return evaluate(bank, q, steps=12, newton=8).zeta

    live = bank.coupled
    for j in range(len(theta)):
        h = 1e-5 * max(abs(theta[j]), 1e-2)
        e = np.zeros_like(theta)
        e[j] = h
        fd = (at(theta + e) - at(theta - e)) / (2 * h)
        scale = np.abs(fd[live]).max() + 1e-12
        np.testing.assert_allclose(dzeta[..., j][live], fd[live], rtol=0, atol=1e-5 * scale,
                                   err_msg=f"parameter {j} of {text}")


def test_todays_structure_is_the_closed_form_bit_for_bit():
    """The default keeps the closed forms of structure.py's docstring: every tuning.json
    figure and every byte of C comes out as before."""
    p = DESIGN.with_(variant="velocity", signs=(1.0,))
    assert p.default_filter and p.filter_values == ()
    from ribbonopt.control.loop.structure import structure_json

    assert structure_json(p) == {}  # tuning.json's filter table as before: no new keys
    (head_b, head_a), = filter_sections(p)
    b0, a0 = filter_discrete(p)
    assert head_b.tolist() == b0.tolist() and head_a.tolist() == a0.tolist()
    wh, wl = 2 * np.pi * p.highpass_hz, 2 * np.pi * p.lowpass_hz
    num, den = filter_tf(p)
    assert num.tolist() == [wl, 0.0]
    assert den.tolist() == np.polymul(np.polymul([1.0, wh], [1.0, wh]), [1.0, wl]).tolist()
    # the general path agrees with it to rounding (the same H, written as sections)
    q = p.with_(lowpass_kind="butterworth2").with_(lowpass_kind="first_order")
    assert q == p
    b, a = filter_discrete(p)
    z = np.exp(2j * np.pi * np.array([1.33, 7.0]) * 1e-3)
    np.testing.assert_allclose(sig.freqz(b, a, worN=np.angle(z))[1], filter_at(p, z)[0], rtol=1e-9)


def test_stage_values_round_trip_and_bounds_follow_the_kinds():
    sb = structure_base("second_order+notch@5(depth=0.05)", MODES_HZ)
    p = sb.apply(DESIGN)
    assert p.lowpass_kind == "second_order" and p.stages[0].kind == "notch"
    assert p.stages[0].values[0] == MODES_HZ[4]
    # damping, then the notch's frequency (±25 %), width, and the fixed depth
    assert sb.filter_bounds == ((0.2, 1.5), (0.75 * MODES_HZ[4], 1.25 * MODES_HZ[4]), (0.02, 1.0), (0.05, 0.05))
    v = np.array(p.filter_values) * 1.1
    assert p.with_filter_values(v).filter_values == tuple(v)
    assert c_cost(p)["sections"] == 3 and c_cost(DESIGN) == {"sections": 1, "multiplications": 7, "additions": 6,
                                                              "operations": 13, "bytes": 4 * 11}


@pytest.mark.parametrize("text, words", [
    ("butterworth5", ["unknown filter kind", "butterworth4"]),
    ("notch", ["needs a place", "notch@mode"]),
    ("notch@5(depht=0.1)", ["no fixed parameter", "depth"]),
    ("notch@5(depth=2)", ["outside", "[0, 1]"]),
    ("butterworth2@3", ["corner is tuned"]),
    ("notch@5+butterworth2", ["one low-pass, first"]),
    ("notch@0", ["start at 1"]),
])
def test_a_bad_structure_says_what_is_allowed(text, words):
    with pytest.raises(StructureError) as e:
        parse_structure(text)
    for w in words:
        assert w in str(e.value)


def test_a_structure_without_a_low_pass_gets_todays():
    s = parse_structure("notch@5")
    assert s.lowpass.kind == "first_order" and s.stages[0].mode == 5
    assert set(FILTER_KINDS) >= {"first_order", "butterworth2", "butterworth3", "butterworth4", "second_order",
                                 "notch", "bandpass"}
    with pytest.raises(StructureError, match="7 modes"):
        structure_base("notch@9", MODES_HZ)


def _problem_with(tmp_path, extra: str):
    from conftest import undeclared_text

    from ribbonopt.problem.loader import load_problem

    p = tmp_path / "p.toml"  # the shipped [tuning] left out: TOML allows one table of a name
    p.write_text(undeclared_text() + extra)
    return load_problem(str(p))


def test_a_hand_given_controller_takes_a_structure(tmp_path):
    from ribbonopt.cli.simulate_cmd import resolve_controller
    from ribbonopt.errors import ProblemError

    pr = _problem_with(tmp_path, '\n[controller]\ngain_Ns_per_m = 3000.0\ndelay_s = 0.03\nlowpass_hz = 1.3\n'
                                 'structure = "second_order(damping=0.3)+notch@5(depth=0.1)"\n')
    ctrl, _ = resolve_controller(pr, None, str(tmp_path / "none"), show_progress=False)
    p = ctrl.params
    assert p.lowpass_kind == "second_order" and p.lowpass_args == (0.3,)
    # at the model's mode 5, the kind's default width, the fixed depth
    assert p.stages[0].kind == "notch" and 5.0 < p.stages[0].values[0] < 8.0 and p.stages[0].values[1:] == (0.2, 0.1)
    bad = _problem_with(tmp_path, '\n[controller]\ngain_Ns_per_m = 3000.0\ndelay_s = 0.03\nstructure = "notch"\n')
    with pytest.raises(ProblemError, match="needs a place") as e:
        resolve_controller(bad, None, str(tmp_path / "none"), show_progress=False)
    assert e.value.key == "controller.structure"


def test_a_bad_tuning_structure_is_refused_before_any_work_naming_the_key(tmp_path):
    from ribbonopt.control.tuner.structures import candidate_structures
    from ribbonopt.errors import ProblemError

    pr = _problem_with(tmp_path, '\n[tuning]\nstructure = ["first_order", "butterworth9"]\n')
    with pytest.raises(ProblemError, match="unknown filter kind 'butterworth9'") as e:
        candidate_structures(pr)
    assert e.value.key == "tuning.structure"
    assert candidate_structures(_problem_with(tmp_path, '\n[tuning]\nstructure = "auto"\n')) == AUTO_STRUCTURES
    with pytest.raises(ProblemError, match="structure"):
        _problem_with(tmp_path, '\n[tuning]\nstructure = 3\n')


@pytest.mark.parametrize("text", ["butterworth2+notch@5", "second_order+bandpass@1"])
def test_the_lapack_check_finds_every_continued_pole_of_a_structure(default_problem, text):
    """The certificates' route (the exact sampled loop with its delay line and the
    sections in series, every eigenvalue by LAPACK) against the continuation, also at an
    uncertainty corner (+20 samples, gain ×1.3)."""
    from ribbonopt.control.checks.certify import verify_design

    plants = _plants(default_problem)
    p = _design(text, DESIGN.with_(gains_Ns_per_m=(3000.0,), lowpass_hz=1.5))
    for corners in (None, [(20, 1.3)] * len(plants.sampled)):
        v = verify_design(list(plants.sampled), p, corners=corners)
        assert v.max_mismatch < 1e-8
        np.testing.assert_allclose(v.zeta, evaluate(plants.bank if corners is None else plants.bank.at_corners(
            np.arange(len(plants.sampled)), [20] * len(plants.sampled), [1.3] * len(plants.sampled)), p).zeta,
            atol=1e-9)


@pytest.mark.slow  # nine tunings (about 2 min)
def test_docs_structure_table_at_20_ms_is_what_the_command_prints():
    from conftest import ROOT

    from ribbonopt.report.robustness_tradeoff import structure_rows, structure_table

    table = structure_table(structure_rows(str(ROOT / "problems" / "tub_setup_a.toml")))
    assert table in (ROOT / "docs" / "control.md").read_text(encoding="utf-8"), \
        "docs/control.md's structure table is stale: python -m ribbonopt.report.robustness_tradeoff --structures 20"


@pytest.mark.slow  # nine tunings with their certificates (about 10 min)
def test_docs_structure_table_of_the_box_is_what_the_command_prints():
    from conftest import ROOT

    from ribbonopt.report.robustness_tradeoff import structure_rows, structure_table

    rows = structure_rows(str(ROOT / "problems" / "tub_setup_a.toml"), (-5.0, 20.0), (0.7, 1.3), certify=True)
    assert structure_table(rows) in (ROOT / "docs" / "control.md").read_text(encoding="utf-8"), \
        "docs/control.md's box table is stale: python -m ribbonopt.report.robustness_tradeoff --structures-box"
    best = max((r for r in rows if r["feasible"]), key=lambda r: r["worst_case_zeta1"])
    # the margins the box asks for: every mode above its floor for 20 ms more and gain ×1.3
    assert best["extra_delay_margin_ms"] >= 20.0 - 0.1 and best["gain_up_margin"] >= 1.3 and best["checks_hold"]
    text = (ROOT / "docs" / "control.md").read_text(encoding="utf-8")
    assert f"keeps {100 * best['worst_case_zeta1']:.2f} % (held-out: {100 * best['heldout_worst_zeta1']:.2f} %" in text
    assert f"+{best['extra_delay_margin_ms']:.1f} ms and gain ×{best['gain_up_margin']:.2f}" in text


def test_several_target_modes_take_a_structure_per_channel_but_no_search(tmp_path):
    """One structure for every channel, or one per target mode (tests/test_multimode_structures.py);
    the structure search is the single loop's."""
    from ribbonopt.errors import ProblemError

    pr = _problem_with(tmp_path, '\n[tuning]\nstructure = "butterworth2"\ntarget_modes = [1, 2]\n')
    assert pr.tuning.structure == ("butterworth2",)
    with pytest.raises(ProblemError, match="does not search among structures") as e:
        _problem_with(tmp_path, '\n[tuning]\nstructure = "auto"\ntarget_modes = [1, 2]\n')
    assert e.value.key == "tuning.structure"


def test_a_tuning_file_gives_back_its_structure_and_refuses_a_bad_stage(default_problem):
    import copy

    from tuning_files import tuning_json

    from ribbonopt.control.controller import TunedController
    from ribbonopt.control.loop.structure import structure_json
    from ribbonopt.errors import ProblemError

    p = _design("second_order(damping=0.3)+notch@5", DESIGN)
    js = tuning_json(default_problem, p)
    js["filter"].update(structure_json(p))
    tc = TunedController.from_json(js, "t.json")
    assert tc.params == p
    plain = TunedController.from_json(tuning_json(default_problem, DESIGN), "t.json")
    assert plain.params == DESIGN and plain.content_sha256 != tc.content_sha256
    for stage, key in (({"kind": "bandstop", "values": [1.0]}, "filter.stages[0].kind"),
                       ({"kind": "notch", "values": [7.0, 0.2]}, "filter.stages[0].values"),
                       ({"kind": "notch", "values": [-7.0, 0.2, 0.1]}, "filter.stages[0].values")):
        bad = copy.deepcopy(js)
        bad["filter"]["stages"] = [stage]
        with pytest.raises(ProblemError) as e:
            TunedController.from_json(bad, "t.json")
        assert e.value.key == key


def test_the_design_report_tabulates_the_structures_tuned():
    from ribbonopt.report.design_report import _structure_search_table

    rows = [{"structure": "first_order", "feasible": False, "reason": "no useful design: spillover", "c_cost": None,
             "time_s": 3.0},
            {"structure": "second_order", "feasible": True, "worst_case_zeta1": 0.0501, "extra_delay_margin_ms": 21.6,
             "less_delay_margin_ms": None, "gain_up_margin": 1.21, "c_cost": {"operations": 22, "bytes": 76},
             "time_s": 67.0, "checks_hold": True, "chosen": True}]
    html = _structure_search_table(rows)
    assert "second_order (chosen)" in html and "5.01 %" in html and "+21.6 ms" in html and "×1.21" in html
    assert "22 ops, 76 B" in html and "no useful design" in html and _structure_search_table(None) == ""
