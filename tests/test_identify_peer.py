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


def _compare(an, peer, truth_hz):
    real = [(f, z) for f, z in peer if min(abs(f / t - 1) for t in truth_hz) < 0.01]
    assert real, peer
    for f, z in real:
        m = min(an.modes, key=lambda m: abs(m.frequency_hz - f))
        assert abs(m.frequency_hz / f - 1) < 2e-3, (f, m.frequency_hz)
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
