"""What docs/multimode.md claims of set-up B with target modes 1, 2, 3 designed over the
declared loop box (±10 ms of loop delay, actuator gain ×0.8 … 1.2) with the new filter
structures (issue 38's must-show: every target mode ≥ 5 %), at the precision it states:
the shipped problem, the full tuning, its export re-verified at every corner and its C
code against the twin (slow)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "tub_setup_b_three_modes_box.toml"
#: the adversarial tolerance (0.05 pp): what a scenario outside the design set may lose
TOLERANCE = 5e-4


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.stages.tune import write_tuning

    pr = load_problem(PROBLEM)
    d = tmp_path_factory.mktemp("three_modes_box")
    res, js = write_tuning(pr, d, figures=False)
    return pr, res, json.loads(json.dumps(js)), d


def _doc() -> str:
    text = (ROOT / "docs" / "multimode.md").read_text(encoding="utf-8")
    return text[text.index("**Set-up B, modes 1, 2 and 3, ±10 ms"):]


@pytest.mark.slow
def test_every_target_mode_keeps_5_percent_over_the_box(tuned):
    pr, res, js, _ = tuned
    sp = pr.tuning
    assert sp.extra_loop_delay_s == (-0.010, 0.010) and sp.actuator_gain_range == (0.8, 1.2)
    assert all(c.stages or c.lowpass_kind != "first_order" for c in res.controller.channels)
    wc = js["worst_case"]["per_mode"]
    assert min(wc[:3]) >= 0.05
    # the design set holds the box's corners (the empty deck at each, and what the rounds added)
    assert {(int(k), float(g)) for k, g in res.corners} >= {(-10, 0.8), (10, 1.2), (-10, 1.2), (10, 0.8)}
    box = js["uncertainty"]["box_check"]
    assert box["all_floors_hold"] and box["all_converged"] and box["worst_objective"] >= 0.05 - TOLERANCE
    assert box["lapack"]["stable"] and box["lapack"]["largest_pole_distance"] < 1e-7
    ho = js["heldout"]
    assert ho["at_random_corners"] and ho["floors_hold"] and ho["all_converged"]
    assert ho["worst_objective"] >= 0.05 - TOLERANCE
    # LAPACK on the held-out rows with the least margin agrees with the continuation
    assert ho["lapack"]["stable"] and ho["lapack"]["largest_pole_distance"] < 1e-7
    assert ho["lapack"]["zeta_difference"] < 1e-6
    full = js["full_eigenvalue_check"]
    assert full["stable"] and full["largest_pole_distance"] < 1e-7 and full["zeta_difference"] < 1e-6


@pytest.mark.slow
def test_the_documented_figures_are_the_tuning_s(tuned):
    _, _, js, _ = tuned
    doc = _doc()
    nums = [float(x) for x in re.findall(r"ζ₁ ([0-9.]+) %,\s+ζ₂ ([0-9.]+) %,\s+ζ₃ ([0-9.]+) %", doc)[0]]
    for got, want in zip(js["worst_case"]["per_mode"][:3], nums):
        assert 100 * got == pytest.approx(want, abs=0.05)
    ho = float(re.search(r"held-out[^:]*:\s+worst target-mode ζ ([0-9.]+) %", doc).group(1))
    assert 100 * js["heldout"]["worst_objective"] == pytest.approx(ho, abs=0.05)
    box = float(re.search(r"box's product[^:]*:\s+worst target-mode ζ ([0-9.]+) %", doc).group(1))
    assert 100 * js["uncertainty"]["box_check"]["worst_objective"] == pytest.approx(box, abs=0.05)


@pytest.mark.slow
def test_the_export_is_re_verified_at_every_corner_and_its_c_equals_the_twin(tuned):
    from test_multimode_export import _compare

    from ribbonopt.codegen.build import compile_shared
    from ribbonopt.codegen.export import export_controller
    from ribbonopt.codegen.verify import load_verified_controller

    pr, _, js, d = tuned
    choice, sha = load_verified_controller(pr, d / "tuning.json")
    assert any("extra_delay_samples" in s for s in js["design_scenarios"])
    pkg = export_controller(pr, choice, sha)
    assert pkg.config.n_sos >= 1
    _compare(pr, pkg, compile_shared(pkg.files), 20_000)
