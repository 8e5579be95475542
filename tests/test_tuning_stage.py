"""The tuning stage on the default problem: optimum against an exhaustive grid,
held-out scenarios, robust against nominal, infeasible requests."""

import dataclasses
import json

import numpy as np
import pytest

from conftest import PROBLEMS, undeclared_text
from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.cli.main import main
from ribbonopt.control.loop.evaluate import evaluate_batch
from ribbonopt.control.tuner.nlp import force_amplitude_N
from ribbonopt.control.tuner.tuning import tune
from ribbonopt.errors import DesignGoalError

LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.002)  # a reduced force loop like the default muscles'


@pytest.fixture(scope="module")
def result(fitted_problem):
    """The default problem as fitted (nothing declared): the mechanics and docs/control.md's
    figures of the model alone; the shipped box's design is tests/test_shipped_uncertainty.py's."""
    return tune(fitted_problem, LOOP)


@pytest.mark.slow  # 2 min: 576 designs on every scenario; the benchmark makes the same comparison
def test_optimum_beats_exhaustive_grid(result):
    p, pl = result.params, result.plants
    live = pl.bank.coupled.copy()
    live[:, 0] = False
    w1 = 2 * np.pi * pl.open_loop_hz[:, 0]
    sp = result.params
    G, D, L = np.meshgrid(np.linspace(500, 15000, 12), np.linspace(0.0, 0.4, 12), np.geomspace(1.0, 30.0, 4))
    best = -np.inf
    for chunk in np.array_split(np.arange(G.size), 12):
        ev = evaluate_batch(pl.bank, p, G.ravel()[chunk], D.ravel()[chunk], L.ravel()[chunk])
        marg = np.where(live[None], ev.zeta - result.design_floors[None, None, :], np.inf).min(axis=(1, 2))
        for i, c in enumerate(chunk):
            q = sp.with_(gains_Ns_per_m=(G.ravel()[c],), delay_s=D.ravel()[c], lowpass_hz=L.ravel()[c])
            force_ok = np.max(force_amplitude_N(q, w1, 1.0)) <= result.force_available_N
            if ev.converged[i].all() and marg[i] >= 0 and force_ok:
                best = max(best, float(ev.zeta[i, :, 0].min()))
    assert np.isfinite(best)
    assert result.worst_case_zeta1 >= best - 0.0005


def test_constraints_hold_on_heldout_scenarios(result):
    assert result.heldout is not None and result.heldout.zeta.shape[0] == 200
    assert result.heldout_ok
    assert np.all(result.heldout.spectral_radius < 1)
    assert result.heldout.max_mismatch < 1e-6  # every tracked pole is a LAPACK eigenvalue
    assert result.design_check.max_mismatch < 1e-6


def test_design_adds_real_damping_within_force_limit(result):
    assert result.worst_case_zeta1 > 10 * result.open_loop_zeta1
    assert result.force_amplitude_N <= result.force_available_N * (1 + 1e-6)
    assert result.min_other_zeta >= result.floors[1:].min() - 1e-7


def test_robust_beats_nominal_tuning(result):
    ns = result.nominal_score
    assert result.nominal_design is not None
    # the empty-bridge design is better on the empty bridge …
    # … but on the scenario set it either breaks a constraint or, scaled down until it
    # does not, gives less worst-case damping than the robust design
    assert (not ns["meets_constraints"]) or ns["worst_case_zeta1"] < result.worst_case_zeta1
    assert ns["feasible_worst_case_zeta1"] < result.worst_case_zeta1


def test_certificate_is_reported(result):
    c = result.certificate
    # the linear loop is stable, so some sector [0, k] with k > 0 is certified (0 would mean the LMI failed)
    assert c is not None and c.certified_sector > 0
    assert c.certified == (c.certified_sector >= 1.0)
    assert c.certified_sector <= c.frequency_check_sector * (1 + 1e-9)  # the LMI is never optimistic


def _lapack_zeta(result, s: int, mode: int, shift_samples: int):
    from ribbonopt.control.checks.certify import verify_design

    p = result.params
    v = verify_design([result.plants.sampled[s]], p.with_(delay_s=p.delay_s + shift_samples * p.sample_time_s))
    assert v.max_mismatch < 1e-6  # the continued pole is an eigenvalue of the full loop
    return float(v.zeta[0, mode]), float(v.spectral_radius[0])


def test_delay_margins_are_where_the_eigenvalues_cross_the_floors(result):
    """Per mode, the worst scenario's reported extra delay to its floor (and to zero) lies
    between two whole-sample shifts, 1 ms apart, at which the closed loop's LAPACK
    eigenvalues put that mode above and below the floor (and inside and outside the unit
    circle)."""
    m = result.margins
    Ts = result.params.sample_time_s
    checked = 0
    for j in range(1, m.floors.size):
        for arr, level in ((m.extra_delay_to_floor_s, m.floors[j]), (m.extra_delay_to_zero_s, 0.0)):
            if not np.isfinite(arr[:, j]).any():
                continue
            s = int(np.argmin(arr[:, j]))
            d = float(arr[s, j]) / Ts
            lo, hi = int(np.floor(d)), int(np.floor(d)) + 1
            z_lo, r_lo = _lapack_zeta(result, s, j, lo)
            z_hi, r_hi = _lapack_zeta(result, s, j, hi)
            assert z_lo >= level - 1e-9 and z_hi < level + 1e-9, (j, s, d)
            if level == 0.0:
                assert r_hi > 1.0
            checked += 1
    assert checked >= 6


def test_gain_margin_is_where_the_eigenvalues_cross_the_floor(result):
    from ribbonopt.control.checks.certify import verify_design

    m, p = result.margins, result.params
    s, j = np.unravel_index(int(np.argmin(m.gain_up_to_floor)), m.gain_up_to_floor.shape)
    k = float(m.gain_up_to_floor[s, j])
    g = p.gains_Ns_per_m[0]
    z = [float(verify_design([result.plants.sampled[s]], p.with_(gains_Ns_per_m=(g * f,))).zeta[0, j])
         for f in (k / 1.03, k * 1.03)]  # the scan's points are 3 % apart
    assert z[0] >= m.floors[j] - 1e-9 and z[1] < m.floors[j] + 1e-9


def test_nyquist_margins_are_the_eigenvalue_margins(result):
    """The Bode/Nyquist margins of the empty deck's and the worst scenario's loop are the
    first crossings of the eigenvalue scans: the gain margin within the scan's 3 %
    interpolation (measured 0.01 %), the delay margins within 1 ms."""
    m = result.margins
    names = list(m.scenario_names)
    assert result.loop_margins
    for label, lm in result.loop_margins.items():
        s = names.index(label.removeprefix("worst: "))
        assert lm.gain_margin_up == pytest.approx(np.min(m.gain_up_to_zero[s]), rel=0.01)
        assert abs(lm.min_delay_margin_s - np.min(m.extra_delay_to_zero_s[s])) < 1e-3
        if np.isfinite(np.min(m.less_delay_to_zero_s[s])):
            assert abs(lm.min_less_delay_margin_s - np.min(m.less_delay_to_zero_s[s])) < 1e-3


def test_margins_name_what_binds(result, fitted_problem):
    """The default design's tolerance is reported with the mode and scenario that bind it;
    where it is short of ±20 ms or ±30 % (issue: robustness), that is what the report says."""
    from ribbonopt.control.controller import tuning_document

    tol = tuning_document(fitted_problem, result)["margins"]["tolerated"]
    for key, bind in (("extra_delay_ms", "extra_delay_binding"), ("less_delay_ms", "less_delay_binding"),
                      ("gain_up_factor", "gain_up_binding")):
        if tol[key] is not None:
            assert tol[bind]["mode"] in range(1, 8) and tol[bind]["scenario"] in result.scenario_names
    m = result.margins
    assert tol["extra_delay_ms"] == pytest.approx(1e3 * m.extra_delay_to_floor_s.min())
    assert tol["gain_up_factor"] == pytest.approx(m.gain_up_to_floor.min())


def test_force_range_too_small_is_a_clear_failure(default_problem):
    acts = tuple(dataclasses.replace(a, pretension_N=61.0) for a in default_problem.actuators)  # 1 N of range
    prob = dataclasses.replace(default_problem, actuators=acts)
    with pytest.raises(DesignGoalError, match="force"):
        tune(prob, LOOP, compare_nominal=False, certify=False)


def _write(tmp_path, old, new):
    text = undeclared_text(PROBLEMS / "tub_setup_a.toml")
    if "[tuning]" not in text:
        text += "\n[tuning]\n"
    f = tmp_path / "p.toml"
    f.write_text(text.replace(old, new, 1))
    return f


def test_contradictory_bounds_exit_1(tmp_path, capsys):
    f = _write(tmp_path, "[tuning]\n", "[tuning]\ndelay_bounds_s = [0.3, 0.1]\n")
    assert main(["tune", str(f), "--results", str(tmp_path / "out"), "--no-figures"]) == 1
    err = capsys.readouterr().err
    assert "delay_bounds_s" in err and "lower > upper" in err and "Traceback" not in err


def test_tune_cli_json(tmp_path, capsys, fitted_problem):
    # the model as fitted: the shipped box's tune is test_tune_progress.py's (fast) and
    # test_shipped_uncertainty.py's (slow), and costs twice the time
    rc = main(["tune", fitted_problem.source_file, "--json", "--results", str(tmp_path), "--no-certify"])
    assert rc == 0
    js = json.loads(capsys.readouterr().out)
    for k in ("gain_Ns_per_m", "delay_s", "filter", "worst_case_zeta1", "nominal_zeta1", "open_loop_zeta1",
              "min_other_zeta", "worst_scenario", "certified_sector"):
        assert k in js
    assert js["worst_case_zeta1"] > 0.02 and js["open_loop_zeta1"] == pytest.approx(0.0022, rel=1e-6)
    assert abs(js["continuous_check"]["zeta1_continuous"] - js["nominal_zeta1"]) < 2e-3
    for f in ("tuning.json", "tuning_plane.png", "root_locus.png", "damping_per_mode.png"):
        assert (tmp_path / "tub_setup_a" / f).exists()


def test_incremental_evaluation_equals_a_fresh_one(result, fitted_problem):
    """Scores are kept per design and extended to appended scenarios only: the result
    must be the continuation on the whole set."""
    from ribbonopt.control.loop.evaluate import evaluate
    from ribbonopt.control.tuner.design_set import DesignSet

    pl = result.plants
    first = dataclasses.replace(pl, bank=pl.bank.subset(np.arange(len(pl.bank) - 3)))
    P = DesignSet(fitted_problem.tuning, first, result.design_floors, np.ones(len(pl.bank)), 1.0)
    part = P.evaluation(result.params)
    P = P.grown(pl, P.floors)  # a new set, the scores seen so far carried over
    whole = P.evaluation(result.params)
    assert len(part.z) == len(pl.bank) - 3 and len(whole.z) == len(pl.bank)
    np.testing.assert_array_equal(whole.z[: len(part.z)], part.z)
    np.testing.assert_allclose(whole.z, evaluate(pl.bank, result.params).z, rtol=0, atol=1e-13)


def test_the_root_locus_runs_through_the_design_in_every_scenario_it_shows(result):
    """The figure's data: at gain 0 the open-loop poles, at the design gain the poles the
    tuning reports for those scenarios (and LAPACK finds), across the empty deck, the
    worst scenario and the ones whose other modes bind."""
    from ribbonopt.control.checks.certify import verify_design
    from ribbonopt.control.loop.closed_loop import z_to_s
    from ribbonopt.report.tuning_figures import locus_scenarios, root_locus_data

    rows = locus_scenarios(result)
    assert rows[0] == 0 and int(np.argmin(result.zeta[:, 0])) in rows and len(set(rows)) == len(rows) >= 2
    factors, s = root_locus_data(result, rows, n=31)
    assert factors[20] == pytest.approx(1.0)
    zeta = -s.real / np.abs(s)
    np.testing.assert_allclose(zeta[20], result.zeta[rows], atol=1e-6)
    lap = verify_design([result.plants.sampled[i] for i in rows], result.params, (0,))
    np.testing.assert_allclose(zeta[20], lap.zeta, atol=1e-6)
    ol = z_to_s(result.plants.bank.structural_z[rows], result.params.sample_time_s)
    np.testing.assert_allclose(s[0], ol, rtol=1e-9)
