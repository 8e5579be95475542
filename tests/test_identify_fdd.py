"""The FDD half-power estimator (method "fdd"), the kind added end to end to show where
a new estimator goes (docs/where-to-change-what.md): an estimator module, its name in the
schema's list, one branch in the survey."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.identify.records import clean_record
from ribbonopt.identify.survey import analyse_record
from ribbonopt.labdata.modal import ModalSystem, ambient_record

SYSTEM = ModalSystem(np.array([2.0, 5.0]), np.array([0.01, 0.02]), np.array([[1.0, 0.6], [0.7, -1.0]]),
                     np.array([[1.0, 0.6], [0.7, -1.0]]), ("a", "b"))


@pytest.fixture(scope="module")
def ambient():
    a = ambient_record(SYSTEM, fs=50.0, duration_s=1200.0, seed=2)
    return clean_record("ambient", a.t_s, a.data, list(a.channels), ["m/s^2"] * 2)


def test_half_power_damping_of_a_well_resolved_mode(ambient):
    an = analyse_record(ambient, method="fdd", band_hz=(0.5, 10.0))
    assert an.method == "fdd"
    m5 = min(an.modes, key=lambda m: abs(m.frequency_hz - 5.0))
    assert m5.method == "fdd_half_power" and m5.estimated
    # the 1200 s record resolves 0.012 Hz; the mode's half-power band is 0.2 Hz (16 bins):
    # the truth lies inside the stated 95 % intervals, and they are not so wide as to say nothing
    assert m5.frequency_ci95_hz[0] <= 5.0 <= m5.frequency_ci95_hz[1]
    assert m5.zeta_ci95[0] <= 0.02 <= m5.zeta_ci95[1]
    assert m5.frequency_ci95_hz[1] - m5.frequency_ci95_hz[0] < 0.02 * 5.0
    assert m5.zeta_ci95[1] - m5.zeta_ci95[0] < 0.02
    assert abs(m5.shape[1] / m5.shape[0] - (-1.0 / 0.6)) < 0.2 or abs(m5.shape[0] / m5.shape[1] - (-0.6)) < 0.1
    # the figures docs/identify.md quotes for this seeded record, at the digits it gives
    assert round(m5.frequency_hz, 3) == 5.018 and round(100 * m5.zeta, 2) == 1.93
    assert (round(100 * m5.zeta_ci95[0], 2), round(100 * m5.zeta_ci95[1], 2)) == (0.97, 2.89)


def test_a_peak_the_record_cannot_resolve_gets_no_damping(ambient):
    an = analyse_record(ambient, method="fdd", band_hz=(0.5, 10.0))
    m2 = min(an.modes, key=lambda m: abs(m.frequency_hz - 2.0))
    # ζ = 1 % at 2 Hz is 0.04 Hz wide: 3.3 bins, under the 4 the Hann window needs
    assert not m2.estimated and "bins wide" in m2.problem
    assert m2.frequency_ci95_hz[0] <= 2.0 <= m2.frequency_ci95_hz[1]


def test_fdd_is_a_method_of_the_cli_and_the_problem_file():
    from ribbonopt.cli.main import build_parser
    from ribbonopt.problem.schema import IDENTIFICATION_METHODS

    assert "fdd" in IDENTIFICATION_METHODS
    args = build_parser().parse_args(["identify", "problems/tub_setup_a.toml", "--method", "fdd"])
    assert args.method == "fdd"
