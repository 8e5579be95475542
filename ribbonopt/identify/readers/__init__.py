"""Readers of measurement files, chosen by what the file holds, not by its name.

``read_raw(path)`` returns one :class:`RawRecord` per record in the file (an .lvm file
may hold several). The format is recognised from the content: the TDMS magic bytes, the
``LabVIEW Measurement`` first line, the UFF ``-1`` delimiter; anything else is read as
delimited text.
"""

from __future__ import annotations

from pathlib import Path

from ribbonopt.errors import ProblemError
from ribbonopt.io.read import MAX_RECORD_BYTES, read_user_bytes
from ribbonopt.identify.readers.delimited import read_delimited
from ribbonopt.identify.readers.lvm import is_lvm, read_lvm
from ribbonopt.identify.readers.raw import RawRecord, printable, split_header
from ribbonopt.identify.readers.tdms import is_tdms, read_tdms
from ribbonopt.identify.readers.uff import is_uff, read_uff58

__all__ = ["RawRecord", "read_raw", "printable", "split_header", "detect_format"]


def _bytes(path: Path) -> bytes:
    """A regular file of at most MAX_RECORD_BYTES (ribbonopt.io.read: a FIFO, /dev/zero or a
    2 GiB file is refused before it is read)."""
    return read_user_bytes(path, "record", max_bytes=MAX_RECORD_BYTES)


_UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")


def _text(raw: bytes) -> str:
    if raw[:2] in _UTF16_BOMS:  # Excel's "Unicode text" and some Windows loggers
        return raw.decode("utf-16", errors="replace")
    try:
        return raw.decode("utf-8-sig")  # a byte-order mark (Excel writes one) is not text
    except UnicodeDecodeError:
        return raw.decode("cp1252", errors="replace")  # LabVIEW on Windows writes the system code page


def detect_format(raw: bytes) -> str:
    if is_tdms(raw):
        return "tdms"
    if raw[:2] in _UTF16_BOMS:
        head = _text(raw[:8192])
        return "lvm" if is_lvm(head) else ("uff" if is_uff(head) else "text")
    head = _text(raw[:4096])
    if is_lvm(head):
        return "lvm"
    if is_uff(head):
        return "uff"
    if b"\x00" in raw[:4096]:
        return "binary"
    return "text"


def _refuse_nul_bytes(raw: bytes, src: str) -> None:
    """Text in one byte per character never holds a NUL byte; a file that does from some row
    on was preallocated, truncated or damaged (a sparse file of zeros after valid rows). One
    memchr over the bytes, before they are decoded and parsed at seven times their size."""
    if raw[:2] in _UTF16_BOMS:
        return
    i = raw.find(b"\x00")
    if i >= 0:
        row = raw.count(b"\n", 0, i) + 1
        raise ProblemError(f"NUL bytes from byte {i} (line {row}) on: not text there (a damaged, truncated or "
                           "preallocated file?); records are CSV, LabVIEW .lvm or .tdms, or UFF 58", file=src)


def read_raw(path: str | Path, *, units=None) -> list[RawRecord]:
    """``units``: the unit of every column, time first, for delimited text (a headerless
    file needs them); refused for the formats that carry their own."""
    path = Path(path)
    src = str(path)
    raw = _bytes(path)
    kind = detect_format(raw)
    if units is not None and kind != "text":
        raise ProblemError(f"--units is for delimited text records; this one is {kind}, which names its own units",
                           file=src, key="units")
    if kind == "tdms":
        return [read_tdms(src, src)]
    if kind == "uff":
        return [read_uff58(src, src)]
    if kind == "binary":
        raise ProblemError("a binary file that is neither TDMS nor text; records are CSV, LabVIEW .lvm or .tdms, "
                           "or UFF 58", file=src)
    _refuse_nul_bytes(raw, src)
    if kind == "text" and raw[:2] not in _UTF16_BOMS:
        # the numbers are ASCII whatever the encoding: only the header lines are decoded
        return [read_delimited(raw, src, units=units, decode=_text)]
    text = _text(raw)
    del raw  # the text is all that is needed now; a large record should not be held twice
    if kind == "lvm":
        return read_lvm(text, src)
    return [read_delimited(text, src, units=units)]
