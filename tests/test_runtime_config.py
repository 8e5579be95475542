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
    with pytest.raises(ProblemError, match="does not fit the delay line of 105 samples") as e:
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
