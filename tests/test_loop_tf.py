"""The loop's transfer-function pieces against their plain definitions."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.control.loop.transfer import polar, power


@pytest.mark.parametrize("shape", [(7,), (1, 150, 7), (135, 4, 7)])
def test_the_delay_factor_equals_complex_power_on_both_paths(shape):
    rng = np.random.default_rng(5)
    # poles inside and outside the unit circle, every angle but the negative real axis
    z = rng.uniform(0.5, 1.5, shape) * np.exp(1j * rng.uniform(-3.1, 3.1, shape))
    for d in (159.4, 0.0, -3.0, rng.uniform(-60, 400, shape[:1] + (1,) * (len(shape) - 1))):
        want = z ** (-np.asarray(d, float))
        # the two paths round differently: relative to the value, a few ulps of d·|ln z|
        assert np.allclose(power(z, d), want, rtol=1e-12 * (1 + np.max(np.abs(d))), atol=0)


@pytest.mark.parametrize("shape", [(7,), (1, 150, 7)])
def test_the_plant_and_controller_delays_share_one_polar_form_of_z(shape):
    """The plant's whole-sample delay (an integer per row) and the controller's fractional
    one at the same points, from one :func:`polar` of z: each as complex power gives it,
    and bit for bit what each gives on its own (tuning.json's figures rest on the bits)."""
    rng = np.random.default_rng(8)
    z = rng.uniform(0.5, 1.5, shape) * np.exp(1j * rng.uniform(-3.1, 3.1, shape))
    pz = polar(z)
    assert (pz is None) == (z.size < 64)
    m = rng.integers(0, 4, shape[:-1] + (1,))
    for d in (m, 12.37):
        shared = power(z, d, pz)
        assert np.allclose(shared, z ** (-np.asarray(d, float)), rtol=1e-12 * (1 + np.max(np.abs(d))), atol=0)
        assert np.array_equal(shared, power(z, d))
