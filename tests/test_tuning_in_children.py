"""The tuner's work in forked children (threads.Forked, issue 39) gives the figures of
one process bit for bit: IPOPT from the later starts, the plants built before they are
needed, the declared boxes' checks and the structure search's later finalists."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from ribbonopt.control.tuner import tuning as T
from ribbonopt.control.tuner.starts import scan_scenarios, scan_starts, solve_from_starts
from ribbonopt.control.tuner.goal_messages import goal_rows

from conftest import force_loop

# the run keeps the work in one process (conftest.py); these tests fork where a fork is had
pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="no forked children here (not Linux)")


def _design_set(problem):
    loop = force_loop(problem)
    ia, isen, chain, dirs = T._the_loop(problem)
    s = T._setting(problem, loop, ia, isen, chain, dirs)
    return s, T._initial_design_set(s)


def _solved(problem, monkeypatch, fork: bool):
    monkeypatch.setenv("RIBBONOPT_FORK", "1" if fork else "0")
    s, P = _design_set(problem)
    starts = scan_starts(P, scan_scenarios(P.plants, goal_rows(P)), s.variants, n_best=2)
    # a third start far from the scan's: three solves, two of them in children
    starts = starts + [starts[0].with_(delay_s=0.5 * starts[0].delay_s, gains_Ns_per_m=(0.5 * starts[0].gains_Ns_per_m[0],))]
    best, best_z, sols = solve_from_starts(P, starts)
    return best, best_z, sols, P


def test_starts_solved_in_children_give_the_one_process_design_and_scores(fitted_problem, monkeypatch):
    """The best design, its worst case, every IPOPT answer and every score the design set
    kept (which later rounds extend) are those of the starts solved one after the other."""
    got = _solved(fitted_problem, monkeypatch, fork=True)
    want = _solved(fitted_problem, monkeypatch, fork=False)
    assert len(got[2]) == len(want[2]) == 3
    assert got[0] == want[0] and got[1] == want[1]
    assert [(x.params, x.t, x.status, x.evaluations) for x in got[2]] == \
           [(x.params, x.t, x.status, x.evaluations) for x in want[2]]
    kept_got, kept_want = got[3]._evaluations, want[3]._evaluations
    assert set(kept_got) == set(kept_want)
    for k, ev in kept_want.items():
        assert all(np.array_equal(getattr(kept_got[k], f), getattr(ev, f)) for f in ("z", "zeta", "converged"))


def test_the_plants_built_aside_are_the_ones_the_checks_build(fitted_problem, monkeypatch):
    """The held-out and closing-scan plants of the child (_check_plants) are those the
    checks build themselves, array for array."""
    s, P = _design_set(fitted_problem)
    from ribbonopt.threads import Forked

    monkeypatch.setenv("RIBBONOPT_FORK", "1")
    aside = Forked(T._check_plants, s, P).result()
    monkeypatch.setenv("RIBBONOPT_FORK", "0")
    here = T._check_plants(s, P)
    for a, b in ((aside.heldout, here.heldout), (aside.evidence, here.evidence)):
        assert [x.name for x in a.scenarios] == [x.name for x in b.scenarios]
        for pa, pb in zip(a.sampled, b.sampled):
            assert np.array_equal(pa.Ad, pb.Ad) and np.array_equal(pa.G0, pb.G0) and np.array_equal(pa.G1, pb.G1)
        assert np.array_equal(a.bank.poles, b.bank.poles) and np.array_equal(a.open_loop_zeta, b.open_loop_zeta)


@pytest.mark.slow  # two tunings of the shipped set-up A with every check (about a minute each)
def test_the_shipped_tuning_with_children_is_the_one_process_tuning(default_problem, monkeypatch):
    """Set-up A with its declared boxes and every check: tuning.json's record the same,
    field by field (the run times aside)."""
    def record(fork: bool) -> str:
        monkeypatch.setenv("RIBBONOPT_FORK", "1" if fork else "0")
        js = T.tune(default_problem, force_loop(default_problem)).to_json()
        js["solver"] = {k: v for k, v in js["solver"].items() if not k.startswith("time_")}
        return json.dumps(js, sort_keys=True, default=str)

    assert record(True) == record(False)
