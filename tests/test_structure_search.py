"""The structure search (issue 38, point 2, and its benchmark): every candidate ranked by
its quick design on one shared design set, the finalists tuned in full, each exactly as
it would be alone; and the adversarial rounds hold the floors to the final checks' slack."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ribbonopt.control.plant.uncertainty import FLOOR_SLACK, _margins
from ribbonopt.control.tuner.structures import StructureRank, finalists_of


def _rank(text, objective, reason=None):
    return StructureRank(text, objective, objective, None, reason, 0.1)


def test_the_finalists_are_the_best_ranked_and_those_within_the_tolerance():
    ranks = {r.structure: r for r in (_rank("a", 0.030), _rank("b", 0.050), _rank("c", 0.0485), _rank("d", 0.049),
                                      _rank("e", None, "no useful design"))}
    # 3 % of 5.0 % is 0.15 pp: c (4.85 %) and d (4.9 %) are in reach, at most two kept
    assert finalists_of(ranks, 0.03, 2) == ("b", "d")
    assert finalists_of(ranks, 0.03, 3) == ("b", "d", "c")
    assert finalists_of(ranks, 0.0, 3) == ("b",)
    assert finalists_of({"e": ranks["e"]}, 0.03, 2) == ()


class _Rows:
    """Two rows of a design set: ζ₁ on the objective rows, the least margin to a floor."""

    def __init__(self, zeta1, floor_margin):
        self.z, self.m = np.asarray(zeta1, float), np.asarray(floor_margin, float)

    def objective_values(self, ev, bank):
        return self.z

    def floor_margins(self, ev, bank):
        return self.m


def test_a_floor_breach_within_the_adversarial_tolerance_is_still_a_violation():
    """ζ₁ may fall the tolerance below the design's worst case, a floor only by the final
    checks' slack: set-up A's search design once failed its corner check by 0.016 pp, a
    breach the old test (margin < −tolerance, 0.05 pp) let stand."""

    class Ev:
        converged = np.ones((3, 2), bool)

    tol, target = 5e-4, 0.03
    P = _Rows([target - 1e-4, target, target], [1.0, -1.6e-4, -0.5 * FLOOR_SLACK])
    m = _margins(P, Ev, None, target, tol)
    assert m[0] > 0  # ζ₁ 0.01 pp short: tolerated
    assert m[1] < 0  # a floor 0.016 pp short: a violation
    assert m[2] > 0  # within the solver's slack: not one


@pytest.mark.slow  # a whole search, then the winner tuned alone: 16 CPU s (the ranking and finalist rules above are the default run's)
def test_the_search_writes_the_winner_exactly_as_tuning_it_alone_gives(default_problem):
    """Two structures over a reduced design set with ±20 ms declared: both ranked, the
    finalist(s) tuned in full, and the chosen design (params, worst case, design set)
    identical to the one structure's own tuning."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.tuner.tuning import tune

    sp = dataclasses.replace(default_problem.tuning, extra_loop_delay_s=(-0.02, 0.02), random_scenarios=2,
                             adversarial_rounds=1, structure=("first_order", "second_order"))
    pr = dataclasses.replace(default_problem, tuning=sp)
    loop = equivalent_loop(pr).equivalent
    r = tune(pr, loop, compare_nominal=False, certify=False)
    rows = {x["structure"]: x for x in r.structure_search}
    assert list(rows) == ["first_order", "second_order"]
    chosen = next(x for x in rows.values() if x["chosen"])
    assert chosen["tuned_in_full"] and chosen["ranking_objective"] >= max(
        x["ranking_objective"] for x in rows.values() if x["feasible"]) * (1 - 0.05)
    alone = tune(dataclasses.replace(pr, tuning=dataclasses.replace(sp, structure=(chosen["structure"],))), loop,
                 compare_nominal=False, certify=False)
    assert alone.params == r.params and alone.worst_case_zeta1 == r.worst_case_zeta1
    assert alone.scenario_names == r.scenario_names
    for x in rows.values():  # a structure not tuned in full shows its ranking, not a worst case
        if not x.get("tuned_in_full"):
            assert x["worst_case_zeta1"] is None and x["ranking_worst_case_zeta1"] is not None
    assert rows["second_order"]["c_cost"]["sections"] == 2 and rows["first_order"]["c_cost"]["sections"] == 1
    js = r.to_json()
    assert [x["structure"] for x in js["structure_search"]] == ["first_order", "second_order"]
    assert js["filter"].get("lowpass_kind", "first_order") == chosen["structure"]


def test_the_design_report_shows_a_ranked_structure_as_not_a_finalist():
    from ribbonopt.report.design_report import _structure_search_table

    rows = [{"structure": "butterworth3", "feasible": True, "tuned_in_full": False, "worst_case_zeta1": None,
             "ranking_worst_case_zeta1": 0.0321, "c_cost": {"operations": 22, "bytes": 76}, "time_s": 1.2},
            {"structure": "second_order", "feasible": True, "tuned_in_full": True, "worst_case_zeta1": 0.0401,
             "ranking_worst_case_zeta1": 0.0452, "extra_delay_margin_ms": 21.6, "less_delay_margin_ms": 6.0,
             "gain_up_margin": 1.4, "c_cost": {"operations": 22, "bytes": 76}, "time_s": 9.0, "checks_hold": True,
             "chosen": True}]
    html = _structure_search_table(rows)
    assert "not a finalist" in html and "3.21 %" in html and "4.01 %" in html and "4.52 %" in html


#: docs/control.md, "The shipped set-up A with the structure search": the chosen structure
#: and its worst-case ζ₁ (%) over the design set (`robustness_tradeoff --shipped-search`).
SHIPPED_SEARCH = {"structure": "first_order+bandpass@1.332hz", "worst": 2.41}


@pytest.mark.slow  # the search on the shipped set-up A with its certificates (minutes)
def test_the_shipped_search_design_keeps_every_floor_and_bears_20_ms_and_1_3():
    """Issue 38's must-show on set-up A with all its declared uncertainty: every mode above
    its floor at every corner, vertex and held-out draw (LAPACK path), each mode's delay
    and gain margin ≥ 20 ms / ×1.3 where LAPACK puts its floor crossing (1 ms / 3 %), and
    the figure docs/control.md quotes."""
    from margin_lapack import assert_margins_where_lapack_crosses

    from ribbonopt.report.robustness_tradeoff import shipped_search

    res = shipped_search()
    unc = res.uncertainty
    assert unc["box_check"]["all_floors_hold"] and unc["plant_check"]["all_floors_hold"] and res.heldout_ok
    ho = res.heldout  # the held-out draws by LAPACK: every pole inside the unit circle, every mode damped
    assert ho.spectral_radius.max() < 1 and ho.max_mismatch < 1e-6 and ho.zeta.min() > 0
    assert assert_margins_where_lapack_crosses(res, 0.020, 1.3) >= 2
    assert res.params.structure == SHIPPED_SEARCH["structure"]
    assert round(100 * res.worst_case_zeta1, 2) == SHIPPED_SEARCH["worst"]
    assert res.binding()[0].startswith("mode 1: worst-case ζ1")


def test_the_tune_summary_names_each_structure_as_ranked_tuned_or_without_design():
    from ribbonopt.cli.tune_cmd import structure_lines

    rows = [{"structure": "butterworth3", "feasible": False, "reason": "spillover"},
            {"structure": "butterworth4", "feasible": True, "worst_case_zeta1": None, "ranking_worst_case_zeta1": 0.0372,
             "c_cost": {"operations": 31}},
            {"structure": "first_order+bandpass@1", "feasible": True, "worst_case_zeta1": 0.0241,
             "c_cost": {"operations": 22}, "chosen": True}]
    lines = structure_lines(rows)
    assert "no useful design" in lines[0]
    assert "ranked at ζ₁ 3.72 %" in lines[1] and "not a finalist" in lines[1]
    assert "worst case ζ₁ 2.41 %" in lines[2] and "(chosen)" in lines[2]
