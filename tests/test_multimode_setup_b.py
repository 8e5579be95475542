"""What docs/multimode.md claims of set-up B with target modes 1, 2, 3, at the precision
it states (the shipped problem, the full tuning: slow)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.stages.tune import write_tuning

    pr = load_problem(ROOT / "problems" / "tub_setup_b_three_modes.toml")
    d = tmp_path_factory.mktemp("three_modes")
    res, js = write_tuning(pr, d, figures=False)
    return pr, res, json.loads(json.dumps(js)), d


@pytest.mark.slow
def test_the_issue_s_goal_worst_zeta2_2_with_zeta1_3_5(tuned):
    """Issue 19: worst-case ζ₂ ≥ 2 % with worst-case ζ₁ ≥ 3.5 % over the declared space;
    docs/multimode.md: ζ₁ 5.90 %, ζ₂ 7.13 %, ζ₃ 5.90 % on the design set (to 0.05 pp), the
    held-out scenarios above it, their floors holding."""
    _, res, js, _ = tuned
    wc = js["worst_case"]["per_mode"]
    assert wc[0] >= 0.035 and wc[1] >= 0.02
    for m, want in ((0, 0.0590), (1, 0.0713), (2, 0.0590)):
        assert wc[m] == pytest.approx(want, abs=0.0005)
    ho = js["heldout"]
    assert ho["floors_hold"] and ho["all_converged"] and ho["worst_objective"] >= js["worst_case"]["objective"] - 5e-4
    assert js["full_eigenvalue_check"]["stable"] and js["full_eigenvalue_check"]["largest_pole_distance"] < 1e-7
    assert not js["certificate"]["certified"] and js["certificate"]["certified_sector"] < 0.01


@pytest.mark.slow
def test_the_pareto_table_is_written_and_monotone(tuned):
    _, res, js, d = tuned
    pts = js["pareto"]["points"]
    z1 = np.array([p["worst_zeta1"] for p in pts])
    z2 = np.array([p["worst_zeta2"] for p in pts])
    assert np.all(np.diff(z2) > 0) and np.all(np.diff(z1) <= 1e-4)
    # every point a design that keeps its constraints (swept upwards only, two of five
    # inner points were left inadmissible on this problem)
    assert all(p["feasible"] for p in pts)
    assert (d / "pareto.md").read_text().count("\n") == len(pts) + 2


@pytest.mark.slow
def test_the_continuous_loop_agrees_with_the_sampled_design(tuned):
    _, _, js, _ = tuned
    """docs/multimode.md: within ζ ω Ts (the sample-and-hold's half sample of lag)."""
    for m in js["continuous_check"]["modes"]:
        w = 2 * np.pi * m["frequency_hz"]
        assert abs(m["zeta_continuous"] - m["zeta_discrete"]) < m["zeta_discrete"] * w * 1e-3
