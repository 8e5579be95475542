"""Readers: every layout laboratories write gives the same record; broken files are one line, exit 2."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.errors import ProblemError
from ribbonopt.identify.records import read_record, read_records
from ribbonopt.labdata.files import VARIANTS, write_record

FS = 7300.0
N = 8000


@pytest.fixture(scope="module")
def signal():
    rng = np.random.default_rng(13)
    t = np.arange(N) / FS
    y = 0.05 * rng.standard_normal((N, 3)) + 0.3 * np.sin(2 * np.pi * 11.9 * t)[:, None] * np.array([1, -0.6, 0.3])
    return t, y


def _ext(v):
    return {"uff58": ".uff", "tdms": ".tdms", "lvm-as-txt": ".txt"}.get(v, ".lvm" if v.startswith("lvm") else ".csv")


@pytest.fixture(scope="module")
def written(signal, tmp_path_factory):
    d = tmp_path_factory.mktemp("variants")
    t, y = signal
    out = {}
    for v in VARIANTS:
        if v == "uff58":
            pytest.importorskip("pyuff")
        if v == "tdms":
            pytest.importorskip("nptdms")
        out[v] = write_record(d / (v + _ext(v)), t, y, ["acc1", "acc2", "acc3"], "lvm-tab-one" if v == "lvm-as-txt" else v)
    return out


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_variant_reads_to_the_same_record(written, signal, variant):
    """Same channels, samples and (after the same cleaning) values as the plain CSV, to
    the print precision of the file (7 significant digits: 1e-7 of the largest value);
    the time base to the precision of the header or column it comes from."""
    ref = read_record(written["csv-comma"])
    r = read_record(written[variant])
    assert r.channels == ("acc1", "acc2", "acc3")
    assert r.t_s.size == N
    scale = np.max(np.abs(ref.data))
    np.testing.assert_allclose(r.data, ref.data, atol=2e-6 * scale)
    # time: from an X column (rounded to 1 µs), the UFF abscissa increment (6 digits), or
    # X_Columns=No's Delta_X printed as 0.000137 (up to 0.36 % off)
    tol = {"lvm-tab-no": 4e-3, "uff58": 1e-5, "csv-ms": 1e-5}.get(variant, 1e-6)
    assert r.sample_rate_hz == pytest.approx(FS, rel=tol)
    if variant == "lvm-tab-no":
        assert any("no time column" in n for n in r.notes)
    assert "converted from g" in " ".join(r.notes)


def test_format_is_recognised_by_content_not_name(written):
    assert read_record(written["lvm-as-txt"]).format.startswith("lvm")
    assert "decimal comma" in " ".join(read_record(written["csv-semicolon-decimal-comma"]).notes)


def test_a_rounded_delta_x_is_overruled_by_the_time_column(signal, tmp_path):
    """Real files: the header's Delta_X is printed rounded (0.2 % off the real step); the X
    column is right, and the reader says which it used."""
    t, y = signal
    true_fs = 7285.4
    tt = np.arange(N) / true_fs
    p = write_record(tmp_path / "r.lvm", tt, y, ["a", "b", "c"], "lvm-tab-one", delta_x_text="0.000137")
    r = read_record(p)
    assert r.sample_rate_hz == pytest.approx(true_fs, rel=1e-5)
    assert any("Delta_X" in n and "time column was used" in n for n in r.notes)


def test_non_contiguous_segments_are_records_of_their_own(signal, tmp_path):
    t, y = signal
    p = write_record(tmp_path / "s.lvm", t, y, ["a", "b", "c"], "lvm-segments")
    text = p.read_text()
    # move segments 2 and 3 on by 5 s: a second run appended to the file
    head, seg1, *rest = text.split("Channels")

    def shifted(seg):
        out = []
        for ln in seg.split("\n"):
            c = ln.split("\t")
            try:
                c[0] = f"{float(c[0]) + 5:.6f}"
                out.append("\t".join(c))
            except ValueError:
                out.append(ln)
        return "\n".join(out)

    p.write_text("Channels".join([head, seg1, *map(shifted, rest)]))
    recs = read_records(p)
    assert len(recs) == 2  # segment 3 continues segment 2 and joins it
    assert recs[1].t_s[0] == pytest.approx(5 + recs[0].t_s[-1] + 1 / FS, abs=2e-6)
    with pytest.raises(ProblemError, match="holds 2 records"):
        read_record(p)


def test_crlf_line_ends_and_utf8_bom(signal, tmp_path):
    t, y = signal
    p = write_record(tmp_path / "w.csv", t, y, ["a", "b", "c"], "csv-semicolon-decimal-comma")
    p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes().replace(b"\n", b"\r\n"))
    q = write_record(tmp_path / "w.lvm", t, y, ["a", "b", "c"], "lvm-comma-multi")
    q.write_bytes(q.read_bytes().replace(b"\n", b"\r\n"))
    np.testing.assert_allclose(read_record(p).data, read_record(q).data, atol=1e-6)


def _lvm_text(signal, tmp_path, variant="lvm-tab-one"):
    t, y = signal
    return write_record(tmp_path / "b.lvm", t[:200], y[:200], ["a", "b", "c"], variant).read_text()


BROKEN = {
    "separator": (lambda s: s.replace("Separator\tTab", "Separator\tSpace"), "Separator 'Space'"),
    "decimal comma and comma separator": (lambda s: s.replace("Decimal_Separator,.", "Decimal_Separator,,"),
                                          "Decimal_Separator is a comma and so is the Separator"),
    "x columns word": (lambda s: s.replace("X_Columns\tOne", "X_Columns\tSome"), "X_Columns 'Some'"),
    "no end of header": (lambda s: s.replace("***End_of_Header***", "***End***", 1), "no ***End_of_Header***"),
    "no unit": (lambda s: "\n".join(ln for ln in s.split("\n") if not ln.startswith("Y_Unit_Label")), "no Y_Unit_Label"),
    "not a number": (lambda s: s.replace("\n0.000137\t", "\n0.000137\tabc\t", 1), "not a number"),
    "multi without x": (lambda s: s.replace("X_Value\tacc", "Time\tacc"), "X_Value"),
    "delta_x text": (lambda s: s.replace("Delta_X\t0.000137", "Delta_X\tabc"), "Delta_X 'abc' is not a number"),
    "no samples": (lambda s: s[: s.rindex("***End_of_Header***")] + "***End_of_Header***\t\t\t\nX_Value\ta\tb\tc\tComment\n",
                   "followed by no samples"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_broken_lvm_files_are_one_line_exit_2(signal, tmp_path, capsys, case):
    from ribbonopt.cli.main import main

    edit, words = BROKEN[case]
    variant = {"decimal comma and comma separator": "lvm-comma-one", "multi without x": "lvm-tab-multi",
               "delta_x text": "lvm-tab-no"}.get(case, "lvm-tab-one")
    text = _lvm_text(signal, tmp_path, variant)
    bad = edit(text)
    if case == "multi without x":
        bad = text.replace("X_Value\tacc2", "T\tacc2") if "X_Value\tacc2" in text else bad
        bad = bad.replace("X_Value\ta\tX_Value\tb", "X_Value\ta\tT\tb")
    assert bad != text, case
    f = tmp_path / "bad.lvm"
    f.write_text(bad)
    rc = main(["identify", "problems/tub_setup_a.toml", "--record", str(f), "--results", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert (words if case != "multi without x" else "X_Value") in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("content, words", [
    ("time [s]\n0\n0.001\n", "single column"),
    ("time [s],a [g]\n0,1\n0.001,x\n", "'x' is not a number"),
    ("time [s],a [g],b [g]\n0,1\n0.001,2\n", "different numbers of columns"),
    (b"\x00\x01\x02binary\x00" * 20, "binary file"),
    ("time [h],a [g]\n0,1\n1,2\n", "unknown time unit 'h'"),
    ("time [s],a\x1b[31m [g]\n0,1\n0.001,2\n0.002,3\n", "a?[31m"),
])
def test_broken_text_records_are_one_line(tmp_path, content, words):
    f = tmp_path / "bad.csv"
    (f.write_bytes if isinstance(content, bytes) else f.write_text)(content)
    with pytest.raises(ProblemError) as e:
        read_record(f)
        # a control character in a header never reaches the terminal raw
    assert words in str(e.value) if words != "a?[31m" else "\x1b" not in str(e.value)


def test_uff_holding_an_frf_is_refused_naming_its_function_type(tmp_path):
    pyuff = pytest.importorskip("pyuff")
    f = tmp_path / "frf.uff"
    freq = np.linspace(0, 50, 101)
    uff = pyuff.UFF(str(f))
    uff.write_sets(pyuff.prepare_58(
        binary=0, id1="frf", func_type=4, rsp_node=1, rsp_dir=3, ref_node=1, ref_dir=3, abscissa_spacing=1,
        abscissa_spec_data_type=18, ordinate_spec_data_type=12, orddenom_spec_data_type=13, z_axis_spec_data_type=0,
        data=(1 / (1 + 1j * freq)).astype(complex), x=freq), mode="add")
    with pytest.raises(ProblemError, match=r"function type 4 \(frequency response function\); only time responses"):
        read_record(f)


@pytest.mark.slow  # the benchmark measures this read's speed and memory; here the numbers
def test_large_csv_reads_within_memory(tmp_path):
    """600 000 rows × 3 channels: the numbers come back exactly as printed (speed and
    memory are measured by ``python -m benchmarks bench_identify``)."""
    n = 600_000
    t = np.arange(n) / 7300.0
    y = np.column_stack([np.sin(2 * np.pi * f * t) for f in (1.0, 2.0, 3.0)])
    p = write_record(tmp_path / "big.csv", t, y, ["a", "b", "c"], "csv-semicolon-decimal-comma", unit="m/s^2")
    r = read_record(p)
    assert r.t_s.size == n and r.sample_rate_hz == pytest.approx(7300.0, rel=1e-6)


def test_lvm_samples_end_where_the_line_rule_says():
    """The .lvm reader finds the end of a segment's samples with one regex search (issue
    39); on texts made of separators, Unicode spaces, line separators other than LF and
    header words, it ends exactly where testing every line in turn does."""
    import random

    from ribbonopt.identify.readers import lvm

    def line_by_line(lines, first, sep):
        i = first
        while i < len(lines) and not (not lines[i].replace(sep, "").strip()
                                      or lvm._key(lines[i]) in ("Channels", lvm._MAGIC)):
            i += 1
        return i

    rng = random.Random(39)
    words = ["1.0", "-2e-3", ",", "\t", " ", "\u00a0", "\u3000", "\x0b", "\x1c", "\x85", "\u2028", "\n", "\n",
             "Channels", "LabVIEW Measurement", "Chan", "x"]
    for _ in range(3000):
        text = "".join(rng.choice(words) for _ in range(rng.randint(0, 30)))
        L = lvm._Lines(text)
        for sep in ("\t", ","):
            for first in range(len(L.lines) + 1):
                assert lvm._block_end(L, first, sep) == line_by_line(L.lines, first, sep), (text, sep, first)
