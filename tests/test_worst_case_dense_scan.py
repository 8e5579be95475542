"""The reported worst case is the worst of the declared space (issue 16, slow): a dense
scan (centres every 0.25 m × group lengths × every head-count) finds no scenario more
than 0.05 pp (the adversary's tolerance) below it, on set-ups A and B as fitted (their
declared uncertainty left out: the scan is of the scenario space, on the model's loop)."""

from __future__ import annotations

import numpy as np
import pytest

import ribbonopt as ro
from conftest import ROOT, undeclared_text
from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.loop.closed_loop import closed_loop
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.plant.scenarios import group_scenario, scenario_space
from ribbonopt.control.loop.directions import loop_directions as _directions
from ribbonopt.model.analysis import build_chain

pytestmark = pytest.mark.slow


def _dense_scan(problem, space):
    L = space.deck_length_m
    lo, hi = space.mass_range_kg
    seen, out = set(), []
    for n in range(1, space.max_count_admissible + 1):
        w0 = space.min_width_m(n)
        for w in sorted({w0, w0 + 1.0, w0 + 2.0, max(w0, L / 2), L}):
            for c in np.arange(0.0, L + 1e-9, 0.25):
                for m in ((lo, hi) if w == w0 else (hi,)):
                    sc = group_scenario(space, n, m, float(c), float(w))
                    if (sc.masses_kg, sc.positions_m) not in seen:
                        seen.add((sc.masses_kg, sc.positions_m))
                        out.append(sc)
    return out


#: what docs/control.md and docs/example-setup-b.md quote (%): reported worst case, the
#: closing scan's worst, the held-out worst
DOCUMENTED = {"tub_setup_a.toml": (4.76, 4.77, 5.12), "tub_setup_b.toml": (6.77, 6.77, 7.17)}
#: docs/control.md's margins: extra and less delay (ms), gain factor up, the binding mode
MARGINS = {"tub_setup_a.toml": (1.7, 5.0, 1.08, 6), "tub_setup_b.toml": (2.8, 5.5, 1.17, 5)}


@pytest.mark.parametrize("name", ["tub_setup_a.toml", "tub_setup_b.toml"])
def test_no_scenario_of_the_declared_space_is_worse_than_reported(name, tmp_path):
    f = tmp_path / name
    f.write_text(undeclared_text(ROOT / "problems" / name), encoding="utf-8")
    problem = ro.load_problem(f)
    res = ro.tune(problem)
    assert res.heldout_ok and res.evidence["shortfall_pp"] == 0
    assert (round(100 * res.worst_case_zeta1, 2), round(100 * res.evidence["worst_zeta1"], 2),
            round(100 * float(res.heldout.zeta[:, 0].min()), 2)) == DOCUMENTED[name]
    tol = res.margins.to_json()["tolerated"]
    assert (round(tol["extra_delay_ms"], 1), round(tol["less_delay_ms"], 1), round(tol["gain_up_factor"], 2),
            tol["extra_delay_binding"]["mode"]) == MARGINS[name]
    space = scenario_space(problem)
    scs = _dense_scan(problem, space)
    chain = build_chain(problem)
    dirs = _directions(problem, chain, 0, 0)
    worst, where = np.inf, None
    for i in range(0, len(scs), 400):  # in blocks: a bank of every scenario at once is large
        part = scs[i:i + 400]
        pl = build_plants(problem, part, equivalent_loop(problem).equivalent, problem.tuning.sample_time_s,
                          chain=chain, directions=dirs)
        ev = evaluate(pl.bank, res.params)
        zeta1 = np.array(ev.zeta[:, 0], float)
        # where a continuation gave up (it stops rather than risk a jump to another root;
        # which rows do moves with the rounding of the BLAS build and its thread count), the
        # loop's eigenvalues say it is stable, and mode 1 is the eigenvalue nearest the
        # continuation's last estimate of it
        for k in np.nonzero(~ev.converged.all(axis=1))[0]:
            lam = np.linalg.eigvals(closed_loop(pl.sampled[k], res.params, (0,)).A)
            assert np.abs(lam).max() < 1, part[k].name
            if not ev.converged[k, 0]:
                z1 = lam[np.argmin(np.abs(lam - ev.z[k, 0]))]
                s1 = np.log(z1) / problem.tuning.sample_time_s
                zeta1[k] = -s1.real / abs(s1)
        j = int(np.argmin(zeta1))
        if zeta1[j] < worst:
            worst, where = float(zeta1[j]), part[j].name
    print(f"{name}: {len(scs)} scenarios, worst ζ1 {100 * worst:.3f} % ({where}); reported {100 * res.worst_case_zeta1:.3f} %")
    assert len(scs) > 2000
    assert worst >= res.worst_case_zeta1 - problem.tuning.adversarial_tolerance
