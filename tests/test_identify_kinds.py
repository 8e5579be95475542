"""Record kinds told from the signal, both analyses per mode, and the hard cases of
issue 33 (ribbonopt.labdata.hard) as rows of the accuracy table in docs/identify.md."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ROOT
from ribbonopt.errors import ProblemError
from ribbonopt.identify.survey import MeasuredMode, analyse_record, excitation_lines, merge_estimates
from ribbonopt.labdata.accuracy import hammer_case, hard_accuracy, hard_markdown, small_system
from ribbonopt.labdata.hard import HARD_CASES, ambient_one_channel, shaker, short_hammer


@pytest.fixture(scope="module")
def hammer():
    return short_hammer(20, 0)


@pytest.fixture(scope="module")
def forced():
    return shaker(20, 0, duration_s=60.0)


def test_a_short_hammer_record_is_a_hammer_record_with_both_analyses(hammer):
    an = analyse_record(hammer.record)
    assert an.kind == "hammer" and an.classification.source == "signal"
    assert an.method == "decay" and an.methods == ("decay", "ssi")
    fig = an.classification.figures
    assert fig["free_impulses"] == 3 and all(s["late_to_early_rms"] < 0.5 for s in fig["impulse_stretches"])
    assert "decays freely" in an.classification.reason
    np.testing.assert_allclose(an.excitation.times_s, (0.6, 3.4, 6.2), atol=2e-3)
    for m in an.modes:  # every mode: the method used and the other one's figure, or marked as SSI's alone
        assert m.reason
        assert m.other is not None or m.ssi_only, m
    js = an.to_json()
    assert js["kind_from"]["kind"] == "hammer" and js["kind_from"]["figures"]["impulses"] == 3
    assert all(m["reason"] and "other_method" in m for m in js["modes"])
    # the report says the kind, where it was told from, why, and where the free stretches are
    from ribbonopt.report.identification_report import _kind_words, _other

    words = _kind_words(an)
    assert "hammer test, 3 impact(s)" in words and "told from the signal" in words and "decays freely" in words
    assert "0.60–3.40 s" in words
    assert any(_other(m).startswith("ssi_cov: ") for m in an.modes)


def test_a_forced_record_is_forced_and_its_decay_comes_from_the_free_tail_only(forced):
    """The shaker stops one second before the end: the classification finds that tail,
    starting after the stop; no decay window reaches back into the forced stretch."""
    an = analyse_record(forced.record)
    assert an.kind == "forced" and an.method == "ssi"
    (a, b), = an.classification.free_s(forced.record.sample_rate_hz)
    assert forced.free_from_s <= a <= forced.free_from_s + 0.3, a
    assert all(d.fit is None or d.fit.window_s[0] >= forced.free_from_s for m in an.modes for d in m.decays)
    assert all(m.method == "ssi_cov" for m in an.modes)
    for f in forced.truth_hz:
        assert any(abs(m.frequency_hz / f - 1) < 0.01 for m in an.modes), f
    # the motor's harmonics (1.6 Hz × 1 … 6) are no modes
    assert all(min(abs(m.frequency_hz - 1.6 * h) for h in range(1, 7)) > 0.2 for m in an.modes)


def test_a_one_channel_ambient_record_with_glitches_is_ambient():
    c = ambient_one_channel(20, 0, duration_s=120.0)
    an = analyse_record(c.record)
    assert an.kind == "ambient" and an.method == "ssi" and an.methods == ("ssi",)
    assert "stationary" in an.classification.reason
    from ribbonopt.report.identification_report import _kind_words

    assert "no free decay" in _kind_words(an) and "come from): none" in _kind_words(an)
    strongest = max(an.modes, key=lambda m: m.frequency_hz if abs(m.frequency_hz - 33) < 0.5 else 0)
    assert abs(strongest.frequency_hz - 33.0) < 0.2


def test_the_kind_given_overrides_and_is_checked(hammer):
    an = analyse_record(hammer.record, kind="ambient")
    assert an.kind == "ambient" and an.classification.source == "given" and an.methods == ("ssi",)
    assert all(not m.decays for m in an.modes)
    with pytest.raises(ProblemError, match="allowed: auto, hammer, release, forced, ambient"):
        analyse_record(hammer.record, kind="impact")
    amb = ambient_one_channel(20, 1, duration_s=60.0)
    with pytest.raises(ProblemError, match="--kind hammer: no impulse"):
        analyse_record(amb.record, kind="hammer")


def test_the_kind_option_of_the_cli():
    from ribbonopt.cli.main import build_parser

    args = build_parser().parse_args(["identify", "problems/tub_setup_a.toml", "--kind", "forced"])
    assert args.kind == "forced"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["identify", "problems/tub_setup_a.toml", "--kind", "impact"])


def _mode(f, z, zci, method, problem=""):
    return MeasuredMode(f, z, (f * 0.999, f * 1.001), zci, method, np.array([1.0, 0.5]), None, None, problem=problem)


def test_merging_per_mode():
    """A mode both find and agree on: the kind's method, the other's figure beside it; one
    they disagree on: the kind's method with both figures and the reason; one only SSI
    finds, or the decay analysis cannot estimate: from SSI, marked."""
    nan = math.nan
    decay = [_mode(12.0, 0.015, (0.014, 0.016), "damped_sine_fit"),
             _mode(20.0, 0.010, (0.0095, 0.0105), "damped_sine_fit"),
             _mode(27.0, nan, (nan, nan), "none", problem="no estimate: the decay window holds fewer than 3 periods")]
    ssi = [_mode(12.01, 0.0152, (0.013, 0.017), "ssi_cov"), _mode(20.02, 0.014, (0.013, 0.015), "ssi_cov"),
           _mode(27.0, 0.02, (0.018, 0.022), "ssi_cov"), _mode(33.0, 0.011, (0.010, 0.012), "ssi_cov")]
    out = merge_estimates("hammer", decay, ssi, 2)
    assert [round(m.frequency_hz) for m in out] == [12, 20, 27, 33]
    a, b, c, d = out
    assert a.method == "damped_sine_fit" and a.other["method"] == "ssi_cov" and "agree" in a.reason
    assert b.method == "damped_sine_fit" and b.other["zeta"] == 0.014 and "disagree" in b.reason
    assert c.method == "ssi_cov" and c.ssi_only and "fewer than 3 periods" in c.reason
    assert d.method == "ssi_cov" and d.ssi_only and "did not find" in d.reason
    forced = merge_estimates("forced", decay[:2], ssi[:2], 2)
    assert [m.method for m in forced] == ["ssi_cov", "ssi_cov"]
    assert forced[1].other["method"] == "damped_sine_fit" and "disagree" in forced[1].reason


def test_excitation_harmonics_are_told_from_modes():
    f0, idx = excitation_lines([3.2, 4.8, 11.7, 8.0, 20.3], [0.001, 0.002, 0.011, 0.0005, 0.003])
    assert abs(f0 - 1.6) < 0.01 and idx == [0, 1, 3]
    assert excitation_lines([11.7, 20.3, 34.5], [0.011, 0.01, 0.014]) is None
    assert excitation_lines([3.2, 11.7], [0.001, 0.001]) is None  # two lines are no family


def test_the_existing_hammer_records_are_still_hammer_records():
    an = analyse_record(hammer_case(small_system(), 10, 1))
    assert an.kind == "hammer" and an.classification.figures["free_impulses"] == 2


def test_representative_rows_of_the_hard_case_table():
    """One seed of the short hammer record at 10 dB (the full table: the slow test)."""
    r = hard_accuracy("short_hammer", 10, seeds=[1])
    assert r.kinds_right == 1 and r.needed == 3 and r.found == r.needed, r
    assert r.forced_decays == 0 and r.auto_worse == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", list(HARD_CASES))
def test_the_hard_case_table(name):
    """Issue 33's must-show: at 40/20/10 dB, three seeds each, every kind right, auto finds
    every true mode SSI-cov or the decay analysis finds within 0.5 % in frequency and the
    case's damping tolerance, never a decay estimate from a forced stretch."""
    from ribbonopt.labdata.accuracy import hard_table

    rows = hard_table([name])
    print(hard_markdown(rows))
    # the figures: 20 %, the ten-minute random records (ambient, strain) 30 %
    assert rows[0].zeta_tolerance <= (0.30 if name in ("ambient_one_channel", "strain_monitoring") else 0.20)
    for r in rows:
        assert r.kinds_right == r.seeds and r.needed > 0, r
        assert r.found == r.needed and r.forced_decays == 0, r
        assert r.max_f_error <= 0.005 and r.max_zeta_error <= r.zeta_tolerance, r


def test_the_kind_in_the_problem_file_and_the_flag_over_it(tmp_path, hammer, capsys):
    """``[identification] kind`` is the records' kind unless ``--kind`` names another; a
    kind it does not know is refused naming the file, the key, the value and the kinds."""
    from ribbonopt.cli.main import main
    from ribbonopt.identify.stage import identify
    from ribbonopt.labdata.files import write_record
    from ribbonopt.problem.loader import load_problem

    src = (ROOT / "problems" / "tub_setup_a.toml").read_text(encoding="utf-8")
    assert "[identification]" in src

    def problem(kind):
        f = tmp_path / f"kind_{kind}.toml"
        f.write_text(src.replace("[identification]", f'[identification]\nkind = "{kind}"', 1), encoding="utf-8")
        return f

    rec = tmp_path / "hammer.csv"
    write_record(rec, hammer.record.t_s, np.column_stack([hammer.record.channel(c) for c in hammer.record.channels]),
                 hammer.record.channels, "csv-comma")
    given = load_problem(problem("ambient"))
    assert given.identification.kind == "ambient"
    assert load_problem(ROOT / "problems" / "tub_setup_a.toml").identification.kind == "auto"
    an, = identify(given, [rec]).analyses
    assert an.kind == "ambient" and an.classification.source == "given" and an.methods == ("ssi",)
    an, = identify(given, [rec], kind="auto").analyses  # the flag wins over the file
    assert an.kind == "hammer" and an.classification.source == "signal"
    bad = problem("impact")
    with pytest.raises(ProblemError) as err:
        load_problem(bad)
    text = str(err.value)
    assert "identification.kind" in text and "'impact'" in text and str(bad.name) in text
    assert "'auto', 'hammer', 'release', 'forced', 'ambient'" in text
    assert main(["identify", str(bad), "--results", str(tmp_path / "out")]) == 2
    assert "Traceback" not in capsys.readouterr().err
