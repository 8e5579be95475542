"""A record is compared with the model as a set, and fitted parameters carry priors
(issue 33, points 4 and 5): nothing foreign is written, a damping or a parameter the
data leave open is never written as if known, and what the data do identify becomes the
identified problem's declared uncertainty for the tuning."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from conftest import ROOT, undeclared_text
from ribbonopt.cli.main import main
from ribbonopt.identify.frequencies import ParameterSensitivity, fit_frequencies
from ribbonopt.identify.pairing import Pairing, match_record
from ribbonopt.labdata import Mess, ModalSystem, add_mess, ambient_record, system_from_problem
from ribbonopt.labdata.accuracy import hammer_case, small_system
from ribbonopt.labdata.files import write_record
from ribbonopt.model.analysis import build_chain
from ribbonopt.model.chain import nominal_parameters
from ribbonopt.problem.loader import load_problem

SHIPPED = ROOT / "problems" / "tub_setup_a.toml"


def _problem(tmp_path, extra: str, replace: tuple[str, str] | None = None, name="p.toml"):
    src = SHIPPED.read_text(encoding="utf-8").replace("#:schema ../docs/", "#:schema " + str(ROOT / "docs") + "/")
    if replace:
        assert replace[0] in src
        src = src.replace(*replace)
    src = src.replace("[identification]", "[identification]\n" + extra, 1)
    f = tmp_path / name
    f.write_text(src, encoding="utf-8")
    return f


def _run(args, capsys):
    rc = main(args)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err, cap.err
    return rc, cap.out, cap.err


# a record of another structure --------------------------------------------------------


def test_another_structure_refuses_and_writes_no_identified_problem(tmp_path, capsys):
    """The small system (11.9, 17, 31 Hz) hammered: none of the default model's modes 1-3
    (the problem's [identification] modes) is found, though 12 s show each of them, so exit 1, the missing modes named, the
    report and JSON explain it, and no identified problem — not even one left from before."""
    rec = hammer_case(small_system(), 30, 0)
    f = write_record(tmp_path / "other.lvm", rec.t_s, rec.data, rec.channels, "lvm-comma-one")
    out = tmp_path / "out" / "tub_setup_a" / "identification"
    out.mkdir(parents=True)
    stale = out / "tub_setup_a_identified.toml"
    stale.write_text("# from an earlier run\n")
    rc, _, err = _run(["identify", str(SHIPPED), "--record", str(f), "--results", str(tmp_path / "out")], capsys)
    assert rc == 1 and "does not match this model" in err
    assert re.search(r"missing mode\(s\) 1 \([\d.]+ Hz\), 2 \([\d.]+ Hz\), 3 \([\d.]+ Hz\)", err), err
    assert not stale.exists() and not list(out.glob("*_identified.toml"))
    js = json.loads((out / "identification.json").read_text())
    assert js["refused"] and not js["records"][0]["match"]["matches"]
    assert js["records"][0]["match"]["missing_modes"] == [1, 2, 3]
    html = (out / "report.html").read_text()
    assert "Refused: a record does not match this model" in html and "Pairing with the model" in html
    assert "MISSING: the record could resolve it" in html and "Not written" in html


def _monitoring_system(model_hz: np.ndarray) -> ModalSystem:
    """A monitoring export of another bridge: six modes, one 3 % below the model's mode 7,
    none within 15 % of modes 1-6 (three channels, no deck positions known)."""
    f = np.array([0.97 * model_hz[6], 13.3, 17.9, 23.4, 28.7, 34.6])
    assert np.all(np.abs(f[1:, None] / model_hz[None, :] - 1) > 0.15)
    rng = np.random.default_rng(3)
    shapes = rng.uniform(-1, 1, (3, f.size))
    return ModalSystem(f, np.full(f.size, 0.012), shapes, shapes, ("ch1", "ch2", "ch3"))


def test_a_monitoring_record_with_one_mode_near_a_model_mode_is_refused(tmp_path, capsys):
    """Against every model mode (no [identification] modes), one coincidence within 5 % is
    a single pairing by frequency alone among seven resolvable modes: refused, and the
    damping of that mode is not written."""
    from ribbonopt.identify.stage import identify

    prob = _problem(tmp_path, "", replace=("modes = [1, 2, 3]", "modes = [1, 2, 3, 4, 5, 6, 7]"))
    problem = load_problem(prob)
    model_hz = identify(problem).model_hz
    s = _monitoring_system(model_hz)
    a = ambient_record(s, fs=100.0, duration_s=600.0, seed=5)
    y = add_mess(a.t_s, a.data, Mess(snr_db=30, seed=5))
    f = write_record(tmp_path / "monitoring.csv", a.t_s, y, s.channels, "csv-tab", unit="g")
    rc, out, err = _run(["identify", str(prob), "--record", str(f), "--results", str(tmp_path / "out"), "--no-figures",
                         "--json"], capsys)
    assert rc == 1 and "does not match this model" in err
    js = json.loads(out)
    r = js["records"][0]
    assert [p["model_mode"] for p in r["pairing"] if p["model_mode"] is not None] == [7]  # the coincidence pairs...
    assert js["refused"] and not r["match"]["matches"]  # ...and does not make a match
    assert r["match"]["missing_modes"] == [1, 2, 3, 4, 5, 6] and js["modal_damping"] == {}
    assert not list((tmp_path / "out").rglob("*_identified.toml"))


def test_match_record_counts_only_what_the_record_could_show():
    """Band, length, separation and nodes decide what a record is asked to show."""
    model = np.array([1.0, 2.0, 2.05, 5.0, 9.0])

    def pr(*modes):
        return [Pairing(i, m, 0.0, 0.99, "") for i, m in enumerate(modes)]

    # 60 s in 0.5-6 Hz: modes 2 and 3 are 0.05 Hz apart (< 2/60 Hz? no: 0.033), mode 5 out of band
    m = match_record(pr(1, 4), model, band_hz=(0.5, 6.0), length_s=60.0)
    assert m.expected == (1, 2, 3, 4) and m.found == (1, 4) and m.matches  # 2 of 4 is half
    m = match_record(pr(1), model, band_hz=(0.5, 6.0), length_s=60.0)
    assert not m.matches and m.missing == (2, 3, 4)
    # 8 s: mode 1 has 8 periods (< 10), modes 2, 3 cannot be separated (0.05 < 2/8 Hz)
    m = match_record(pr(4), model, band_hz=(0.5, 6.0), length_s=8.0)
    assert m.expected == (4,) and m.matches
    # a node at every channel: not expected; asked modes only
    m = match_record(pr(1), model, band_hz=(0.5, 6.0), length_s=60.0, asked={1, 2}, visibility=[1, 0.02, 1, 1, 1])
    assert m.expected == (1,) and m.matches
    # one mode by frequency alone (no MAC) is no evidence, even when it is all that was asked
    m = match_record([Pairing(0, 1, 0.01, math.nan, "")], model, band_hz=(0.5, 6.0), length_s=60.0, asked={1})
    assert not m.matches and "frequency alone" in m.reason


# damping that the data leave open ------------------------------------------------------


@pytest.fixture(scope="module")
def bridge_record(tmp_path_factory, default_problem):
    """An ambient record of the default bridge at four deck positions (30 dB)."""
    tmp = tmp_path_factory.mktemp("bridge")
    pos = (2.3, 4.9, 8.1, 10.9)
    s = system_from_problem(default_problem, pos)
    a = ambient_record(s, fs=50.0, duration_s=1800.0, seed=2)
    y = add_mess(a.t_s, a.data, Mess(snr_db=30, seed=2))
    f = write_record(tmp / "amb.csv", a.t_s, y, s.channels, "csv-tab", unit="mm/s^2")
    prob = _problem(tmp, "band_hz = [0.5, 12.0]\nchannel_positions_m = { "
                    + ", ".join(f'"{c}" = {p}' for c, p in zip(s.channels, pos)) + " }")
    return load_problem(prob), f


def test_a_damping_whose_interval_crosses_zero_is_never_written(bridge_record, monkeypatch):
    """The record matches; mode 1's estimate is given an interval reaching below zero (as
    a short record of a lightly damped mode gives): it is listed with its figures, not
    written, and the problem's value stays."""
    from ribbonopt.identify import stage

    problem, f = bridge_record
    mode1_hz = stage.identify(problem).model_hz[0]  # the model the record is paired with
    real = stage.analyse_record

    def widened(*a, **kw):
        an = real(*a, **kw)
        k = int(np.argmin([abs(m.frequency_hz - mode1_hz) for m in an.modes]))
        m = an.modes[k]
        modes = list(an.modes)
        modes[k] = dataclasses.replace(m, zeta_ci95=(-0.5 * m.zeta, 2.5 * m.zeta))
        return dataclasses.replace(an, modes=tuple(modes))

    monkeypatch.setattr(stage, "analyse_record", widened)
    res = stage.identify(problem, [f])
    assert not res.refused, res.matches[0].reason
    assert 1 not in res.modal_damping and 1 in res.rejected_damping and {2, 3} <= set(res.modal_damping)
    z = res.rejected_damping[1]["zeta"]
    assert any(w.startswith("mode 1: damping") and "includes 0" in w and f"{100 * z:.3g}" in w for w in res.warnings)
    assert res.updated_raw["damping"]["ratios_percent"][0] == problem.raw["damping"]["ratios_percent"][0]


def test_modes_writes_only_the_modes_asked_for_and_is_checked(bridge_record, tmp_path, capsys):
    from ribbonopt.errors import ProblemError
    from ribbonopt.identify.stage import identify

    problem, f = bridge_record
    res = identify(problem, [f], modes=(1, 3))
    assert not res.refused and set(res.modal_damping) <= {1, 3} and 1 in res.modal_damping
    assert res.frequency_fit.used_modes == (1, 3)
    with pytest.raises(ProblemError, match="allowed: mode numbers 1 to 7") as e:
        identify(problem, modes=(2, 9))
    assert e.value.key == "--modes" and "9" in str(e.value)
    rc, _, err = _run(["identify", str(SHIPPED), "--modes", "0-2", "--results", str(tmp_path)], capsys)
    assert rc == 2 and "--modes" in err and "'0-2'" in err
    bad = _problem(tmp_path, "", replace=("modes = [1, 2, 3]", "modes = [1, 8]"))
    rc, _, err = _run(["identify", str(bad), "--results", str(tmp_path)], capsys)
    assert rc == 2 and "identification.modes" in err and "mode 8" in err and "1 to 7" in err


# fitted parameters with priors ---------------------------------------------------------


def test_the_default_problem_keeps_the_priors_the_data_do_not_identify(tmp_path, capsys):
    """Set-up A's modes 1-3 pin the prestress (within ±50 %) but not the bearing stiffness
    (its interval reaches below zero): the bearing stiffness keeps the problem's value, a
    warning says so on the console and in the report, only the prestress's interval is
    added, joined with the range the shipped file declares; the file's bearing range stays."""
    rc, out, _ = _run(["identify", str(SHIPPED), "--results", str(tmp_path)], capsys)
    assert rc == 0
    folder = tmp_path / "tub_setup_a" / "identification"
    js = json.loads((folder / "identification.json").read_text())
    par = {q["name"]: q for q in js["parameters"]}
    k = par["bearing_stiffness_N_per_m"]
    assert not k["identified"] and k["ci95"][0] < 0 < k["ci95"][1] and k["written"] == 7356000.0
    assert par["prestress_N"]["identified"]
    upd = load_problem(folder / "tub_setup_a_identified.toml")
    assert upd.bridge.bearing_stiffness_N_per_m == pytest.approx(7356000.0)
    shipped = load_problem(SHIPPED).tuning
    assert upd.tuning.bearing_stiffness_range_N_per_m == shipped.bearing_stiffness_range_N_per_m
    lo, hi = par["prestress_N"]["ci95"]
    assert upd.tuning.prestress_range_N == pytest.approx((min(lo, shipped.prestress_range_N[0]),
                                                         max(hi, shipped.prestress_range_N[1])))
    assert lo <= upd.bridge.prestress_N <= hi
    assert "bearing_stiffness_N_per_m is not identified" in " ".join(out.split())
    html = (folder / "report.html").read_text()
    assert "None." not in html.split("Warnings", 1)[1][:400] and "bearing_stiffness_N_per_m is not identified" in html
    assert "NOT identified" in html


def test_the_posterior_is_the_prior_and_the_data_combined(default_problem):
    """One parameter, one frequency: near the optimum the model is linear, so the
    posterior precision is the prior's plus the data's, 1/σ² = 1/σ_p² + (∂r/∂P)²/σ_f²
    with the slope from finite differences of the model (an independent path)."""
    chain = build_chain(default_problem)
    p0 = nominal_parameters(default_problem.bridge)
    u0, m0 = np.array([600.0]), np.zeros(3 * chain.layout.n_plates)
    f0 = ParameterSensitivity(chain, u0, m0).evaluate(p0)[0]
    meas = f0 * 1.01  # mode 1 measured 1 % above the model
    sd_f, rel = 0.01, 0.2
    fit = fit_frequencies(chain, p0, u0, m0, meas, fit=("prestress_N",), modes=[1],
                          prior_sd={"prestress_N": rel}, frequency_sd=sd_f)
    P = float(fit.values[0])
    h = 1e-4 * P
    pp, pm = p0.copy(), p0.copy()
    pp[0], pm[0] = P + h, P - h
    slope = (ParameterSensitivity(chain, u0, m0).evaluate(pp)[0][0]
             - ParameterSensitivity(chain, u0, m0).evaluate(pm)[0][0]) / (2 * h) / meas[0]
    sd_prior = rel * p0[0]
    var = 1 / (1 / sd_prior**2 + slope**2 / sd_f**2)
    assert fit.covariance_scale == 1.0  # a 1 % misfit against a 1 % spread and a 20 % prior
    assert fit.std[0] == pytest.approx(math.sqrt(var), rel=1e-3)
    # the optimum balances the two: the prior's pull equals the data's
    r = (ParameterSensitivity(chain, u0, m0).evaluate(np.r_[P, p0[1:]])[0][0] - meas[0]) / meas[0]
    assert (P - p0[0]) / sd_prior**2 == pytest.approx(-slope * r / sd_f**2, rel=1e-3)


@pytest.fixture(scope="module")
def seven_modes(tmp_path_factory, default_problem):
    """A problem with seven measured frequencies: the model's at 1.1 × prestress and
    0.7 × bearing stiffness, measured to ±0.3 % (seeded), fitted with σ_f = 0.5 %."""
    chain = build_chain(default_problem)
    p0 = nominal_parameters(default_problem.bridge)
    truth = p0.copy()
    truth[0] *= 1.1
    truth[1] *= 0.7
    f = ParameterSensitivity(chain, np.array([600.0]), np.zeros(3 * chain.layout.n_plates)).evaluate(truth)[0]
    f = f * (1 + 0.003 * np.random.default_rng(7).standard_normal(f.size))
    tmp = tmp_path_factory.mktemp("seven")
    text = undeclared_text(SHIPPED).replace("#:schema ../docs/", "#:schema " + str(ROOT / "docs") + "/")
    ident = '[identification]\nconfiguration = "set_up_a"'
    assert ident in text
    text = text.replace('modes = [1, 2, 3]', 'frequency_sd_percent = 0.5').replace(
        ident, '[identification]\nconfiguration = "seven"')
    block = ("[[measurements.frequencies]]\nconfiguration = \"seven\"\nvalues_hz = ["
             + ", ".join(f"{v:.5f}" for v in f) + "]\nsource = \"synthetic, seeded\"\n\n")
    assert '[[scenarios]]\nname = "empty"' in text
    (tmp / "seven.toml").write_text(text.replace('[[scenarios]]\nname = "empty"', block + '[[scenarios]]\nname = "empty"', 1))
    from ribbonopt.stages.identify import write_identification

    problem = load_problem(tmp / "seven.toml")
    return problem, truth, tmp, write_identification(problem, tmp / "out", figures=False)


def test_seven_modes_give_posterior_intervals_that_the_identified_file_declares(seven_modes):
    from ribbonopt.control.plant.variants import declared_ranges

    problem, truth, tmp, res = seven_modes
    assert not res.refused
    par = {q.name: q for q in res.parameters}
    for k, name in enumerate(("prestress_N", "bearing_stiffness_N_per_m")):
        q = par[name]
        assert q.identified and q.ci95[0] < truth[k] < q.ci95[1], (name, q)
        assert q.written == q.posterior  # nothing held: no refit
    ident = load_problem(tmp / "out" / "identification" / f"{problem.name}_identified.toml")
    t = ident.tuning  # what tune's loader reads
    assert t.prestress_range_N == pytest.approx(par["prestress_N"].ci95)
    assert t.bearing_stiffness_range_N_per_m == pytest.approx(par["bearing_stiffness_N_per_m"].ci95)
    box = declared_ranges(t, ident.bridge)  # the tuning's plant box
    assert box["prestress_N"] == pytest.approx(par["prestress_N"].ci95)
    assert box["bearing_stiffness_N_per_m"] == pytest.approx(par["bearing_stiffness_N_per_m"].ci95)


def test_the_study_designs_on_the_identified_intervals(seven_modes):
    """The study's design problem takes the posterior intervals into today's [tuning],
    joined with a range the problem declares itself; a multimode tuning, which cannot
    take them yet, is left as it is."""
    from ribbonopt.identify.artefact import read_identification_record
    from ribbonopt.problem.loader import parse_problem
    from ribbonopt.study.pipeline import design_raw

    import tomllib

    problem, truth, tmp, _ = seven_modes

    folder = tmp / "out"
    ident = tomllib.loads((folder / "identification" / f"{problem.name}_identified.toml").read_text())
    declared = read_identification_record(folder).document["declared_uncertainty"]
    raw = dict(problem.raw, tuning={"prestress_range_N": [300000.0, 400000.0]})
    design = parse_problem(design_raw(raw, ident, declared), file="d.toml", default_name="d")
    lo, hi = declared["prestress_range_N"]
    assert design.tuning.prestress_range_N == pytest.approx((min(lo, 3e5), max(hi, 4e5)))
    assert design.tuning.bearing_stiffness_range_N_per_m == pytest.approx(declared["bearing_stiffness_N_per_m".replace(
        "_N_per_m", "_range_N_per_m")])
    multi = dict(problem.raw, tuning={"target_modes": [1, 2]})
    assert "prestress_range_N" not in design_raw(multi, ident, declared)["tuning"]


def test_a_study_with_a_foreign_record_stops_at_identify(tmp_path, capsys):
    """Nothing is designed on a record that does not match: exit 1 after the identify
    stage, no design problem, no tuning."""
    rec = hammer_case(small_system(), 30, 1)
    f = write_record(tmp_path / "other.csv", rec.t_s, rec.data, rec.channels, "csv-tab")
    rc, _, err = _run(["study", str(SHIPPED), "--decay", str(f), "--results", str(tmp_path / "r")], capsys)
    assert rc == 1 and "identification refused" in err and "does not match this model" in err, err
    folder = tmp_path / "r" / "tub_setup_a"
    assert not (folder / "study" / "tub_setup_a.design.toml").exists() and not (folder / "tuning.json").exists()


def test_priors_are_read_checked_and_change_what_is_identified(tmp_path):
    """A spread of 0 or an unknown parameter is refused naming the key; a bearing
    stiffness known to ±5 % beforehand is then determined (by its prior mostly), and the
    data barely narrowing it is a warning."""
    from ribbonopt.errors import ProblemError
    from ribbonopt.identify.stage import identify

    for extra, words in (("priors = { prestress_N = { sd_percent = 0 } }\n", "sd_percent"),
                         ("priors = { prestress = { sd_percent = 30 } }\n", "prestress"),
                         ("frequency_sd_percent = 80\n", "frequency_sd_percent")):
        with pytest.raises(ProblemError, match=words) as e:
            load_problem(_problem(tmp_path, extra))
        assert "p.toml" in str(e.value)
    tight = load_problem(_problem(tmp_path, "priors = { bearing_stiffness_N_per_m = { sd_percent = 5 } }\n"))
    assert dict(tight.identification.prior_sd)["bearing_stiffness_N_per_m"] == 0.05
    res = identify(tight)
    k = {q.name: q for q in res.parameters}["bearing_stiffness_N_per_m"]
    assert k.identified and abs(k.written / 7.356e6 - 1) < 0.1 and k.narrowing > 0.9
    assert any("barely narrow its prior" in w and "bearing_stiffness_N_per_m" in w for w in res.warnings)


# docs/identify.md, "Measured on the shipped data": P (kN) and k (MN/m), posterior and 95 %
DOCUMENTED = {"set_up_a": ((371, 310, 432), (4.61, -4.16, 13.4), (True, False)),
              "bridge_without_railing": ((286, 256, 315), (8.12, 4.95, 11.3), (True, True)),
              "set_up_b": ((286, 257, 315), (7.25, 4.17, 10.3), (True, True))}


@pytest.mark.parametrize("configuration", sorted(DOCUMENTED))
def test_the_documented_posteriors_of_the_shipped_data(default_problem, configuration):
    from ribbonopt.identify.stage import identify

    res = identify(default_problem, configuration=configuration)
    (P, k, ok) = DOCUMENTED[configuration]
    got = {q.name: q for q in res.parameters}
    for (v, lo, hi), name, scale, identified in ((P, "prestress_N", 1e3, ok[0]),
                                                  (k, "bearing_stiffness_N_per_m", 1e6, ok[1])):
        q = got[name]
        for doc, val in ((v, q.posterior), (lo, q.ci95[0]), (hi, q.ci95[1])):  # to the table's three figures
            assert abs(val / scale - doc) <= 0.5 * 10 ** (math.floor(math.log10(abs(doc))) - 2) + 1e-9, (name, doc, val)
        assert q.identified == identified
