"""Monitoring exports (issue 33, point 6): date-time columns under any header, gaps,
repeats and jitter reported, channels of other quantities recognised by unit, the strain
channel analysed when named, headerless files read with --units.

The files are written the way monitoring systems and Excel write them
(:mod:`ribbonopt.labdata.monitoring`: semicolons and decimal commas, quoted headers, a
byte-order mark, CRLF); the truth is what was written, checked by independent means
(Python's float and datetime, the known sample grid)."""

from __future__ import annotations

import datetime as dt
import json
import math
import re

import numpy as np
import pytest

from ribbonopt.errors import ProblemError
from ribbonopt.identify.quantities import G0, match_unit
from ribbonopt.identify.readers.cells import parse_numbers, split_cells
from ribbonopt.identify.records import read_record, read_records
from ribbonopt.labdata.monitoring import DIALECTS, MonitoringRecord, monitoring_record, write_monitoring

FS = 100.0


@pytest.fixture(scope="module")
def mon():
    return monitoring_record(duration_s=120.0, fs=FS, seed=4)


def _as_written(v, t):
    """The column as the file holds it (7 digits, through Python's float), less its
    least-squares line (numpy's polyfit): what the cleaning must give."""
    x = np.char.mod("%.7g", v).astype(float)
    return x - np.polyval(np.polyfit(t - t.mean(), x, 1), t - t.mean())


def _python_seconds(cells):
    """Seconds from the first stamp by Python's datetime (an independent reader)."""
    def one(c):
        c = c.replace(",", ".").replace("Z", "+00:00")
        if c[2] == ".":  # dd.mm.yyyy
            c = f"{c[6:10]}-{c[3:5]}-{c[0:2]}{c[10:]}"
        return dt.datetime.fromisoformat(c)
    ts = [one(c) for c in cells]
    return np.array([(x - ts[0]).total_seconds() for x in ts])


# the eight variants of the issue, each in another dialect, and a day-first German one
VARIANTS = [("iso-t", "comma", 3), ("iso-space", "excel", 3), ("iso-z", "tab", 3), ("iso-offset", "excel", 6),
            ("iso-offset-compact", "semicolon-decimal-comma", 3), ("iso-z", "comma", 9), ("epoch-s", "excel", 3),
            ("epoch-ms", "semicolon-decimal-comma", 3), ("day-first", "excel", 3)]


def test_date_time_variants_read_to_the_same_seconds_and_samples(mon, tmp_path):
    recs = {}
    for k, (time, dialect, digits) in enumerate(VARIANTS):
        f = write_monitoring(tmp_path / f"m{k}.csv", mon, time=time, dialect=dialect, digits=digits)
        recs[time, dialect, digits] = read_record(f)
        # the time cells as written, through Python's own ISO reader
        if not time.startswith("epoch"):
            raw = f.read_bytes().decode("utf-8-sig").splitlines()[1:]
            sep = {"comma": ",", "tab": "\t"}.get(dialect, ";")
            ref = _python_seconds([r.split(sep)[0].strip('"') for r in raw])
            np.testing.assert_allclose(recs[time, dialect, digits].t_s - recs[time, dialect, digits].t_s[0], ref,
                                       atol=1e-9)
    n = mon.t_s.size
    first = recs[VARIANTS[0]]
    for key, r in recs.items():
        # the same instants: the 100 Hz grid the record was sampled on, from its first sample
        assert r.t_s.size == n, key
        np.testing.assert_allclose(r.t_s - r.t_s[0], np.arange(n) / FS, atol=1e-9, err_msg=str(key))
        # the same samples (what was written, in m/s²); epoch seconds shift the detrend's time origin only
        np.testing.assert_allclose(r.data, first.data, rtol=0, atol=1e-12 * np.std(first.data[:, 0]), err_msg=str(key))
        assert r.time_base.jitter_max_s == 0 and not r.time_base.gaps, key  # ms rounding is not jitter
    # the same start: a zone is applied (UTC 06:00), a clock without one is taken as written (08:00 local)
    starts = {k: np.datetime64(r.time_base.start.rstrip("Z")) for k, r in recs.items()}
    utc = [starts[k] for k in starts if k[0] in ("iso-z", "iso-offset", "iso-offset-compact", "epoch-s", "epoch-ms")]
    local = [starts[k] for k in starts if k[0] in ("iso-t", "iso-space", "day-first")]
    assert len(set(utc)) == 1 and len(set(local)) == 1
    assert local[0] - utc[0] == np.timedelta64(2, "h")


def test_python_isoformat_drops_the_fraction_on_whole_seconds(tmp_path):
    # datetime.isoformat() writes 08:00:01 but 08:00:01.010000: rows of two lengths
    t0 = dt.datetime(2024, 6, 10, 8, 0, 0)
    rows = [f"{(t0 + dt.timedelta(milliseconds=10 * k)).isoformat()},{math.sin(0.3 * k):.6f}" for k in range(1000)]
    f = tmp_path / "py.csv"
    f.write_text("timestamp,acc [m/s^2]\n" + "\n".join(rows) + "\n")
    r = read_record(f)
    np.testing.assert_allclose(r.t_s, np.arange(1000) / FS, atol=1e-9)
    assert r.time_base.start == "2024-06-10T08:00:00.000000"


def test_a_gap_is_reported_and_the_record_split_at_it(mon, tmp_path):
    keep = (mon.t_s < 40.0) | (mon.t_s >= 42.5)  # 250 samples lost
    gapped = MonitoringRecord(mon.t_s[keep], tuple((n, u, v[keep]) for n, u, v in mon.columns), mon.frequencies_hz,
                              mon.damping_ratios)
    f = write_monitoring(tmp_path / "gap.csv", gapped, time="iso-z", dialect="excel")
    recs = read_records(f)
    assert [r.source for r in recs] == [f"{f}#part1", f"{f}#part2"]
    assert recs[0].t_s.size == 4000 and recs[1].t_s.size == mon.t_s.size - 4000 - 250
    (g,) = recs[0].time_base.gaps
    assert g.missing == 250 and g.at_s == pytest.approx(39.99) and g.length_s == pytest.approx(2.51)
    for r in recs:
        prov = r.provenance()
        assert any("gap" in w and "250 samples missing" in w for w in prov["warnings"])
        assert prov["time_base"]["gaps"][0]["missing_samples"] == 250
        assert json.loads(json.dumps(prov))  # the JSON the stage writes
    with pytest.raises(ProblemError, match="read them with read_records"):
        read_record(f)


def test_a_short_gap_is_interpolated_over_only_when_asked(mon, tmp_path):
    keep = np.ones(mon.t_s.size, bool)
    keep[3000:1003 * 3] = False  # 9 samples lost: more than resample fills
    keep[6000:6003] = False  # 3 samples lost: resample fills them
    gapped = MonitoringRecord(mon.t_s[keep], tuple((n, u, v[keep]) for n, u, v in mon.columns), mon.frequencies_hz,
                              mon.damping_ratios)
    f = write_monitoring(tmp_path / "gaps.csv", gapped, time="iso-t", dialect="comma")
    plain = read_records(f)
    assert len(plain) == 3 and [len(r.time_base.gaps) for r in plain] == [2, 2, 2]
    filled = read_records(f, resample=True)
    assert len(filled) == 2  # split at the 9-sample gap, filled over the 3-sample one
    assert filled[1].t_s.size == mon.t_s.size - 3009 and filled[1].time_base.resampled
    np.testing.assert_allclose(np.diff(filled[1].t_s), 1 / FS, rtol=1e-9)


def test_repeats_and_jitter_are_reported_and_the_samples_kept_unless_resampling_is_asked(mon, tmp_path):
    rng = np.random.default_rng(7)
    n = mon.t_s.size
    t = mon.t_s + rng.uniform(-2e-3, 2e-3, n)  # a logging PC's clock: ±2 ms around the converter's grid
    t[5001] = t[5000]  # a stamp repeated, with the next sample
    cols = [(nm, u, v.copy()) for nm, u, v in mon.columns]
    # a row written twice: the same stamp and the same samples
    t = np.insert(t, 9001, t[9000])
    cols = tuple((nm, u, np.insert(v, 9001, v[9000])) for nm, u, v in cols)
    f = write_monitoring(tmp_path / "jitter.csv", MonitoringRecord(t, cols, mon.frequencies_hz, mon.damping_ratios),
                         time="iso-offset", dialect="semicolon-decimal-comma", digits=6)
    r = read_record(f)
    tb = r.time_base
    assert tb.duplicate_rows == 1 and tb.repeated_stamps == 1 and not tb.gaps
    # the repeated stamp sits a step (10 ms ± 2 ms) off the grid: the largest deviation
    assert 7e-3 < tb.jitter_max_s < 12.5e-3
    warn = r.provenance()["warnings"]
    assert any("written twice" in w for w in warn) and any("repeated time stamps" in w for w in warn)
    assert any("jitter" in w and "taken as uniform" in w for w in warn)
    # taken as uniform: every sample kept as written, on the grid of the mean step
    assert r.t_s.size == n and not tb.resampled
    x = G0 * _as_written(mon.columns[0][2], r.t_s)
    assert np.max(np.abs(r.data[:, 0] - x)) < 1e-9 * np.std(x)
    rs = read_record(f, resample=True)
    assert rs.time_base.resampled and any("resampled from the stamps" in w for w in rs.provenance()["warnings"])
    assert np.max(np.abs(rs.data[:, 0] - r.data[:, 0])) > 1e-3 * np.std(r.data[:, 0])  # interpolated, not copied


def test_time_going_backwards_is_refused_naming_the_sample(mon, tmp_path):
    t = mon.t_s.copy()
    t[700] = t[690]
    f = write_monitoring(tmp_path / "back.csv", mon, time="iso-t", t_s=t)
    with pytest.raises(ProblemError, match="backwards at sample 700"):
        read_records(f)


def test_the_monitoring_export_uses_acceleration_and_lists_the_rest(mon, tmp_path, capsys):
    from ribbonopt.cli.main import main

    f = write_monitoring(tmp_path / "export.csv", mon, time="iso-space", dialect="excel")
    r = read_record(f)
    assert r.channels == ("Acc_Z",) and r.quantities == ("acceleration",)
    assert r.skipped == ("Strain_1 [µm/m] (strain)", "Cable_force [kN] (force)", "Incl_X [deg] (inclination)")
    x = G0 * _as_written(mon.columns[0][2], r.t_s)  # g → m/s², less offset and trend
    assert np.max(np.abs(r.data[:, 0] - x)) < 1e-9 * np.std(x)
    rc = main(["identify", "problems/tub_setup_a.toml", "--record", str(f), "--no-figures",
               "--results", str(tmp_path / "out")])
    out = capsys.readouterr()
    assert rc in (0, 1) and "Traceback" not in out.err, out.err
    flat = " ".join(out.out.split())  # the console wraps long lines
    assert flat.count("skipped") == 1, out.out
    line = flat[flat.index("channels skipped"):].split(" warning:")[0]
    assert all(c in line for c in ("Strain_1 [µm/m] (strain)", "Cable_force [kN] (force)", "Incl_X [deg] (inclination)"))


def test_channel_names_a_strain_channel_and_its_mode_is_found(tmp_path, capsys):
    from ribbonopt.cli.main import main

    # the export: 12 minutes at 100 Hz; the accelerometer sits on a node of the
    # 4.3 Hz mode, the strain gauge sees it
    mon = monitoring_record(duration_s=720.0, fs=FS, seed=4)
    f = write_monitoring(tmp_path / "export.csv", mon, time="iso-z", dialect="semicolon-decimal-comma")
    strain = read_record(f, channels=["Strain_1"])
    assert strain.quantities == ("strain",)
    s = 1e-6 * _as_written(mon.columns[1][2], strain.t_s)  # µm/m → m/m
    assert np.max(np.abs(strain.data[:, 0] - s)) < 1e-9 * np.std(s)
    rc = main(["identify", "problems/tub_setup_a.toml", "--record", str(f), "--channel", "Strain_1", "--band", "0.5:20",
               "--no-figures", "--json", "--results", str(tmp_path / "out")])
    out = capsys.readouterr()
    assert rc in (0, 1) and "Traceback" not in out.err, out.err
    js = json.loads(out.out)
    (rec,) = js["records"]
    assert rec["channels"] == ["Strain_1"] and rec["quantities"] == ["strain"] and rec["analysis"]["method"] == "ssi"
    f2, z2 = float(mon.frequencies_hz[1]), float(mon.damping_ratios[1])
    # SSI on 12 min of ambient response: frequency within 0.5 %, the true damping inside its interval
    near = [m for m in rec["analysis"]["modes"] if abs(m["frequency_hz"] / f2 - 1) < 0.005]
    assert len(near) == 1 and near[0]["zeta_ci95"][0] <= z2 <= near[0]["zeta_ci95"][1], rec["analysis"]["modes"]


def test_a_named_channel_that_is_not_there_is_refused_listing_every_channel(mon, tmp_path):
    f = write_monitoring(tmp_path / "export.csv", mon)
    with pytest.raises(ProblemError, match=r"no channel 'Strain_2'.*Strain_1 \[µm/m\] \(strain\)"):
        read_record(f, channels=["Strain_2"])


def test_headerless_csv_needs_units_and_reads_with_them(tmp_path, capsys):
    from ribbonopt.cli.main import main

    t = np.arange(3000) / 200.0
    y = np.column_stack([0.01 * np.sin(2 * np.pi * 2.1 * t), 0.02 * np.cos(2 * np.pi * 2.1 * t),
                         0.01 * np.sin(2 * np.pi * 3.3 * t)])
    f = tmp_path / "bare.csv"
    f.write_text("\r\n".join(";".join([f"{a:.3f}"] + [f"{v:.6f}".replace(".", ",") for v in row])
                             for a, row in zip(t, y)) + "\r\n")
    rc = main(["identify", "problems/tub_setup_a.toml", "--record", str(f), "--results", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "--units s,g,g,g" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    r = read_record(f, units=["s", "g", "g", "g"])
    assert r.channels == ("ch1", "ch2", "ch3") and r.sample_rate_hz == pytest.approx(200.0)
    want = np.column_stack([G0 * _as_written(np.round(y[:, j], 6), t) for j in range(3)])
    np.testing.assert_allclose(r.data, want, rtol=0, atol=1e-12)
    with pytest.raises(ProblemError, match="gives 3 units"):
        read_record(f, units=["s", "g", "g"])
    rc = main(["identify", "problems/tub_setup_a.toml", "--record", str(f), "--units", "s,g,furlong,g",
               "--results", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "furlong" in err and "Traceback" not in err


def test_every_unit_of_every_quantity_converts_by_value():
    cases = {"µm/m": ("strain", 1e-6), "um/m": ("strain", 1e-6), "µε": ("strain", 1e-6), "ustrain": ("strain", 1e-6),
             "m/m": ("strain", 1.0), "N": ("force", 1.0), "kN": ("force", 1e3), "deg": ("inclination", math.pi / 180),
             "rad": ("inclination", 1.0), "mrad": ("inclination", 1e-3), "°C": ("temperature", 1.0),
             "degC": ("temperature", 1.0), "K": ("temperature", 1.0), "m": ("displacement", 1.0),
             "mm": ("displacement", 1e-3), "µm": ("displacement", 1e-6), "g": ("acceleration", G0),
             "mg": ("acceleration", G0 / 1000), "m/s²": ("acceleration", 1.0)}
    for label, (q, factor) in cases.items():
        m = match_unit(label)
        assert m is not None and m.quantity.name == q and m.factor == pytest.approx(factor, rel=1e-15), label
    assert match_unit("°C").offset == 273.15 and match_unit("K").offset == 0
    assert match_unit("furlong") is None


def test_cells_read_as_python_reads_them():
    rng = np.random.default_rng(11)
    v = rng.standard_normal(4000) * 10.0 ** rng.integers(-9, 9, 4000)
    cells = [f"{x:.7g}" for x in v] + [f"{x:.9e}" for x in v] + [f"{x:.5f}" for x in v] + \
        ["-0", "+1.", ".25", "1E+05", "-3.5e-2", ' "7" ', "NaN", "-inf", "12345678901234567890", "0.000"]
    c = split_cells(("\n".join(cells) + "\n").encode(), ",", 1, 1, "t")
    got = parse_numbers(c, [0], "t", ["a"])[:, 0]
    want = np.array([float(x.strip().strip('"')) for x in cells])
    assert np.array_equal(got, want, equal_nan=True)  # bit for bit: one correctly rounded operation
    for bad in ("1.2.3", "1-2", "e5", "1e", "--1", "1e5e3", ".", "1e-+3", "0x10"):
        with pytest.raises(ProblemError, match=re.escape(f"line 3, column 'a': '{bad}' is not a number")):
            parse_numbers(split_cells(f"1\n2\n{bad}\n".encode(), ";", 1, 1, "t"), [0], "t", ["a"])


@pytest.mark.parametrize("dialect", DIALECTS)
def test_a_column_count_that_changes_is_refused_naming_the_line(mon, tmp_path, dialect):
    f = write_monitoring(tmp_path / "m.csv", mon, dialect=dialect)
    lines = f.read_bytes().split(b"\n")
    sep = {"comma": b",", "tab": b"\t"}.get(dialect, b";")
    lines[10] = lines[10].rsplit(sep, 1)[0]
    f.write_bytes(b"\n".join(lines))
    with pytest.raises(ProblemError, match="line 11 has 4 columns; the header has 5"):
        read_record(f)
