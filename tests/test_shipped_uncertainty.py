"""The shipped problems declare their uncertainty (issue 38, point 3), and docs/control.md's
"The shipped problems' declared uncertainty" quotes what the default tune designs for it
(slow: a full tune of set-ups A and B, about a minute each)."""

from __future__ import annotations

import numpy as np
import pytest

import ribbonopt as ro
from conftest import PROBLEMS, undeclared_text
from margin_lapack import assert_margins_where_lapack_crosses

pytestmark = pytest.mark.slow

#: docs/control.md's table: worst-case ζ₁ (%), empty deck nominal (%), the box-of-plants
#: check's worst ζ₁ (%) and least margin to a floor (pp), the margins (ms, factor) and
#: their binding modes, and whether every floor held
DOCUMENTED = {"tub_setup_a.toml": dict(worst=0.89, nominal=1.71, plant_worst=0.85, holds=True,
                                       margins=(42.9, 7, 2.18, 3), variant="velocity"),
              "tub_setup_b.toml": dict(worst=3.57, nominal=7.07, plant_worst=3.50, holds=True,
                                       margins=(39.9, 7, 2.40, 3), variant="velocity")}


def test_the_shipped_ranges_are_declared_with_their_reasons():
    for name, rng in (("tub_setup_a.toml", ((300e3, 432e3), (4.95e6, 11.3e6))),
                      ("tub_setup_b.toml", ((257e3, 315e3), (4.17e6, 10.3e6)))):
        t = ro.load_problem(PROBLEMS / name).tuning
        assert t.extra_loop_delay_s == (-0.005, 0.02) and t.actuator_gain_range == (0.7, 1.3)
        assert (t.prestress_range_N, t.bearing_stiffness_range_N_per_m) == rng
        text = (PROBLEMS / name).read_text(encoding="utf-8")
        assert "assumed, not measured" in text and "identified" in text  # each range says why
        assert "[tuning]" not in undeclared_text(PROBLEMS / name) or name == "tub_setup_b.toml"


@pytest.mark.parametrize("name", sorted(DOCUMENTED))
def test_the_default_tune_designs_for_the_declared_box(name):
    doc = DOCUMENTED[name]
    res = ro.tune(ro.load_problem(PROBLEMS / name))
    assert res.params.variant == doc["variant"]
    assert round(100 * res.worst_case_zeta1, 2) == doc["worst"]
    assert round(100 * res.nominal_zeta1, 2) == doc["nominal"]
    unc = res.uncertainty
    assert unc["box_check"]["all_floors_hold"]
    pc = unc["plant_check"]
    assert pc["all_floors_hold"] == doc["holds"] == res.heldout_ok
    if doc["holds"]:
        assert round(100 * pc["worst_zeta1"], 2) == doc["plant_worst"]
    else:
        assert round(100 * pc["min_margin_other_modes"], 3) == doc["plant_least_pp"]
    tol = res.margins.tolerated()
    assert (round(1e3 * tol["extra_delay_s"]["value"], 1), tol["extra_delay_s"]["mode"],
            round(tol["gain_up"]["value"], 2), tol["gain_up"]["mode"]) == doc["margins"]
    # issue 38's must-show: every mode bears +20 ms and gain × 1.3, where LAPACK says (1 ms, 3 %)
    assert assert_margins_where_lapack_crosses(res, 0.020, 1.3) >= 2
    if name == "tub_setup_a.toml":  # what binds: mode 5 on its design floor at +20 ms, gain × 1.3
        m = res.zeta[:, 4] - res.design_floors[4]
        i = int(np.argmin(m))
        assert abs(m[i]) < 1e-6 and res.scenario_names[i].endswith("@ +20 ms, gain ×1.3")
