"""The tuning's progress: every stage it announces is in its plan, in order (issue 18)."""

from __future__ import annotations

import re
from dataclasses import replace

import pytest

from conftest import force_loop
from ribbonopt.control.tuner.progress import StageCounter, stage_plan
from ribbonopt.control.tuner.tuning import tune
from ribbonopt.stages.tune import tuning_plan


def test_the_counter_follows_repeats_and_jumps_over_rounds_not_needed(fitted_problem):
    plan = stage_plan(replace(fitted_problem.tuning, adversarial_rounds=3), certify=True, compare_nominal=False)
    c = StageCounter(plan)
    seen = [c(s)[0] for s in ("scenarios", "scan", "optimise", "adversarial search (round 1)", "optimise",
                              "certificates", "closing scan of the scenario space", "delay and gain margins")]
    # the rounds 2 and 3 were not needed: certificates jumps over their four stages
    assert seen == [1, 2, 3, 4, 5, 10, 11, 12] and c("delay and gain margins") == (12, len(plan)) == (12, 12)


def test_a_tuning_announces_only_planned_stages_in_plan_order(default_problem):
    said = []
    tune(default_problem, force_loop(default_problem), compare_nominal=False, certify=False,
         progress=said.append)
    c = StageCounter(stage_plan(default_problem.tuning, certify=False, compare_nominal=False))
    # "<stage>: <detail>" says where inside the current stage it is (which of the scan's
    # designs, which start, which IPOPT evaluation): it must not move the counter
    details = [s for s in said if ":" in s]
    opt = [d for d in details if d.startswith("optimise: ")]
    scan = [d for d in details if d.startswith("scan: ")]
    assert opt and all(d.startswith("optimise: start ") and ", IPOPT evaluation " in d for d in opt)
    assert len(opt) + len(scan) == len(details)
    # the scan counts its designs up to the most it plans, then re-ranks the best
    counts = [re.match(r"scan: designs (\d+)–(\d+) of at most (\d+) on \d+ scenarios$", d) for d in scan[:-1]]
    assert counts and all(counts)
    firsts, lasts, planned = ([int(m[j]) for m in counts] for j in (1, 2, 3))
    assert firsts[0] == 1 and all(f == prev + 1 for f, prev in zip(firsts[1:], lasts))
    assert len(set(planned)) == 1 and lasts[-1] <= planned[0]
    assert re.match(rf"scan: the best \d+ of {lasts[-1]} on all \d+ design scenarios$", scan[-1])
    stages = [s for s in said if ":" not in s]
    idx = []
    for s in said:
        k = c(s)[0]
        if ":" not in s:
            idx.append(k)
        else:
            assert c.plan[k - 1] == s.split(":")[0]  # a detail of the stage that runs
    assert all(s in c.plan for s in stages)
    assert idx == sorted(idx) and len(set(idx)) == len(idx)  # each stage found, strictly forward
    assert stages[:2] == ["scenarios", "scan"]


def test_the_stage_plan_names_the_write_stage_around_the_tuner(default_problem, fitted_problem):
    plan = tuning_plan(default_problem, figures=True, certify=True)
    assert plan[0] == "force loop of the muscles" and plan[-2:] == ("continuous-time check", "figures")
    assert "every corner of the declared uncertainty" in plan  # the shipped default declares a box
    assert "every corner of the declared uncertainty" not in tuning_plan(fitted_problem)  # nothing declared


def test_the_estimate_weighs_each_stage_and_forgets_the_rounds_not_run(default_problem):
    """A stage's share is its time on the default problem; the certificates grow with the
    held-out count; rounds jumped over are taken out of the work, not counted as done."""
    from ribbonopt.control.tuner.progress import STAGE_SECONDS, remaining_estimate_s, stage_weights

    plan = tuning_plan(default_problem)
    w = stage_weights(plan, default_problem)
    assert len(w) == len(plan) and min(w) > 0
    more = replace(default_problem, tuning=replace(default_problem.tuning, heldout_scenarios=400))
    i = plan.index("certificates")
    assert stage_weights(plan, more)[i] > w[i]
    c = StageCounter(plan, w)
    for s in ("force loop of the muscles", "scenarios", "scan", "nominal comparison", "optimise",
              "adversarial search (round 1)"):
        c(s)
    done, total = c.done_weight, c.total_weight
    assert done == pytest.approx(sum(w[:5])) and total == pytest.approx(sum(w))
    c("certificates")  # rounds 2 … 6 and round 1's optimise were not needed
    skipped = sum(w[plan.index("adversarial search (round 1)") + 1:i])
    assert c.total_weight == pytest.approx(sum(w) - skipped)
    assert c.done_weight == pytest.approx(done + STAGE_SECONDS["adversarial search"])
    assert remaining_estimate_s(10.0, 0.05 * total, total) is None  # too early to say
    assert remaining_estimate_s(10.0, 0.25 * total, total) == pytest.approx(30.0)
