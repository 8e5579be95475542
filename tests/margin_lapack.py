"""The check that a design's reported margins are where the closed loop's LAPACK
eigenvalues put each mode on its floor (shared by the margin-goal and shipped-box tests)."""

from __future__ import annotations

import numpy as np

__all__ = ["assert_margins_where_lapack_crosses"]


def _lapack_zeta(res, row, params):
    from ribbonopt.control.checks.certify import verify_design

    v = verify_design([res.plants.sampled[row]], params)
    assert v.max_mismatch < 1e-6  # the continued poles are eigenvalues of the full loop
    return v.zeta[0]


def assert_margins_where_lapack_crosses(res, min_delay_s: float = 0.0, min_gain: float = 1.0) -> int:
    """For every mode with a finite reported margin, at its worst nominal scenario: above
    its floor one sample short of the reported extra delay and below it one sample beyond
    (1 ms), likewise 3 % either side of the reported gain factor; every margin at least
    ``min_delay_s`` and ``min_gain``. Returns how many margins were checked."""
    m, p = res.margins, res.params
    nom = res.plants.nominal_rows
    Ts, g0 = p.sample_time_s, p.gains_Ns_per_m[0]
    checked = 0
    for j in range(m.floors.size):
        if np.isfinite(m.extra_delay_to_floor_s[:, j]).any():
            s = int(np.argmin(m.extra_delay_to_floor_s[:, j]))
            d = float(m.extra_delay_to_floor_s[s, j])
            assert d >= min_delay_s - 1e-12, (j, d)
            k = int(np.floor(d / Ts))
            above = _lapack_zeta(res, nom[s], p.with_(delay_s=p.delay_s + k * Ts))
            below = _lapack_zeta(res, nom[s], p.with_(delay_s=p.delay_s + (k + 1) * Ts))
            assert above[j] >= m.floors[j] - 1e-9 and below[j] < m.floors[j] + 1e-9, (j, s, d)
            checked += 1
        if np.isfinite(m.gain_up_to_floor[:, j]).any():
            s = int(np.argmin(m.gain_up_to_floor[:, j]))
            f = float(m.gain_up_to_floor[s, j])
            assert f >= min_gain, (j, f)
            above = _lapack_zeta(res, nom[s], p.with_(gains_Ns_per_m=(g0 * f / 1.03,)))
            below = _lapack_zeta(res, nom[s], p.with_(gains_Ns_per_m=(g0 * f * 1.03,)))
            assert above[j] >= m.floors[j] - 1e-9 and below[j] < m.floors[j] + 1e-9, (j, s, f)
            checked += 1
    return checked
