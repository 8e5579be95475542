"""Peer test: the same records through pyOMA2's SSI-cov (test-only extra ``pyoma-2``).

On the modes both find, frequencies agree within 0.2 % and damping within 10 %, and
ribbonopt finds every mode of the system that pyOMA2 finds. pyOMA2's automatic
clustering keeps noise clusters as well (see tests/peer_pyoma.py); those are counted,
not compared.
"""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.identify.spectra import decimate_to_band
from ribbonopt.identify.survey import analyse_record
from ribbonopt.labdata.accuracy import ambient_case, hammer_case, small_system

pytest.importorskip("pyoma2")
pytestmark = pytest.mark.slow  # pyOMA2's clustering takes 10–20 s a record
from peer_pyoma import pyoma_ssi_modes  # noqa: E402


def _compare(an, peer, truth_hz, f_tol=2e-3):
    real = [(f, z) for f, z in peer if min(abs(f / t - 1) for t in truth_hz) < 0.01]
    assert real, peer
    for f, z in real:
        m = min(an.modes, key=lambda m: abs(m.frequency_hz - f))
        assert abs(m.frequency_hz / f - 1) < f_tol, (f, m.frequency_hz)
        assert abs(m.zeta / z - 1) < 0.10, (f, z, m.zeta)
    return len(real), len(peer) - len(real)


@pytest.mark.parametrize("seed", [0, 1])
def test_ambient_record_agrees_with_pyoma2(seed):
    s = small_system()
    rec = ambient_case(s, 20, seed)
    an = analyse_record(rec)
    y = np.column_stack([rec.channel(c) for c in rec.channels])
    peer = pyoma_ssi_modes(y, rec.sample_rate_hz, block_rows=an.ssi.block_rows, max_order=80, band_hz=an.band_hz)
    both, noise = _compare(an, peer, s.frequencies_hz)
    assert both == 3


def test_hammer_record_agrees_with_pyoma2():
    s = small_system()
    rec = hammer_case(s, 20, 0)
    an = analyse_record(rec)
    k0 = int(an.analysed_from_s * rec.sample_rate_hz)
    y = np.column_stack([rec.channel(c) for c in rec.channels])[k0:]
    yd, fsd = decimate_to_band(y, rec.sample_rate_hz, an.band_hz[1])
    peer = pyoma_ssi_modes(yd, fsd, block_rows=an.ssi.block_rows, max_order=80, band_hz=an.band_hz)
    both, _ = _compare(an, peer, s.frequencies_hz)
    assert both == 3


def test_the_models_own_release_agrees_with_pyoma2(default_problem):
    """The issue's case: the synthetic free decay of the default bridge at 30 dB (channels
    at the quarter points and midspan, where mode 4 has its nodes: neither finds it)."""
    from ribbonopt.identify.records import clean_record
    from ribbonopt.labdata.release import add_noise, synthetic_decay

    L = default_problem.bridge.length_m
    d = synthetic_decay(default_problem, positions_m=(0.25 * L, 0.5 * L, 0.75 * L))
    rec = clean_record("release", d.t_s, add_noise(d.data, 30, np.random.default_rng(0)), list(d.channels),
                       ["m/s^2"] * 3)
    an = analyse_record(rec, band_hz=(0.5, 12.0))
    k0 = int(an.analysed_from_s * rec.sample_rate_hz)
    y = np.column_stack([rec.channel(c) for c in rec.channels])[k0:]
    yd, fsd = decimate_to_band(y, rec.sample_rate_hz, an.band_hz[1])
    peer = pyoma_ssi_modes(yd, fsd, block_rows=an.ssi.block_rows, max_order=80, band_hz=an.band_hz)
    truth = [f for k, f in enumerate(d.true_hz) if k != 3]
    both, _ = _compare(an, peer, truth)
    assert both == 6


def _whole(rec, band_hz):
    y = np.column_stack([rec.channel(c) for c in rec.channels])
    return decimate_to_band(y, rec.sample_rate_hz, band_hz[1])


def test_a_forced_record_agrees_with_pyoma2():
    """Issue 33's roller/shaker case: a shaker's random drive with its motor's harmonics
    (4 min here) and a free tail of one second. auto tells it forced, uses SSI-cov, and
    agrees with pyOMA2's SSI-cov on the same record."""
    from ribbonopt.labdata.hard import shaker

    c = shaker(20, 0, duration_s=240.0)
    an = analyse_record(c.record)
    assert an.kind == "forced" and an.method == "ssi"
    yd, fsd = _whole(c.record, an.band_hz)
    peer = pyoma_ssi_modes(yd, fsd, block_rows=an.ssi.block_rows, max_order=80, band_hz=an.band_hz)
    both, _ = _compare(an, peer, c.truth_hz)
    assert both == 3


@pytest.mark.parametrize("seed", [0, 1])
def test_a_short_hammer_record_agrees_with_pyoma2(seed):
    """Issue 33's short hammer records (9 s at 6.4 kHz, a first mode softening 2.5 % with
    amplitude, one channel at its node). The linear modes: ribbonopt's SSI-cov agrees
    with pyOMA2's on the whole record (0.2 %, 10 %). The drifting mode has no single
    damping for SSI-cov (the two implementations gave 1.96 against 1.74 % and 2.13
    against 2.92 % for a truth of 1.92 and 2.16 %): there auto, which uses the decay
    analysis, is held to the truth (0.5 % of the frequency range, 20 % in ζ) and to being
    no further from it than pyOMA2."""
    from ribbonopt.labdata.hard import short_hammer

    c = short_hammer(20, seed)
    an = analyse_record(c.record, method="ssi")
    yd, fsd = _whole(c.record, an.band_hz)
    peer = pyoma_ssi_modes(yd, fsd, block_rows=an.ssi.block_rows, max_order=80, band_hz=an.band_hz)
    both, _ = _compare(an, peer, c.truth_hz[1:])
    assert both == 2
    (lo, hi), z1 = c.truth_range_hz[0], c.truth_zeta[0]
    first = [(f, z) for f, z in peer if 0.99 * lo <= f <= 1.01 * hi]
    assert first, peer
    auto = analyse_record(c.record)
    assert auto.kind == "hammer"
    m = min((m for m in auto.modes if m.estimated), key=lambda m: abs(m.frequency_hz - 0.5 * (lo + hi)))
    assert 0.995 * lo <= m.frequency_hz <= 1.005 * hi
    assert abs(m.zeta / z1 - 1) < 0.2
    assert abs(m.zeta / z1 - 1) <= abs(first[0][1] / z1 - 1) + 0.01, (m.zeta, first)
    for f, _ in peer:
        if min(abs(f / t - 1) for t in c.truth_hz[1:]) < 0.01:
            assert any(x.estimated and abs(x.frequency_hz / f - 1) < 0.005 for x in auto.modes), (f, auto.modes)
