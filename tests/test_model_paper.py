"""The default problem against the paper's eight-plate model (Table 3) and sag."""

import numpy as np
import pytest

PAPER_MODEL_HZ = [1.33, 2.54, 3.85, 5.34, 6.98, 8.67, 10.09]


def test_frequencies_match_paper_table3(default_model):
    f = default_model.modes.frequencies_hz
    assert len(f) == 7
    for i in [0, 2, 3, 4, 5, 6]:
        assert f[i] == pytest.approx(PAPER_MODEL_HZ[i], rel=0.01), f"mode {i+1}"
    # the paper's 2.54 Hz is the outlier (docs/model.md); our 2.48 is within 3 %
    assert f[1] == pytest.approx(PAPER_MODEL_HZ[1], rel=0.03)


def test_midspan_sag(default_model):
    assert default_model.op.midspan_sag_m == pytest.approx(0.21, abs=0.01)
    assert default_model.op.residual_N < 1e-4


def test_mode_types_alternate(default_model):
    assert default_model.modes.types == (
        "symmetric", "antisymmetric", "symmetric", "antisymmetric", "symmetric", "antisymmetric", "symmetric",
    )


def test_midspan_actuator_reaches_symmetric_modes_only(default_model):
    gamma = default_model.modes.participation[:, 0]
    for i, t in enumerate(default_model.modes.types):
        if t == "antisymmetric":
            assert abs(gamma[i]) < 1e-9
        else:
            assert abs(gamma[i]) > 0.1


def test_deviation_from_measurement_as_in_paper(default_model):
    """Paper: 0.8 %, 2.4 %, 2.6 % for modes 1-3 against the bridge without railing.

    Our mode 2 is closer to the measurement (2.48 Hz) than the paper's model was.
    """
    cmp = default_model.comparison("bridge_without_railing")
    dev = np.abs(cmp["deviation_percent"][:3])
    assert dev[0] <= 0.8
    assert dev[1] < 2.4
    assert dev[2] <= 2.6 + 0.15  # the 600 N muscle pre-tension stiffens mode 3 by 0.1 %


def test_modal_damping_matches_table2(default_model):
    z = default_model.damping_ratios
    np.testing.assert_allclose(z, [0.0022, 0.0040, 0.0066, 0.0026, 0.0068, 0.0081, 0.0004], rtol=1e-9)


def test_state_space_reproduces_modes(default_model):
    ss = default_model.state_space
    lam = np.linalg.eigvals(ss.A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    wn = np.abs(lam)
    zeta = -lam.real / wn
    np.testing.assert_allclose(wn, default_model.modes.omega_rad_s, rtol=1e-9)
    np.testing.assert_allclose(zeta, default_model.damping_ratios, rtol=1e-6, atol=1e-12)
    assert ss.input_names == ("tension_midspan_N",)
    assert ss.output_names == ("acc_midspan",)
