"""The 16-bit delay line (issue 20 point 4): a 1 s line in 4 KiB of float state, equal to
its twin bit for bit in the double build, and within its stated bound of the real line."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from test_codegen import PARAMS, random_inputs, realistic_inputs, run_twin

from ribbonopt.codegen.build import HostController, compile_shared
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.controller import Controller


@pytest.fixture(scope="module")
def one_second(default_problem):
    return replace(default_problem, runtime=replace(default_problem.runtime, max_delay_s=1.0))


@pytest.fixture(scope="module")
def q15(one_second):
    return export_controller(one_second, Controller.single_loop(PARAMS, one_second, source="test"), None, ring_format="q15")


def test_a_one_second_line_fits_four_kib_of_float_state(one_second, q15):
    real = export_controller(one_second, Controller.single_loop(PARAMS, one_second, source="test"), None)
    assert real.config.ring_length == q15.config.ring_length == 1005
    assert real.manifest["state_bytes_float"] > 4096 >= q15.manifest["state_bytes_float"]
    # the ring is half of what it was: 1005 × (4 − 2) B, less what the two quanta add
    assert real.manifest["state_bytes_float"] - q15.manifest["state_bytes_float"] == pytest.approx(2010 - 8, abs=8)
    assert q15.manifest["delay_line"]["format"] == "q15"


def test_the_double_q15_build_is_its_twin_bit_for_bit(one_second, q15):
    lib = compile_shared(q15.files)
    host = HostController(lib, 1, 2)
    assert host.state_bytes == q15.manifest["state_bytes_double"]
    twin = ControllerTwin(q15.config, one_second.muscle)
    for inputs in (realistic_inputs(60_000, 11), random_inputs(60_000, 12)):
        s_c, r_c, st_c = host.run(*inputs)
        s_p, r_p, st_p = run_twin(twin, *inputs)
        np.testing.assert_array_equal(st_c, st_p)
        np.testing.assert_array_equal(s_c, s_p)
        np.testing.assert_array_equal(r_c, r_p)


def test_the_q15_line_moves_the_force_reference_by_at_most_its_bound(one_second, q15):
    """Rounding is at most half a quantum per stored sample; the rate limit and the clip
    that follow do not widen a difference. The bound is the docs' figure (0.044 N on the
    default design)."""
    real = export_controller(one_second, Controller.single_loop(PARAMS, one_second, source="test"), None)
    bound = q15.config.ring_force_error_bound_N
    assert 0 < bound < 0.1  # docs/codegen.md: below the float build's 0.1 N
    inputs = realistic_inputs(40_000, 13)
    _, r_q, st_q = run_twin(ControllerTwin(q15.config, one_second.muscle), *inputs)
    _, r_r, st_r = run_twin(ControllerTwin(real.config, one_second.muscle), *inputs)
    d = np.abs(r_q - r_r).max()
    assert 0 < d <= bound * (1 + 1e-9)
    # a real design signal: the references move by hundreds of newtons
    assert np.ptp(r_r) > 100


def test_the_full_scale_is_twice_what_saturates_the_pair(one_second, q15):
    c, ms = q15.config, one_second.muscle
    fmax = float(ms.force_map.force(ms.muscle.max_pressure_bar, 0.0))
    span = max(abs(2 * c.min_force_N - c.pretension_pair_N[0]), abs(2 * fmax - c.pretension_pair_N[0]))
    full = 32767 * c.ring_quantum[0]
    assert abs(c.gain_Ns_per_m[0][0]) * full == pytest.approx(2 * span, rel=1e-12)
    assert c.ring_inv_quantum[0] * c.ring_quantum[0] == pytest.approx(1.0, rel=1e-15)
