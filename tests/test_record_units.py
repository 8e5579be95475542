"""Unit conversions checked by value on every channel (issue 17, part 4): one signal
written in g, mg, mm/s² and m/s², with time in ms, reads back as the same m/s² with the
standard gravity 9.80665 m/s² (ISO 80000-3), on a 1 ms grid."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.identify.records import read_record

G0 = 9.80665  # m/s² per g, by definition


def test_every_unit_converts_by_value(tmp_path):
    fs = 1000.0
    t = np.arange(4000) / fs
    a = 0.05 * np.sin(2 * np.pi * 1.33 * t) * np.exp(-0.05 * t) + 0.01 * np.sin(2 * np.pi * 5.1 * t)  # m/s²
    cols = {"g": a / G0, "mg": 1e3 * a / G0, "mm/s^2": 1e3 * a, "m/s^2": a}
    head = "time [ms]," + ",".join(f"acc_{i} [{u}]" for i, u in enumerate(cols))
    rows = "\n".join(",".join([f"{1e3 * ti:.3f}"] + [f"{c[k]:.10e}" for c in cols.values()]) for k, ti in enumerate(t))
    f = tmp_path / "units.csv"
    f.write_text(head + "\n" + rows + "\n")
    rec = read_record(f)
    assert rec.sample_rate_hz == pytest.approx(fs, rel=1e-9)  # ms read as ms, not as s
    ref = rec.data[:, 3]
    for j, unit in enumerate(cols):
        # the same signal within the 11 digits written, after the same detrend on every channel
        assert np.max(np.abs(rec.data[:, j] - ref)) <= 1e-9 * np.max(np.abs(ref)), unit
    # and the m/s² channel is the signal itself, less the offset and trend the cleaning removes
    detrended = a - np.polyval(np.polyfit(t, a, 1), t)
    assert np.max(np.abs(ref - detrended)) < 1e-6 * np.max(np.abs(a))
    # a 5 % error in the g constant would show 500 times above the check's tolerance
    assert 0.05 * np.max(np.abs(ref)) > 500 * 1e-9 * np.max(np.abs(ref))
