"""Hostile input, the families of issue 34: characters that hide or reorder text, values
no sensor measures, special, huge and sparse files, pathological sizes and counts, and
blocks of missing samples. Each ends with its documented exit status and one line on
stderr, writing nothing when refused (the checks are fuzz_common's, as in test_fuzz.py).
"""


from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from conftest import DEFAULT_PROBLEM
from fuzz_common import BASE, GOOD, GOOD_LINES
from fuzz_common import assert_refused as _assert_refused
from fuzz_common import hidden_chars as _hidden
from fuzz_common import rename_in_base as _rename
from fuzz_common import run_cli as _run
from ribbonopt.cli.main import main

#: Every class of character that can reorder or hide text: a bidi override, embedding,
#: isolate and mark, the Arabic letter mark, zero-width space/joiner, word joiner, BOM,
#: a tag character, a line separator, a C1 control, and a Hangul filler (renders blank).
HIDING = {"RLO U+202E": "\u202e", "LRE U+202A": "\u202a", "PDF U+202C": "\u202c", "RLI U+2067": "\u2067",
          "PDI U+2069": "\u2069", "RLM U+200F": "\u200f", "LRM U+200E": "\u200e", "ALM U+061C": "\u061c",
          "ZWSP U+200B": "\u200b", "ZWJ U+200D": "\u200d", "WJ U+2060": "\u2060", "BOM U+FEFF": "\ufeff",
          "tag U+E0041": "\U000e0041", "LS U+2028": "\u2028", "CSI U+009B": "\u009b", "filler U+3164": "\u3164"}


@pytest.mark.parametrize("label", sorted(HIDING))
def test_a_hiding_character_in_a_channel_header_is_escaped(tmp_path, capsys, monkeypatch, label):
    """The issue's case: a header without a unit is echoed as the message's [key]."""
    c = HIDING[label]
    f = tmp_path / "rec.csv"
    f.write_text(GOOD.replace("acc_midspan [g]", f"acc{c}_mid{c}span"))
    rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv", "has no unit"))
    shown = f"\\u{ord(c):04x}" if ord(c) < 0x10000 else f"\\U{ord(c):08x}"
    assert f"[acc{shown}_mid{shown}span]" in err[0].replace("\\x9b", "\\u009b")  # escaped, not dropped


@pytest.mark.parametrize("label", ["RLO U+202E", "RLI U+2067", "ZWSP U+200B", "LS U+2028"])
def test_a_hiding_character_in_a_problem_key_or_name_is_escaped(tmp_path, capsys, monkeypatch, label):
    c = HIDING[label]
    for text, key in ((f'"colour{c}" = 1\n' + BASE, "colour"),
                      (_rename('name = "acc_midspan"', f"acc{c}"), "sensors[0].name")):
        f = tmp_path / "p.toml"
        f.write_text(text)
        rc, err, _, created = _run(["model", str(f), "--results", "results"], tmp_path, capsys, monkeypatch)
        _assert_refused(rc, err, created, tmp_path, words=("p.toml", key))


def test_the_report_escapes_hiding_characters():
    from ribbonopt.report.html import esc

    assert esc("a\u202eb\nc<") == "a\\u202eb\nc&lt;"  # line breaks kept in a report, the override shown


# ---------------------------------------------------------------- non-physical magnitudes (issue 34)

@pytest.mark.parametrize("value", ["1e306", "-1.7e308", "1e7"])
def test_a_record_beyond_any_accelerometer_is_refused_without_warnings(tmp_path, capsys, monkeypatch, value):
    """Values near 1e306 overflowed the unit conversion, the spectra and the SVD: fourteen
    RuntimeWarnings, then exit 3. Refused where the record is cleaned, before any arithmetic."""
    import warnings

    f = tmp_path / "rec.csv"
    f.write_text("\n".join(GOOD_LINES[:700] + [f"1.398000,{value}"] + GOOD_LINES[701:]) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning on the way fails the test
        rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                    "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv", "[acc_midspan]", "sample 700", "1e+06 m/s²"))


# ---------------------------------------------------------------- special, huge and sparse files (issue 34)

def _special_files(tmp_path) -> dict:
    """Every kind of path that is not a regular file: each must be refused before a byte
    is read (a FIFO with no writer blocked the open for ever; /dev/zero was read until
    memory ran out)."""
    import socket

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    sock = tmp_path / "sock"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(sock))
    s.close()
    folder = tmp_path / "folder.csv"
    folder.mkdir()
    return {"FIFO": fifo, "/dev/zero": Path("/dev/zero"), "/dev/null": Path("/dev/null"),
            "/dev/urandom": Path("/dev/urandom"), "socket": sock, "folder": folder}


SPECIAL_KINDS = ["FIFO", "/dev/zero", "/dev/null", "/dev/urandom", "socket", "folder"]
SPECIAL_ROLES = {
    "problem": lambda f: ["model", str(f)],
    "record": lambda f: ["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures"],
    "tuning": lambda f: ["export", str(DEFAULT_PROBLEM), "--tuning", str(f), "--no-compile-check"],
    "controller": lambda f: ["simulate", str(DEFAULT_PROBLEM), "--load", "free", "--controller", str(f)],
    "muscle data": lambda f: ["actuator", "fit", str(f)],
    "study record": lambda f: ["study", str(DEFAULT_PROBLEM), "--decay", str(f)],
}


@pytest.fixture
def no_hang():
    """A read that blocks fails the test instead of hanging the suite (SIGALRM in 30 s)."""
    import signal

    def fire(signum, frame):
        raise TimeoutError("blocked reading a special file")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(30)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("role", sorted(SPECIAL_ROLES))
@pytest.mark.parametrize("kind", SPECIAL_KINDS)
def test_a_special_file_is_refused_before_it_is_read(tmp_path, capsys, monkeypatch, no_hang, role, kind):
    target = _special_files(tmp_path)[kind]
    rc, err, _, created = _run(SPECIAL_ROLES[role](target) + ["--results", "results"], tmp_path, capsys, monkeypatch)
    words = {"FIFO": "FIFO", "socket": "is a socket", "folder": "is a folder"}.get(kind, "character device")
    _assert_refused(rc, err, created, tmp_path, words=(str(target), words))


def _sparse(path: Path, head: bytes, size: int) -> Path:
    """``head``, then zeros to ``size`` bytes without writing them (a sparse file)."""
    path.write_bytes(head)
    os.truncate(path, size)
    return path


def test_a_2_gib_record_whose_first_rows_are_valid_is_refused_by_its_size(tmp_path, capsys, monkeypatch):
    """The issue's case took 64 s and 14.8 GB before it was refused; the size is read from
    the open file, so nothing of it is read (it is sparse here: no disk is used)."""
    from ribbonopt.io.read import MAX_RECORD_BYTES

    f = _sparse(tmp_path / "rec.csv", GOOD.encode(), 2 << 30)
    rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv", "2 GiB", f"{MAX_RECORD_BYTES >> 20} MiB"))


def test_valid_rows_then_zeros_are_refused_at_the_first_zero_byte(tmp_path, capsys, monkeypatch):
    """A preallocated or truncated logger file under the cap: valid rows, then NUL bytes."""
    f = _sparse(tmp_path / "rec.csv", GOOD.encode(), 64 << 20)
    rc, err, _, created = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures",
                                "--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("rec.csv", f"NUL bytes from byte {len(GOOD.encode())}",
                                                       f"line {len(GOOD_LINES) + 1}"))


@pytest.mark.parametrize("role", ["problem", "tuning", "muscle data"])
def test_a_document_above_its_cap_is_refused_by_its_size(tmp_path, capsys, monkeypatch, role):
    from ribbonopt.io.read import MAX_DOCUMENT_BYTES

    f = _sparse(tmp_path / "doc.txt", BASE.encode(), MAX_DOCUMENT_BYTES + 1)
    rc, err, _, created = _run(SPECIAL_ROLES[role](f) + ["--results", "results"], tmp_path, capsys, monkeypatch)
    _assert_refused(rc, err, created, tmp_path, words=("doc.txt", f"above the {MAX_DOCUMENT_BYTES >> 20} MiB"))


def test_a_file_that_grows_while_it_is_read_stops_at_the_cap(tmp_path, monkeypatch):
    """fstat gave the size; the read goes on to the cap, not beyond (a log still written)."""
    from ribbonopt.errors import ProblemError
    from ribbonopt.io import read

    f = tmp_path / "log.csv"
    f.write_bytes(b"x" * 1000)
    real_fstat = os.fstat

    def stale(fd):  # the size of the file when it was smaller
        st = real_fstat(fd)
        return os.stat_result((st.st_mode, *tuple(st)[1:6], 10, *tuple(st)[7:]))

    monkeypatch.setattr(read.os, "fstat", stale)
    assert read.read_user_bytes(f, "record", max_bytes=1000) == b"x" * 1000
    with pytest.raises(ProblemError, match="grew above"):
        read.read_user_bytes(f, "record", max_bytes=999)


def test_a_sweep_is_checked_for_its_size_before_it_is_built():
    """At the limit the cases are built; one past it, the range or the product is refused
    naming the limit (a range of 10⁸ was built in memory first, exit 3)."""
    from ribbonopt.errors import ProblemError
    from ribbonopt.study.sweep import MAX_CASES, expand_cases, parse_override

    assert len(expand_cases([parse_override(f"bridge.plate_count=0:{MAX_CASES}")])) == MAX_CASES
    with pytest.raises(ProblemError, match=f"at most {MAX_CASES}"):
        parse_override(f"bridge.plate_count=0:{MAX_CASES + 1}")
    with pytest.raises(ProblemError, match=f"make {2 * (MAX_CASES // 2 + 1)} cases"):
        expand_cases([parse_override("bridge.plate_count=2,3"), parse_override(f"x=0:{MAX_CASES // 2 + 1}")])


def test_five_thousand_scenarios_load_and_a_repeated_name_among_them_is_found(tmp_path):
    """The duplicate-name check is one pass (it was list.count per name: 30 000 scenarios
    took 13.5 s); the last of 5000 repeating the first is still refused (the speed is
    measured, not timed here: docs/testing.md)."""
    from ribbonopt.errors import ProblemError
    from ribbonopt.problem.loader import load_problem

    many = "".join(f'\n[[scenarios]]\nname = "s{i}"\nmasses_kg = [75.0]\npositions_m = [{1 + i % 11}.0]\n'
                   for i in range(5000))
    f = tmp_path / "p.toml"
    f.write_text(BASE + many)
    assert len(load_problem(f).scenarios) == 5000 + BASE.count("[[scenarios]]")
    f.write_text(BASE + many + '\n[[scenarios]]\nname = "s0"\nmasses_kg = [75.0]\npositions_m = [2.0]\n')
    with pytest.raises(ProblemError, match="'s0' is used twice"):
        load_problem(f)


# ---------------------------------------------------------------- non-finite blocks (issue 34)

def _decay_record(tmp_path, name, gap=None, *, fs=500.0, duration_s=24.0):
    """A hammer test of the default bridge at midspan (40 dB), optionally with samples
    ``gap`` = (start, count) missing (NaN)."""
    from ribbonopt.labdata import Mess, add_mess, hammer_record, system_from_problem
    from ribbonopt.labdata.files import write_record
    from ribbonopt.problem.loader import load_problem

    s = system_from_problem(load_problem(DEFAULT_PROBLEM), (6.52,))
    a = hammer_record(s, fs=fs, duration_s=duration_s, impacts_s=(1.0,), force_N=500.0)
    y = add_mess(a.t_s, a.data, Mess(snr_db=40, seed=2))
    if gap is not None:
        y[gap[0]:gap[0] + gap[1]] = np.nan
    return write_record(tmp_path / name, a.t_s, y, s.channels, "csv-comma", unit="m/s^2"), s


def _mode1(out):
    js = json.loads(out)
    rec = js["records"][0]
    m = min(rec["analysis"]["modes"], key=lambda m: abs(m["frequency_hz"] - 1.334))
    assert abs(m["frequency_hz"] - 1.334) < 0.01, rec["analysis"]["modes"]
    return m, rec["cleaning"]


def test_a_block_of_missing_samples_splits_the_record_instead_of_damping_it(tmp_path, capsys, monkeypatch):
    """The issue's case: 108 NaN samples (0.9 % of the record) in the decay were interpolated,
    and ζ₁ came out 1.340 % against the clean record's 0.176 %. The block is longer than a
    tenth of the shortest period analysed (2.5 ms at 40 Hz), so the record is split and its
    longer piece analysed: the clean record's ζ₁ lies in that piece's 95 % interval."""
    clean, s = _decay_record(tmp_path, "clean.csv")
    gapped, _ = _decay_record(tmp_path, "gap.csv", gap=(6000, 108))
    runs = {}
    for f in (clean, gapped):
        rc, err, out, _ = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures", "--json",
                                "--results", f"results_{f.stem}"], tmp_path, capsys, monkeypatch)
        assert rc in (0, 1), err
        runs[f.stem] = _mode1(out)
    (m_clean, _), (m_gap, notes) = runs["clean"], runs["gap"]
    assert m_clean["zeta"] == pytest.approx(s.damping_ratios[0], rel=0.05)  # the clean record is right to begin with
    lo, hi = m_gap["zeta_ci95"]
    assert lo <= m_clean["zeta"] <= hi, (lo, m_clean["zeta"], hi)
    assert hi - lo < 0.5 * m_clean["zeta"]  # an interval that says something
    note = next(n for n in notes if n.startswith("missing samples"))
    assert "108 samples" in note and "split" in note and "0–11.998 s" in note
    assert not any("interpolated" in n and "NaN" in n for n in notes)


def test_a_short_block_of_missing_samples_is_still_interpolated_with_a_note(tmp_path, capsys, monkeypatch):
    """At 5 kHz a tenth of the 40 Hz period is 12 samples: a block of 12 is interpolated."""
    f, s = _decay_record(tmp_path, "rec.csv", gap=(30000, 12), fs=5000.0, duration_s=12.0)
    rc, err, out, _ = _run(["identify", str(DEFAULT_PROBLEM), "--record", str(f), "--no-figures", "--json",
                            "--results", "results"], tmp_path, capsys, monkeypatch)
    assert rc in (0, 1), err
    m, notes = _mode1(out)
    assert any("12 NaN/Inf samples interpolated" in n for n in notes), notes
    assert not any(n.startswith("missing samples") for n in notes)
    lo, hi = m["zeta_ci95"]
    assert lo <= s.damping_ratios[0] <= hi


def test_the_longest_clean_piece():
    from ribbonopt.identify.gaps import longest_clean_piece

    miss = np.zeros((100, 2), bool)
    miss[10, 0] = True  # a single sample: interpolated
    miss[30:34, 1] = True  # 4 samples in one channel: a long gap with limit 3
    miss[50:60, 0] = True
    assert longest_clean_piece(miss, 3) == ((60, 100), [(30, 34), (50, 60)])
    assert longest_clean_piece(miss, 10) == ((0, 100), [])
    assert longest_clean_piece(np.zeros((5, 1), bool), 1) == ((0, 5), [])


def test_log_lines_escape_hiding_characters():
    """A warning that quotes a channel name or a path is escaped like an error line."""
    import logging

    from ribbonopt.cli.main import _EscapingFormatter

    rec = logging.LogRecord("ribbonopt.identify", logging.WARNING, __file__, 1, "channel %s: %s", ("a\u202eb", "x\u2066y"),
                            None)
    line = _EscapingFormatter("%(levelname)s %(name)s: %(message)s").format(rec)
    assert line == "WARNING ribbonopt.identify: channel a\\u202eb: x\\u2066y" and not _hidden(line)
