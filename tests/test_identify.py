"""Identification: stiffness from frequencies, damping from decay records, bad records."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ribbonopt.identify.frequencies import ParameterSensitivity, fit_frequencies
from ribbonopt.identify.records import clean_record, read_record
from ribbonopt.identify.survey import analyse_record
from ribbonopt.labdata.release import add_noise, synthetic_decay
from ribbonopt.model.analysis import build_chain
from ribbonopt.model.chain import nominal_parameters

MID = 1  # channel index of the midspan record


@pytest.fixture(scope="module")
def decay(default_problem):
    return synthetic_decay(default_problem)  # 60 s, 1 kHz, quarter, mid and three-quarter span


@pytest.fixture(scope="module")
def chain(default_problem):
    return build_chain(default_problem)


def _analyse(decay, snr, seed, band=(0.5, 12.0)):
    rng = np.random.default_rng(seed)
    rec = clean_record("synthetic", decay.t_s, add_noise(decay.data, snr, rng), list(decay.channels), ["m/s^2"] * 3)
    return analyse_record(rec, band_hz=band)


def _match(an, truth_hz):
    """Found mode nearest to each true mode within 1 %, or None."""
    out = []
    for f in truth_hz:
        near = [m for m in an.modes if abs(m.frequency_hz / f - 1) < 0.01]
        out.append(min(near, key=lambda m: abs(m.frequency_hz - f)) if near else None)
    return out


@pytest.mark.parametrize("snr, zeta_tol", [(40, 0.02), (20, 0.05), (10, 0.15)])
def test_release_decay_of_the_model_meets_the_accuracy_targets(decay, snr, zeta_tol):
    """A release of the nonlinear model (three channels), analysed with modes found in the
    data: the symmetric modes 1, 3, 5 within 0.1 % in f at every SNR; ζ within 2 % at
    40 dB, 5 % at 20 dB, 15 % at 10 dB."""
    for seed in range(2):
        an = _analyse(decay, snr, seed)
        assert an.kind == "release" and an.method == "decay"
        for mode in (1, 3, 5):
            m = _match(an, [decay.true_hz[mode - 1]])[0]
            assert m is not None and m.estimated, [x.frequency_hz for x in an.modes]
            assert abs(m.frequency_hz / decay.true_hz[mode - 1] - 1) < 1e-3
            assert abs(m.zeta / decay.true_zeta[mode - 1] - 1) < zeta_tol


def _coverage(decay, seeds: int):
    """Per interval (seed × modes 1, 3, 5 × ζ and f at 20 dB): does it hold the truth, and
    would it with 15 % less width."""
    hits, narrow, wide = [], [], []
    for seed in range(seeds):
        an = _analyse(decay, 20, 100 + seed)
        for mode, m in zip((1, 3, 5), _match(an, decay.true_hz[[0, 2, 4]])):
            for (lo, hi), v, truth in ((m.zeta_ci95, m.zeta, decay.true_zeta[mode - 1]),
                                       (m.frequency_ci95_hz, m.frequency_hz, decay.true_hz[mode - 1])):
                hits.append(lo <= truth <= hi)
                half = 0.85 * (hi - lo) / 2
                narrow.append(v - half <= truth <= v + half)
                half = 1.15 * (hi - lo) / 2
                wide.append(v - half <= truth <= v + half)
    return hits, narrow, wide


def test_confidence_intervals_cover_the_truth(decay):
    """95 % intervals over 8 seeds × 3 modes × (f, ζ) = 48 intervals: the coverage must
    be at least 0.85 (a correct rate scatters by 0.03 over 48, so that is 3.5 of those
    below 0.95) and the intervals no wider than needed (coverage ≤ 1 with the width
    checked): a 15 % narrowing of the intervals lowers the measured rate (shown by the
    second assertion). Measured 0.979, narrowed 0.958 (16 seeds: 0.969 and 0.927); the
    slow test below holds the rate to ±0.02 over 1200 intervals."""
    hits, hits_narrow, _ = _coverage(decay, 8)
    assert np.mean(hits) >= 0.85, np.mean(hits)
    assert np.mean(hits_narrow) < np.mean(hits)


@pytest.mark.slow  # 200 seeds, about five minutes
def test_interval_coverage_detects_a_15_percent_narrowing(decay):
    """1200 intervals (200 seeds × modes 1, 3, 5 × f and ζ) of the decay fit at 20 dB.
    A correct 95 % interval covers the truth at 0.95; with 1200 intervals the rate
    scatters by about 0.006, so the bound 0.935 is 2.5 σ below it. Intervals 15 % too
    narrow (as the Newey–West lags dropped would give, 17 %) cover about 0.90 for a
    Gaussian error, and fail the bound: the same intervals narrowed by 15 % show it.
    Intervals wider than they need be are held too: 0.975 is 4 σ above 0.95, and
    intervals 15 % too wide cover about 0.976 (as the same intervals widened show).
    Measured: 0.9625, narrowed 0.918."""
    hits, narrow, wide = _coverage(decay, 200)
    assert len(hits) == 1200
    assert 0.935 <= np.mean(hits) <= 0.975, np.mean(hits)
    assert np.mean(narrow) < 0.935, np.mean(narrow)
    assert np.mean(wide) > 0.975, np.mean(wide)


def test_paper_method_and_fit_agree_on_a_clean_decay(decay):
    """At midspan (where the antisymmetric neighbours have a node) the log decrement and
    the fit agree within 3 %; at the quarter points mode 2 leaks through the band-pass
    into mode 1's band and beats, which the log decrement cannot separate (7 % there)
    while the fit, which fits the neighbour too, stays within 0.3 % of the truth."""
    rec = clean_record("clean", decay.t_s, decay.data, list(decay.channels), ["m/s^2"] * 3)
    an = analyse_record(rec, band_hz=(0.5, 12.0))
    for mode, m in zip((1, 3, 5), _match(an, decay.true_hz[[0, 2, 4]])):
        for d in m.decays:
            if d.fit is not None and d.log_decrement is not None and d.channel == decay.channels[MID]:
                assert d.log_decrement.zeta == pytest.approx(d.fit.zeta, rel=0.03)
        assert m.zeta == pytest.approx(decay.true_zeta[mode - 1], rel=3e-3)


def test_stiffness_recovered_from_model_frequencies(default_problem, chain):
    p0 = nominal_parameters(default_problem.bridge)
    truth = p0.copy()
    truth[0] *= 1.12
    truth[1] *= 0.8
    u0, m0 = np.array([600.0]), np.zeros(3 * chain.layout.n_plates)
    f_true = ParameterSensitivity(chain, u0, m0).evaluate(truth)[0]
    fit = fit_frequencies(chain, p0, u0, m0, f_true)
    np.testing.assert_allclose(fit.values, truth[:2], rtol=1e-6)
    assert np.max(np.abs(fit.residual_percent)) < 1e-6


def test_pairing_is_by_mode_type_not_by_index(default_problem, chain):
    """Only the symmetric modes 1, 3, 5 are 'measured': typed pairing recovers P and k,
    index pairing (against modes 1, 2, 3) cannot."""
    p0 = nominal_parameters(default_problem.bridge)
    truth = p0.copy()
    truth[0] *= 0.9
    truth[1] *= 1.3
    u0, m0 = np.array([600.0]), np.zeros(3 * chain.layout.n_plates)
    f_true = ParameterSensitivity(chain, u0, m0).evaluate(truth)[0][[0, 2, 4]]
    typed = fit_frequencies(chain, p0, u0, m0, f_true, measured_types=["symmetric"] * 3)
    np.testing.assert_allclose(typed.values, truth[:2], rtol=1e-6)
    assert typed.paired_modes == (0, 2, 4)
    by_index = fit_frequencies(chain, p0, u0, m0, f_true)
    assert np.max(np.abs(by_index.residual_percent)) > 5


@pytest.mark.parametrize("configuration", ["bridge_without_railing", "set_up_a", "set_up_b", "paper_eight_plate_model"])
def test_fit_to_the_papers_frequencies(default_problem, chain, configuration):
    p0 = nominal_parameters(default_problem.bridge)
    meas = default_problem.measurement(configuration).values_hz
    fit = fit_frequencies(chain, p0, np.array([600.0]), np.zeros(3 * chain.layout.n_plates), meas,
                          configuration=configuration, modes=[1, 2, 3])
    assert fit.converged
    # the paper's model deviations without railing, modes 1-3 (Table 3)
    assert np.all(np.abs(fit.residual_percent[:3]) <= np.array([0.8, 2.4, 2.6]))
    assert np.all(fit.ci95[:, 0] < fit.values) and np.all(fit.values < fit.ci95[:, 1])
    R = np.asarray(fit.correlation)  # a correlation matrix: symmetric, unit diagonal, positive semidefinite
    assert np.allclose(R, R.T) and np.allclose(np.diag(R), 1.0) and np.linalg.eigvalsh(R).min() > -1e-12
    assert np.isfinite(fit.condition_number)


def _write_csv(path, t, cols, names, units):
    hdr = "time [s]," + ",".join(f"{n} [{u}]" for n, u in zip(names, units))
    np.savetxt(path, np.column_stack([t, *cols]), delimiter=",", header=hdr, comments="", fmt="%.10g")


def test_readers_agree_csv_lvm_uff(decay, tmp_path):
    t, y = decay.t_s[:20000], decay.data[:20000]
    _write_csv(tmp_path / "r.csv", t, [y[:, 0] / 9.80665, y[:, 1]], ["a", "b"], ["g", "m/s^2"])
    lvm = ["LabVIEW Measurement", "Writer_Version\t2", "Separator\tTab", "***End_of_Header***", "",
           "Channels\t2\t", "Samples\t20000\t20000", "Y_Unit_Label\tm/s^2\tm/s^2", "X_Dimension\tTime\tTime",
           "Delta_X\t0.001\t0.001", "***End_of_Header***", "X_Value\ta\tb\tComment"]
    lvm += [f"{ti:.6f}\t{a:.10g}\t{b:.10g}" for ti, a, b in zip(t, y[:, 0], y[:, 1])]
    (tmp_path / "r.lvm").write_text("\n".join(lvm) + "\n")
    pyuff = pytest.importorskip("pyuff")
    uff = pyuff.UFF(str(tmp_path / "r.uff"))
    for name, col in (("a", y[:, 0]), ("b", y[:, 1])):
        uff.write_sets(pyuff.prepare_58(
            binary=0, id1=name, id2="NONE", id3="NONE", id4="NONE", id5="NONE", func_type=1, ver_num=0,
            load_case_id=0, rsp_ent_name="NONE", rsp_node=1, rsp_dir=3, ref_ent_name="NONE", ref_node=0, ref_dir=0,
            ord_data_type=4, num_pts=t.size, abscissa_spacing=1, abscissa_min=0.0, abscissa_inc=1e-3, z_axis_value=0.0,
            abscissa_spec_data_type=17, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0, abscissa_temp_unit_exp=0,
            abscissa_axis_units_lab="s", ordinate_spec_data_type=12, ordinate_len_unit_exp=1,
            ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0, ordinate_axis_units_lab="m/s^2",
            orddenom_spec_data_type=0, orddenom_len_unit_exp=0, orddenom_force_unit_exp=0, orddenom_temp_unit_exp=0,
            orddenom_axis_units_lab="NONE", z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
            z_axis_temp_unit_exp=0, z_axis_axis_units_lab="NONE", data=col, x=t, spec_data_type=12, byte_ordering=1,
            fp_format=2, n_ascii_lines=11, n_bytes=0), mode="add")
    recs = [read_record(tmp_path / f) for f in ("r.csv", "r.lvm", "r.uff")]
    for r in recs:
        assert r.channels == ("a", "b") and r.t_s.size == 20000
        np.testing.assert_allclose(r.data[:, 1], recs[0].data[:, 1], atol=1e-6)
    assert any("converted from g" in n for n in recs[0].notes)


def test_mess_is_cleaned_and_noted(decay):
    rng = np.random.default_rng(5)
    t = decay.t_s + 3e-6 * rng.standard_normal(decay.t_s.size)
    y = decay.data[:, MID] + 0.03 + 0.002 * t + 0.02 * np.sin(2 * np.pi * 50 * t)
    y[[1000, 30000]] = np.nan
    c = 0.8 * np.nanmax(np.abs(y[:2000]))
    y = np.clip(y, -c + 0.03, c + 0.03)  # an amplifier that clipped right after the release
    rec = clean_record("messy", t, y[:, None], ["mid"], ["m/s^2"])
    notes = " ".join(rec.notes)
    for words in ("offset", "jitter", "mains hum removed at 50", "NaN/Inf samples interpolated", "clipped"):
        assert words in notes
    m1 = _match(analyse_record(rec, band_hz=(0.5, 12.0)), [decay.true_hz[0]])[0]
    assert m1.zeta == pytest.approx(decay.true_zeta[0], rel=0.05)


@pytest.mark.parametrize("kind, words", [
    ("empty", "empty"), ("one", "single sample"), ("nan", "NaN or Inf"), ("backwards", "backwards"),
    ("unit", "unknown unit"), ("zero", "every channel is zero"), ("short", "shorter than three periods"),
])
def test_bad_records_are_refused(tmp_path, capsys, kind, words):
    from ribbonopt.cli.main import main

    f = tmp_path / "bad.csv"
    t = np.arange(0, 30, 1e-3)
    y = np.exp(-0.02 * t) * np.sin(2 * np.pi * 1.33 * t)
    if kind == "empty":
        f.write_text("")
    elif kind == "one":
        f.write_text("time [s],a [m/s^2]\n0,1\n")
    elif kind == "nan":
        y[::20] = np.nan
        _write_csv(f, t, [y], ["a"], ["m/s^2"])
    elif kind == "backwards":
        t[500] = t[400]
        _write_csv(f, t, [y], ["a"], ["m/s^2"])
    elif kind == "unit":
        _write_csv(f, t, [y], ["a"], ["furlong/fortnight^2"])
    elif kind == "zero":
        _write_csv(f, t, [0 * y], ["a"], ["m/s^2"])
    elif kind == "short":
        ts = np.arange(0, 0.5, 1e-3)
        _write_csv(f, ts, [np.sin(2 * np.pi * 1.33 * ts) + 0.01 * np.sin(2 * np.pi * 40 * ts)], ["a"], ["m/s^2"])
    rc = main(["identify", "problems/tub_setup_a.toml", "--decay", str(f), "--results", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_identify_cli_writes_report_and_updated_problem(decay, tmp_path, capsys):
    from ribbonopt.cli.main import main
    from ribbonopt.problem.loader import load_problem

    rng = np.random.default_rng(9)
    _write_csv(tmp_path / "decay.csv", decay.t_s, list(add_noise(decay.data, 30, rng).T), decay.channels, ["m/s^2"] * 3)
    rc = main(["identify", "problems/tub_setup_a.toml", "--record", str(tmp_path / "decay.csv"),
               "--configuration", "bridge_without_railing", "--band", "0.5:12", "--results", str(tmp_path / "out"), "--json"])
    assert rc == 0
    out = tmp_path / "out" / "tub_setup_a" / "identification"
    js = json.loads((out / "identification.json").read_text())
    assert js["frequency_fit"]["converged"]
    assert abs(js["modal_damping"]["1"]["zeta"] / 0.0022 - 1) < 0.05
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 6 and "Data provenance" in html and "stabilisation" in html
    upd = load_problem(out / "tub_setup_a_identified.toml")
    # a fitted parameter the data identify (its 95 % interval clear of 0 and within ±50 %)
    # is written and its interval declared as the tuning's plant uncertainty; one they do
    # not identify keeps the problem's value, declares nothing, and the file says so
    par = {q["name"]: q for q in js["parameters"]}
    shipped_problem = load_problem("problems/tub_setup_a.toml")
    shipped = shipped_problem.bridge
    # the shipped file declares its own ranges: an identified interval is joined with them
    own = {"prestress_N": shipped_problem.tuning.prestress_range_N,
           "bearing_stiffness_N_per_m": shipped_problem.tuning.bearing_stiffness_range_N_per_m}
    for name, declared, written in (
            ("prestress_N", upd.tuning.prestress_range_N, upd.bridge.prestress_N),
            ("bearing_stiffness_N_per_m", upd.tuning.bearing_stiffness_range_N_per_m, upd.bridge.bearing_stiffness_N_per_m)):
        q = par[name]
        (lo, hi), v = q["ci95"], q["posterior"]
        if 0 < lo and max(v - lo, hi - v) <= 0.5 * v:
            assert q["identified"] and written == pytest.approx(q["written"])
            mine = own[name]
            assert declared == pytest.approx((lo, hi) if mine is None else (min(lo, mine[0]), max(hi, mine[1])))
        else:
            assert not q["identified"] and declared == own[name] and written == getattr(shipped, name)
            assert name in (out / "tub_setup_a_identified.toml").read_text().split("[bridge]")[0]
    assert upd.damping.ratios[0] == pytest.approx(js["modal_damping"]["1"]["zeta"], rel=1e-3)
