"""Modes found in the data: hammer and ambient records, messy as laboratories make them.

Truths: the small system of :mod:`ribbonopt.labdata.accuracy` (11.9, 17, 31 Hz, nowhere
near the default bridge) and the default bridge's own model. The accuracy bounds are
the ones docs/identify.md states.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ribbonopt.errors import ProblemError
from ribbonopt.identify.records import clean_record
from ribbonopt.identify.survey import analyse_record
from ribbonopt.labdata import Mess, add_mess, ambient_record, hammer_record, system_from_problem
from ribbonopt.labdata.accuracy import accuracy, ambient_case, hammer_case, small_system
from ribbonopt.labdata.files import write_record

# docs/identify.md, "Measured accuracy": frequency error and damping error bounds
HAMMER_BOUNDS = {40: (1e-3, 0.02), 20: (1e-3, 0.05), 10: (1e-3, 0.15)}
AMBIENT_BOUNDS = {40: (2e-3, 0.20), 20: (2e-3, 0.20), 10: (2e-3, 0.30)}


@pytest.mark.parametrize("snr", [40, 20, 10])
def test_hammer_records_of_another_system(snr):
    """Two impacts, hum, DC steps, baseline drift: all three modes found in every seed,
    nothing else reported, errors within the stated bounds."""
    a = accuracy("hammer", small_system(), snr, seeds=range(2))
    f_tol, z_tol = HAMMER_BOUNDS[snr]
    assert a.found == a.expected and a.extra == 0
    assert a.max_f_error < f_tol and a.max_zeta_error < z_tol, a


@pytest.mark.parametrize("snr", [40, 20, 10])
def test_ambient_records_of_another_system(snr):
    """10 min at 200 Hz: the damping of a 10-minute record scatters by about
    1/√(2πζfT) (4–8 % here), so the bounds are statistical, not the method's bias."""
    a = accuracy("ambient", small_system(), snr, seeds=range(2))
    f_tol, z_tol = AMBIENT_BOUNDS[snr]
    assert a.found == a.expected and a.extra == 0
    assert a.max_f_error < f_tol and a.max_zeta_error < z_tol, a


@pytest.fixture(scope="module")
def bridge_system(default_problem):
    # four channels off the nodes of all seven modes
    return system_from_problem(default_problem, (2.3, 4.9, 8.1, 10.9))


@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow)])  # one path; the second seed is slow
def test_ambient_ssi_finds_all_seven_bridge_modes(bridge_system, seed):
    """The issue's target: ambient SSI on the default bridge at 20 dB finds all 7 modes,
    frequency within 0.1 %, damping within 15 %. Four hours at 50 Hz: a record of T
    seconds scatters a mode's damping by about 1/√(2πζfT), for mode 1 (ζ 0.22 % at
    1.33 Hz) 12 % in one hour, 9 % in two (one of two seeds then misses by 15.0 %), 6 %
    in four."""
    rec = ambient_case(bridge_system, 20, seed, fs=50.0, duration_s=14400.0)
    an = analyse_record(rec, band_hz=(0.5, 12.0))
    assert an.kind == "ambient" and an.method == "ssi"
    for f, z in zip(bridge_system.frequencies_hz, bridge_system.damping_ratios):
        m = min(an.modes, key=lambda m: abs(m.frequency_hz - f))
        assert abs(m.frequency_hz / f - 1) < 1e-3, (f, m.frequency_hz)
        assert abs(m.zeta / z - 1) < 0.15, (f, z, m.zeta)
        lo, hi = m.zeta_ci95
        assert lo < m.zeta < hi
    assert len(an.modes) == 7


def test_a_drifting_frequency_is_reported_and_the_interval_covers_it():
    """A mode that stiffens by 3 % at the impact's amplitude: f(a) is reported, the
    frequency interval covers the drift (a constant fit's own interval would not)."""
    rec = hammer_case(small_system(drift=[0.03, 0, 0]), 30, 0)
    an = analyse_record(rec)
    m = min(an.modes, key=lambda m: abs(m.frequency_hz - 11.9))
    assert m.amplitude is not None and m.amplitude.frequency_drifts
    lo, hi = m.frequency_ci95_hz
    a, b = m.amplitude.frequency_range_hz
    assert lo <= a and hi >= b and b / a - 1 > 0.005
    assert lo <= 11.9 * 1.0005  # the small-amplitude frequency lies inside
    fits = [d.fit for d in m.decays if d.fit is not None]
    narrowest = min(f.frequency_ci95_hz[1] - f.frequency_ci95_hz[0] for f in fits)
    assert hi - lo > 3 * narrowest
    others = [x for x in an.modes if x is not m]
    assert all(x.amplitude is None or not x.amplitude.frequency_drifts for x in others)


def test_dc_steps_and_drift_are_never_modes_and_the_impacts_are_found():
    s = small_system()
    h = hammer_record(s, fs=7300.0, duration_s=12.0, impacts_s=(1.5, 4.0, 8.0), force_N=500.0)
    y = add_mess(h.t_s, h.data, Mess(snr_db=30, dc_steps=6, drift_m_per_s2=2.0, seed=4))
    an = analyse_record(clean_record("steps", h.t_s, y, list(h.channels), ["m/s^2"] * 3))
    assert an.kind == "hammer"
    np.testing.assert_allclose(an.excitation.times_s, (1.5, 4.0, 8.0), atol=2e-3)
    assert sorted(round(m.frequency_hz) for m in an.modes) == [12, 17, 31]
    # every impact gave estimates: three impacts × channels carrying the mode
    m = an.modes[0]
    assert {d.impact for d in m.decays if d.fit is not None} == {1, 2, 3}


def test_noise_floor_comes_from_before_the_impact():
    """The second hammer test of the issue: a quiet pre-trigger part gives the in-band
    floor; the impact does not inflate it, so the decay windows are seconds, not zero."""
    s = small_system()
    h = hammer_record(s, fs=7300.0, duration_s=12.0, impacts_s=(3.0,), force_N=500.0)
    y = add_mess(h.t_s, h.data, Mess(snr_db=20, seed=5))
    an = analyse_record(clean_record("quiet start", h.t_s, y, list(h.channels), ["m/s^2"] * 3))
    assert an.noise_source == "before the first impact"
    for m in an.modes:
        w = [d.fit.window_s[1] - d.fit.window_s[0] for d in m.decays if d.fit is not None]
        assert w and max(w) > 1.0


def test_clipped_impacts_start_the_windows_after_the_clipping():
    rec = hammer_case(small_system(), 30, 2, clip=0.3)
    assert any("clipped" in n for n in rec.notes)
    an = analyse_record(rec)
    assert sorted(round(m.frequency_hz) for m in an.modes) == [12, 17, 31]
    for m, z in zip(an.modes, small_system().damping_ratios):
        assert abs(m.zeta / z - 1) < 0.05


def test_mains_lines_in_the_band_are_not_modes():
    s = small_system()
    a = ambient_record(s, fs=400.0, duration_s=300.0, seed=3)
    y = add_mess(a.t_s, a.data, Mess(snr_db=20, hum_db=10.0, seed=3))
    an = analyse_record(clean_record("hum", a.t_s, y, list(a.channels), ["m/s^2"] * 3), band_hz=(0.5, 80.0))
    assert an.mains_hz == (50.0, 60.0)
    assert all(min(abs(m.frequency_hz - 50), abs(m.frequency_hz - 60)) > 0.5 for m in an.modes)
    assert sorted(round(m.frequency_hz) for m in an.modes) == [12, 17, 31]


def test_an_ambient_record_is_recognised_and_a_decay_analysis_refused():
    rec = ambient_case(small_system(), 20, 0)
    assert analyse_record(rec).kind == "ambient"
    with pytest.raises(ProblemError, match="holds no free decay"):
        analyse_record(rec, method="decay")


def test_another_bridge_against_the_default_problem_is_unpaired_and_exit_1(tmp_path, capsys):
    """The issue's first hammer test: a 12 Hz mode near the model's 10.9 Hz mode 7. It is
    found, reported unpaired with its frequency, damping and shape, nothing reaches the
    problem file, and the command exits 1 naming why."""
    from ribbonopt.cli.main import main

    rec = hammer_case(small_system(), 30, 0)
    f = write_record(tmp_path / "other.lvm", rec.t_s, rec.data, rec.channels, "lvm-comma-one")
    out = tmp_path / "out"
    rc = main(["identify", "problems/tub_setup_a.toml", "--record", str(f), "--results", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 1 and "does not match this model" in err and "Traceback" not in err, err
    js = json.loads((out / "tub_setup_a" / "identification" / "identification.json").read_text())
    assert sorted(round(u["frequency_hz"]) for u in js["unpaired_modes"]) == [12, 17, 31]
    assert all(u["zeta"] > 0 and len(u["shape"]) == 3 for u in js["unpaired_modes"])
    assert js["modal_damping"] == {} and js["refused"]
    assert not (out / "tub_setup_a" / "identification" / "tub_setup_a_identified.toml").exists()


def test_a_mode_the_model_lacks_is_unpaired_beside_paired_ones(default_problem, tmp_path):
    """The bridge with a torsional mode at 7.7 Hz the plate chain does not have: with the
    channels' deck positions the model modes pair by frequency and MAC, and those asked
    for get their damping; the extra mode is reported, not written."""
    from ribbonopt.identify.stage import identify
    from ribbonopt.problem.loader import load_problem

    pos = (2.3, 4.9, 8.1, 10.9)
    s = system_from_problem(default_problem, pos, extra_modes=[(7.7, 0.012, [0.8, -0.3, 0.5, -0.9])])
    a = ambient_record(s, fs=100.0, duration_s=3600.0, seed=4)
    y = add_mess(a.t_s, a.data, Mess(snr_db=30, seed=4))
    f = write_record(tmp_path / "amb.csv", a.t_s, y, s.channels, "csv-tab", unit="mm/s^2")
    text = (tmp_path.parent / "p.toml")
    src = open("problems/tub_setup_a.toml").read()
    src = src.replace("[identification]", "[identification]\nband_hz = [0.5, 15.0]\n"
                      "channel_positions_m = { " + ", ".join(f'"{c}" = {p}' for c, p in zip(s.channels, pos)) + " }")
    text.write_text(src)
    res = identify(load_problem(text), [f])
    assert [round(u.mode.frequency_hz, 1) for u in res.unpaired] == [7.7]
    assert {p.model_mode for p in res.pairings[0]} - {None} == set(range(1, 8))
    assert set(res.modal_damping) == {1, 2, 3}  # the problem's [identification] modes: the rest not written
    for k, v in res.modal_damping.items():
        assert abs(v["zeta"] / res.problem.damping.ratios[k - 1] - 1) < 0.2
    assert not res.missing
