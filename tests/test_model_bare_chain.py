"""The claim of README and docs/model.md, at the tolerance it states (issue 17, part 2):
the bare eight-plate chain (the paper's model: no actuators, no muscle pre-tension)
matches the paper's Table 3 within 0.1 % on modes 1 and 3–7, and its midspan sag is
0.209 m (to the millimetre the text gives). Mode 2 is the stated exception (−2.3 %)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from conftest import DEFAULT_PROBLEM

PAPER_MODEL_HZ = np.array([1.33, 2.54, 3.85, 5.34, 6.98, 8.67, 10.09])


@pytest.fixture(scope="module")
def bare():
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.loader import parse_problem

    raw = tomllib.loads(DEFAULT_PROBLEM.read_text())
    keep = ("name", "description", "bridge", "damping", "handrail", "measurements", "scenarios")
    return analyse_model(parse_problem({k: v for k, v in raw.items() if k in keep}, file="bare.toml"))


def test_modes_1_and_3_to_7_within_0_1_percent(bare):
    f = bare.modes.frequencies_hz
    for i in (0, 2, 3, 4, 5, 6):
        assert f[i] == pytest.approx(PAPER_MODEL_HZ[i], rel=1e-3), f"mode {i + 1}"


def test_mode_2_is_the_stated_exception(bare):
    dev = bare.modes.frequencies_hz[1] / PAPER_MODEL_HZ[1] - 1
    assert -0.025 < dev < -0.020  # docs/model.md: 2.482 Hz against the paper's 2.54 Hz


def test_sag_as_stated(bare):
    assert bare.op.midspan_sag_m == pytest.approx(0.209, abs=5e-4)
    assert not bare.problem.actuators  # the bare chain indeed
