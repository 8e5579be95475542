"""The two muscle sources the toolbox ships disagree; the test holds the disagreement to
what docs/actuator.md says and shows why the default designs do not depend on it."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.actuator.data import published_dmsp20_points, published_sarosi_dmsp20
from ribbonopt.control.tuner.tuning import available_force_N


def test_published_coefficients_lie_above_the_measured_points():
    """Martens & Boblan's DMSP-20-300 at 600 kPa against the published Sárosi
    coefficients: the coefficients give more force at every measured point (27–181 N),
    8.8 % of the measured maximum RMS; two specimens on two rigs, not one muscle."""
    pts, coef = published_dmsp20_points(), published_sarosi_dmsp20()
    F = np.array([float(coef.force(p, k)) for p, k in zip(pts.p_bar, pts.kappa_pct)])
    diff = F - pts.force_N
    assert np.all(diff > 0)
    assert (round(float(diff.min())), round(float(diff.max()))) == (27, 181)
    assert round(100 * float(np.sqrt(np.mean(diff**2))) / float(pts.force_N.max()), 1) == 8.8


def test_the_default_force_range_is_set_by_pretension_not_by_either_map(default_problem):
    """The pair's range 540 N = 2 × (300 − 30) N: pre-tension 600 N per pair, F_min 30 N
    per muscle. At the operating contraction (10 %) and 6 bar both sources give a muscle
    far more than the 570 N it needs at the top of the range (934 N by the coefficients,
    773 N interpolated from the points), so the designs are the same with either."""
    pts, coef = published_dmsp20_points(), published_sarosi_dmsp20()
    ms = default_problem.muscle
    pre = default_problem.actuators[0].pretension_N
    assert available_force_N(default_problem, 0) == pytest.approx(2 * (pre / 2 - ms.control.min_force_N))
    top = pre / 2 + (pre / 2 - ms.control.min_force_N)
    k_op, p_max = ms.operating_contraction_pct, ms.muscle.max_pressure_bar
    order = np.argsort(pts.kappa_pct)
    measured = float(np.interp(k_op, pts.kappa_pct[order], pts.force_N[order]))
    assert (round(float(coef.force(p_max, k_op))), round(measured), round(top)) == (934, 773, 570)
    assert min(float(coef.force(p_max, k_op)), measured) > top
