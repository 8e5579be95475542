"""The comfort chart keeps small peaks readable beside a large one (log axis), and every
bar stands at its own peak."""

from __future__ import annotations

import numpy as np

from ribbonopt.report.simulation_figures import comfort_figure


def _case(name, u, c):
    run = lambda v: {"peak_acceleration_m_per_s2": v, "comfort_class": "CL1"}  # noqa: E731
    return {"case": name, "runs": {"uncontrolled": run(u), "controlled": run(c)}}


def test_comfort_chart_is_logarithmic_and_the_bars_reach_their_peaks():
    fig = comfort_figure([_case("jump", 30.0, 28.0), _case("walk", 0.8, 0.25), _case("crowd", 0.09, 0.04)])
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    lo, hi = ax.get_ylim()
    assert lo <= 0.02 and hi >= 30.0
    tops = sorted(round(p.get_y() + p.get_height(), 6) for p in ax.patches if p.get_width() < 1)
    assert np.allclose(tops, sorted([30.0, 28.0, 0.8, 0.25, 0.09, 0.04]))
