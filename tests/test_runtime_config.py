"""The runtime configuration by value: every number the C controller and its twin run on
is the one the problem file and docs/codegen.md say (mutation testing of
codegen/config.py found that only the vibration path was held by a test, issue 17).

The problem is edited so that each of its values is distinct: a field filled from the
wrong key, or a unit slip (bar for Pa, gauge for absolute), shows as a wrong number.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ribbonopt.codegen.config import _pad4, ring_length, runtime_config
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.controller import Controller
from ribbonopt.errors import ProblemError

PARAMS = ControllerParams((6000.0,), 0.1204, 0.2, 8.0, "velocity", 1.33, (-1.0,), 1e-3)


@pytest.fixture(scope="module")
def edited(default_problem):
    p = default_problem
    ms = p.muscle
    muscle = replace(ms.muscle, max_pressure_bar=5.5, supply_pressure_bar=6.5, atmosphere_Pa=98000.0,
                     temperature_K=300.0, polytropic_index=1.3)
    control = replace(ms.control, min_force_N=31.0, bandwidth_hz=17.0, integral_time_s=0.07, feedforward=False)
    runtime = replace(p.runtime, acceleration_limit_m_per_s2=27.0, stuck_samples=501, settle_samples=203,
                      force_rate_limit_N_per_s=19000.0, kappa_rate_filter_hz=90.0, max_force_margin=1.4)
    acts = tuple(replace(a, pretension_N=610.0) for a in p.actuators)
    return replace(p, muscle=replace(ms, muscle=muscle, control=control), runtime=runtime, actuators=acts)


def test_every_number_comes_from_its_key_in_its_unit(edited):
    cfg = runtime_config(edited, Controller.single_loop(PARAMS, edited, source="test"))
    ms = edited.muscle
    assert cfg.sample_time_s == 1e-3 and (cfg.n_sensors, cfg.n_pairs, cfg.n_muscles) == (1, 1, 2)
    # pressures are absolute in the controller: gauge bar × 1e5 + the atmosphere
    assert cfg.max_pressure_abs_Pa == pytest.approx(5.5e5 + 98000.0, abs=1e-6)
    # plausible pressures (docs/codegen.md): half an atmosphere … supply + 0.5 bar, absolute
    assert cfg.pressure_range_abs_Pa == pytest.approx((49000.0, 6.5e5 + 98000.0 + 0.5e5), abs=1e-6)
    # plausible forces: −5 % … margin × F(p_max, κ = 0), the largest force the muscle makes
    f0 = float(ms.force_map.force(5.5, 0.0))
    assert f0 >= max(float(ms.force_map.force(5.5, k)) for k in np.linspace(0, 20, 41))
    assert cfg.force_range_N == pytest.approx((-0.05 * f0, 1.4 * f0), rel=1e-12)
    assert cfg.contraction_range_pct == (-5.0, 40.0)
    assert cfg.gas_RT_J_per_kg == pytest.approx(287.05 * 300.0, rel=1e-12)  # dry air's R × T
    assert cfg.polytropic_index == 1.3
    assert (cfg.k_p_per_s, cfg.k_i_per_s2, cfg.feedforward) == (ms.control.k_p, ms.control.k_i, False)
    assert ms.control.k_p != ms.control.k_i and cfg.min_force_N == 31.0
    # the contraction-rate low-pass y ← α y + (1 − α) x has its pole at z = e^{−2π f_c Ts}
    assert -math.log(cfg.kappa_rate_alpha) / (2 * math.pi * 1e-3) == pytest.approx(90.0, rel=1e-12)
    assert cfg.acceleration_limit_m_per_s2 == 27.0 and cfg.force_rate_limit_N_per_s == 19000.0
    assert (cfg.stuck_samples, cfg.settle_samples) == (501, 203)
    assert cfg.pretension_pair_N == (610.0,)


def test_the_passive_controller_holds_the_pretension_and_feeds_nothing_back(edited, default_problem):
    cfg = runtime_config(edited, None)
    assert cfg.gain_Ns_per_m == ((0.0,),)
    assert cfg.filter_b == (0.0,) * 4 and cfg.filter_a == (1.0, 0.0, 0.0, 0.0)
    assert cfg.delay_n0 == 0 and cfg.delay_weights == (1.0, 0.0, 0.0, 0.0)
    assert cfg.pretension_pair_N == (610.0,)
    assert runtime_config(default_problem, None).feedforward is True  # the shipped force loop uses it


def test_the_manifest_gives_back_the_configuration_it_was_written_from(edited):
    import json

    from ribbonopt.codegen.config import RuntimeConfig

    for choice in (None, Controller.single_loop(PARAMS, edited, source="test")):
        cfg = runtime_config(edited, choice)
        back = RuntimeConfig.from_json(json.loads(json.dumps(cfg.to_json())))
        assert back == cfg and isinstance(back.gain_Ns_per_m[0], tuple)


def test_the_filter_is_the_tuned_one_normalised_and_padded_to_order_three(edited):
    from ribbonopt.control.loop.structure import filter_discrete

    cfg = runtime_config(edited, Controller.single_loop(PARAMS, edited, source="test"))
    b, a = (np.asarray(x, float) for x in filter_discrete(PARAMS))
    assert len(cfg.filter_b) == len(cfg.filter_a) == 4 and cfg.filter_a[0] == 1.0
    z = np.exp(1j * 2 * np.pi * np.array([0.5, 1.33, 7.0]) * 1e-3)
    def H(num, den):
        return np.polyval(np.asarray(num)[::-1], 1 / z) / np.polyval(np.asarray(den)[::-1], 1 / z)
    np.testing.assert_allclose(H(cfg.filter_b, cfg.filter_a), H(b, a), rtol=1e-12)
    assert _pad4([1.0, 2.0]) == (1.0, 2.0, 0.0, 0.0)
    assert _pad4([1.0, 2.0, 3.0, 4.0]) == (1.0, 2.0, 3.0, 4.0)
    with pytest.raises(ValueError, match="order 4 exceeds"):
        _pad4([1.0] * 5)


@pytest.mark.parametrize("max_delay_s, samples", [(None, 405), (0.3, 305), (1.0, 1005)])
def test_the_delay_line_holds_the_longest_delay_plus_five_samples(edited, max_delay_s, samples):
    # 0.3 / 0.001 is 299.99999999999994 in floating point: still 300 samples of delay
    p = replace(edited, runtime=replace(edited.runtime, max_delay_s=max_delay_s))
    assert edited.tuning.delay_bounds_s[1] == 0.4
    assert ring_length(p, 1e-3) == samples


def test_a_delay_that_needs_the_last_sample_of_the_line_is_refused(edited):
    p = replace(edited, runtime=replace(edited.runtime, max_delay_s=0.1))  # 105 samples
    ok = runtime_config(p, Controller.single_loop(PARAMS.with_(delay_s=0.1005), p, source="t.json"))
    assert ok.delay_n0 + 3 < ok.ring_length == 105
    # taps n0 … n0 + 3 must lie inside the line; n0 + 3 = 105 does not
    n0 = 102
    with pytest.raises(ProblemError, match=r"\] delay 0\.1035 s does not fit the delay line of 105 samples; "
                                           r"raise runtime\.max_delay_s") as e:
        runtime_config(p, Controller.single_loop(PARAMS.with_(delay_s=(n0 + 1.5) * 1e-3), p,
                                                 source="t.json"))
    assert e.value.key == "delay_s" and str(e.value.file) == "t.json"


def test_what_the_controller_cannot_run_is_named(edited):
    with pytest.raises(ProblemError, match=r"no \[muscle\] section") as e:
        runtime_config(replace(edited, muscle=None), None)
    assert e.value.file == edited.source_file
    for field, key in (("sensors", "sensors"), ("actuators", "actuators")):
        with pytest.raises(ProblemError, match="at least one sensor and one actuator pair") as e:
            runtime_config(replace(edited, **{field: ()}), None)
        assert e.value.key == key and e.value.file == edited.source_file
    with pytest.raises(ProblemError, match="tuned at Ts = 0.001001 s") as e:
        runtime_config(edited, Controller.single_loop(PARAMS.with_(sample_time_s=1.001e-3), edited, source="t.json"))
    assert e.value.key == "sample_time_s" and str(e.value.file) == "t.json"


# ---- filter sections, several channels, the delay-line formats (mutation testing of
# ---- codegen/config.py after issue 38: these paths were held only by the C builds)

MODES_HZ = (1.33, 2.54, 3.85, 5.34, 6.98, 8.67, 10.09)


def _response(b, a, z):
    return np.polyval(np.asarray(b)[::-1], 1 / z) / np.polyval(np.asarray(a)[::-1], 1 / z)


def test_a_structures_head_and_sections_are_the_tuners_filter(edited):
    """The head (filter_b/a) times each biquad of ``filter_sos`` (b0 b1 b2 a0 a1 a2, a0 = 1)
    is the tuner's H(z) (control/loop/transfer.py's closed forms, an independent path)."""
    from ribbonopt.control.loop.transfer import filter_at
    from ribbonopt.control.tuner.structures import structure_base

    p = structure_base("butterworth3+notch@5+notch@7", MODES_HZ).apply(PARAMS)
    cfg = runtime_config(edited, Controller.single_loop(p, edited, source="test"))
    # butterworth 3: a real pole in the head, its pole pair a biquad; then one biquad per notch
    assert len(cfg.filter_sos) == 3 and all(len(s) == 6 and s[3] == 1.0 for s in cfg.filter_sos)
    z = np.exp(1j * 2 * np.pi * np.array([0.5, 1.33, 5.34, 6.98, 30.0]) * 1e-3)
    H = _response(cfg.filter_b, cfg.filter_a, z)
    for s in cfg.filter_sos:
        H = H * _response(s[:3], s[3:], z)
    np.testing.assert_allclose(H, filter_at(p, z)[0], rtol=1e-10)
    # the notches at modes 5 and 7 (6.98 and 10.09 Hz) take the low-pass's gain there down
    alone = filter_at(structure_base("butterworth3", MODES_HZ).apply(PARAMS), z)[0]
    assert abs(H[3]) < 0.5 * abs(alone[3]) and abs(H[1]) == pytest.approx(abs(alone[1]), rel=0.2)
    back = type(cfg).from_json(cfg.to_json())
    assert back == cfg and "filter_sos" in cfg.to_json()
    # today's structure writes no sections, and its manifest no key for them
    plain = runtime_config(edited, Controller.single_loop(PARAMS, edited, source="test"))
    assert plain.filter_sos == () and "filter_sos" not in plain.to_json()


@pytest.fixture(scope="module")
def setup_b():
    from pathlib import Path

    from ribbonopt.problem.loader import load_problem

    return load_problem(Path(__file__).resolve().parents[1] / "problems" / "tub_setup_b.toml")


def _two_channels(problem, second_delay_s=0.0731):
    from ribbonopt.control.controller import Channel

    n_s, n_a = len(problem.sensors), len(problem.actuators)
    assert (n_s, n_a) == (3, 3)
    p1 = PARAMS.with_(gains_Ns_per_m=(4430.0,), delay_s=0.1624, lowpass_hz=1.63, signs=(1.0,))
    p2 = PARAMS.with_(gains_Ns_per_m=(2007.0,), delay_s=second_delay_s, lowpass_hz=6.82, signs=(-1.0,),
                      reference_hz=2.49)
    return Controller((Channel(p1, (0.3, 0.5, 0.2), (0.7, 0.2, 0.1), 1, "controller.channels[0]."),
                       Channel(p2, (-0.4, 0.1, 0.5), (0.1, -0.6, 0.3), 2, "controller.channels[1].")),
                      "mm.json", "controller.sample_time_s")


def test_several_channels_mix_the_sensors_then_filter_delay_and_distribute_each(setup_b):
    from ribbonopt.control.loop.structure import filter_discrete, lagrange_taps

    ctrl = _two_channels(setup_b)
    cfg = runtime_config(setup_b, ctrl)
    assert cfg.n_channels == 2 and cfg.channel_input == ((0.3, 0.5, 0.2), (-0.4, 0.1, 0.5))
    # K (pairs × channels): b_j σ_j g_j, column by column
    K = np.array([[0.7 * 4430.0, 0.1 * -2007.0], [0.2 * 4430.0, -0.6 * -2007.0], [0.1 * 4430.0, 0.3 * -2007.0]])
    np.testing.assert_allclose(np.array(cfg.gain_Ns_per_m), K, rtol=1e-15)
    z = np.exp(1j * 2 * np.pi * np.array([0.5, 1.33, 7.0]) * 1e-3)
    for j, ch in enumerate(ctrl.channels):
        b, a = filter_discrete(ch.params)
        np.testing.assert_allclose(_response(cfg.channel_filter_b[j], cfg.channel_filter_a[j], z),
                                   _response(b, a, z), rtol=1e-12)
        assert cfg.channel_filter_a[j][0] == 1.0 and len(cfg.channel_filter_b[j]) == 4
        n0, w = lagrange_taps(ch.params.delay_s / 1e-3)
        assert cfg.channel_delay_n0[j] == n0 and cfg.channel_delay_weights[j] == pytest.approx(tuple(w), abs=0)
    assert cfg.channel_delay_n0 == (161, 72)
    # the head (filter_b/a, delay_n0) is the first channel's, as the one-channel fields are read
    assert (cfg.filter_b, cfg.filter_a, cfg.delay_n0, cfg.delay_weights) == (
        cfg.channel_filter_b[0], cfg.channel_filter_a[0], cfg.channel_delay_n0[0], cfg.channel_delay_weights[0])
    assert cfg.ring_length == ring_length(setup_b, 1e-3) and cfg.ring_format == "real"
    # the 16-bit line: one quantum per channel, from the channel's column of K
    from ribbonopt.codegen.config import q15_quanta

    q = runtime_config(setup_b, ctrl, "q15")
    assert q.ring_format == "q15" and len(q.ring_quantum) == 2
    assert q.ring_quantum == q15_quanta(K, q.pretension_pair_N, q.min_force_N, setup_b.muscle.force_map.force(
        setup_b.muscle.muscle.max_pressure_bar, 0.0))


def test_a_channels_delay_past_the_line_names_the_channel_and_its_key(setup_b):
    p = replace(setup_b, runtime=replace(setup_b.runtime, max_delay_s=0.1))  # 105 samples
    with pytest.raises(ProblemError, match=r"delay 0\.1624 s of channel 0 \(mode 1\) does not fit") as e:
        runtime_config(p, _two_channels(p))
    assert e.value.key == "controller.channels[0].delay_s" and str(e.value.file) == "mm.json"


def test_an_unknown_delay_line_format_is_named_with_the_allowed_ones(edited):
    with pytest.raises(ProblemError, match=r"delay-line format 'int8' is not one of real, q15") as e:
        runtime_config(edited, None, "int8")
    assert e.value.key == "ring_format"
    q = runtime_config(edited, Controller.single_loop(PARAMS, edited, source="test"), "q15")
    assert q.ring_format == "q15" and len(q.ring_quantum) == 1 and q.ring_quantum[0] > 0
    assert runtime_config(edited, None).ring_format == "real" and runtime_config(edited, None).ring_quantum == ()


def test_the_q15_quantum_is_twice_the_largest_force_change_over_the_gain_per_sensor():
    """docs/codegen.md: full scale (32767 quanta) = 2 × max over the pairs a sensor drives
    of (largest force change) / |K|; a sensor no pair uses gets quantum 1."""
    from ribbonopt.codegen.config import Q15_MAX, q15_quanta

    # pair 0: pre-tension 600 N, changes to 2·30 = 60 N or 2·1500 = 3000 N: 2400 N at most;
    # pair 1: 500 N → 2500 N. Sensor 0 drives both (|K| 2 and 4), sensor 1 neither.
    q = q15_quanta([[2.0, 0.0], [-4.0, 0.0]], (600.0, 500.0), 30.0, 1500.0)
    assert q == pytest.approx((2.0 * max(2400.0 / 2.0, 2500.0 / 4.0) / Q15_MAX, 1.0), rel=1e-15)
    # a pre-tension near the top: the change down to 2 F_min is the larger one
    assert q15_quanta([[1.0]], (2900.0,), 30.0, 1500.0) == pytest.approx((2.0 * 2840.0 / Q15_MAX,), rel=1e-15)
