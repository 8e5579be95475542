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
    docs/multimode.md: ζ₁ = ζ₂ = ζ₃ = 9.64 % on the design set (to 0.05 pp), the held-out
    scenarios above it, their floors holding."""
    _, res, js, _ = tuned
    wc = js["worst_case"]["per_mode"]
    assert wc[0] >= 0.035 and wc[1] >= 0.02
    for m, want in ((0, 0.0964), (1, 0.0964), (2, 0.0964)):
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
    # the tuned design's own ζ₂ is one of the ε, and there the front offers at least its ζ₁
    # (with the even grid alone, the chord between two points passed under the design)
    d1, d2 = js["pareto"]["design"]["worst_zeta1"], js["pareto"]["design"]["worst_zeta2"]
    at = [p for p in pts if p["epsilon_zeta2"] == pytest.approx(d2, abs=1e-12)]
    assert len(at) == 1 and at[0]["worst_zeta1"] >= d1 - 1e-4
    assert (d / "pareto.md").read_text().count("\n") == len(pts) + 2


@pytest.mark.slow
def test_the_continuous_loop_agrees_with_the_sampled_design(tuned):
    _, _, js, _ = tuned
    """docs/multimode.md: within ζ ω Ts (the sample-and-hold's half sample of lag)."""
    for m in js["continuous_check"]["modes"]:
        w = 2 * np.pi * m["frequency_hz"]
        assert abs(m["zeta_continuous"] - m["zeta_discrete"]) < m["zeta_discrete"] * w * 1e-3


@pytest.mark.slow
def test_a_runner_at_2f1_is_halved_at_the_quarter_points(tuned, tmp_path):
    """Issue 19: running at 2 f₁ on set-up B, the peak reduced by at least 50 % in the
    nonlinear simulation with the exported C controller. docs/multimode.md: at the
    quarter points 10.59 → 4.15 and 9.89 → 4.65 m/s², the midspan 2.66 → 3.75 m/s²
    (to the 0.01 m/s² it prints)."""
    from ribbonopt.cli.main import main

    _, _, _, d = tuned
    rc = main(["simulate", str(ROOT / "problems" / "tub_setup_b_three_modes.toml"), "--load", "run",
               "--controller", str(d / "tuning.json"), "--results", str(tmp_path), "--no-figures", "-q"])
    assert rc == 1  # halved, yet a runner still leaves the bridge above HiVoSS CL2's 1 m/s²: the goal is missed
    js = json.loads((tmp_path / "tub_setup_b_three_modes" / "simulation" / "run" / "simulation.json").read_text())
    assert js["backend"] == "c" and js["runs"]["controlled"]["within_model_range"]
    u, c = (js["runs"][k]["peak_by_sensor_m_per_s2"] for k in ("uncontrolled", "controlled"))
    red = js["reduction_peak_by_sensor_percent"]
    assert red["acc_quarter_left"] >= 50 and red["acc_quarter_right"] >= 50
    assert js["reduction_peak_over_sensors_percent"] >= 50
    for name, before, after in (("acc_midspan", 2.66, 3.75), ("acc_quarter_left", 10.59, 4.15),
                                ("acc_quarter_right", 9.89, 4.65)):
        assert u[name] == pytest.approx(before, abs=0.01) and c[name] == pytest.approx(after, abs=0.01)


@pytest.mark.slow
def test_further_scenarios_keep_the_floors(tuned):
    """docs/multimode.md: of 2000 further scenarios (a separate draw, half groups) none
    puts a mode below its floor; where the continuation does not converge on a pole (it
    stops rather than risk a jump to another root), LAPACK on the exact loop finds every
    pole inside the unit circle and the continuation's among its eigenvalues."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.plant.bank import build_plants
    from ribbonopt.control.checks.final import heldout_scenarios
    from ribbonopt.control.multimode.bank import channel_bank
    from ribbonopt.control.multimode.evaluate import evaluate_multi
    from ribbonopt.control.multimode.full_check import full_check
    from ribbonopt.control.multimode.tuning import _floors
    from ribbonopt.control.plant.scenarios import scenario_space
    from ribbonopt.model.analysis import build_chain

    pr, res, _, _ = tuned
    sp, ctrl = pr.tuning, res.controller
    scs = heldout_scenarios(scenario_space(pr), 2000, sp.seed + 1)
    pl = build_plants(pr, scs, equivalent_loop(pr).equivalent, sp.sample_time_s, chain=build_chain(pr))
    ev = evaluate_multi(channel_bank(pl.sampled, ctrl.W, ctrl.B), ctrl)
    floors = _floors(sp, pl.open_loop_zeta, tuple(m - 1 for m in sp.target_modes), design=False)
    ok = ev.converged.all(axis=1)
    live = np.isfinite(floors)
    assert (ev.zeta[ok][:, live] >= floors[live]).all()
    assert (~ok).sum() <= 5  # docs: 2 on the machine that wrote them
    lost = np.where(~ok)[0]
    if lost.size:
        sub = pl.subset(lost)
        chk = full_check(sub.sampled, ctrl, evaluate_multi(channel_bank(sub.sampled, ctrl.W, ctrl.B), ctrl))
        assert chk.stable and chk.largest_pole_distance < 1e-6
