"""Readers of measurement files, chosen by what the file holds, not by its name.

``read_raw(path)`` returns one :class:`RawRecord` per record in the file (an .lvm file
may hold several). The format is recognised from the content: the TDMS magic bytes, the
``LabVIEW Measurement`` first line, the UFF ``-1`` delimiter; anything else is read as
delimited text.
"""

from __future__ import annotations

from pathlib import Path

from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers.delimited import read_delimited
from ribbonopt.identify.readers.lvm import is_lvm, read_lvm
from ribbonopt.identify.readers.raw import RawRecord, printable, split_header
from ribbonopt.identify.readers.tdms import is_tdms, read_tdms
from ribbonopt.identify.readers.uff import is_uff, read_uff58

__all__ = ["RawRecord", "read_raw", "printable", "split_header", "detect_format"]


def _bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ProblemError("file not found", file=str(path)) from None
    except IsADirectoryError:
        raise ProblemError("is a folder, not a record", file=str(path)) from None
    except PermissionError:
        raise ProblemError("cannot read the record: permission denied", file=str(path)) from None
    except OSError as exc:
        raise ProblemError(f"cannot read the record: {exc.strerror or exc}", file=str(path)) from None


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
    if kind == "text" and raw[:2] not in _UTF16_BOMS:
        # the numbers are ASCII whatever the encoding: only the header lines are decoded
        return [read_delimited(raw, src, units=units, decode=_text)]
    text = _text(raw)
    del raw  # the text is all that is needed now; a large record should not be held twice
    if kind == "lvm":
        return read_lvm(text, src)
    return [read_delimited(text, src, units=units)]
