"""Readers of measurement files, chosen by what the file holds, not by its name.

``read_raw(path)`` returns one :class:`RawRecord` per record in the file (an .lvm file
may hold several). The format is recognised from the content by the registry
:data:`FORMATS`: each :class:`RecordFormat` says how it is recognised (the TDMS magic
bytes, the ``LabVIEW Measurement`` first line, the UFF ``-1`` delimiter), how it is read,
the file name endings it usually has and the optional extra its reader needs; delimited
text takes whatever no other format claims. The command line's help, the refusals and
docs/identify.md name the formats from here.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ribbonopt.errors import ProblemError
from ribbonopt.io.read import MAX_RECORD_BYTES, read_user_bytes
from ribbonopt.identify.readers.delimited import read_delimited
from ribbonopt.identify.readers.lvm import is_lvm, read_lvm
from ribbonopt.identify.readers.raw import RawRecord, printable, split_header
from ribbonopt.identify.readers.tdms import is_tdms, read_tdms
from ribbonopt.identify.readers.uff import is_uff, read_uff58
from ribbonopt.registry import KindRecipe, recipe, register

__all__ = ["RawRecord", "read_raw", "printable", "split_header", "detect_format", "RecordFormat", "Extra", "FORMATS",
           "register_format", "formats_summary"]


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
                           f"preallocated file?); records are {formats_summary()}", file=src)


@dataclass(frozen=True)
class Extra:
    """An optional dependency a reader needs: ``pip install 'ribbonopt[name]'`` installs
    ``distribution``, importable as ``module``."""

    name: str
    distribution: str
    module: str


@dataclass(frozen=True)
class RecordFormat:
    """One kind of measurement file.

    Parameters
    ----------
    name : str
        What :func:`detect_format` says and messages name ("tdms", "lvm", …).
    label : str
        How help texts and refusals name it ("LabVIEW .tdms").
    detect : callable
        ``detect(head_bytes, head_text)`` → whether a file is of this format: its first
        bytes, and the same decoded (UTF-8, UTF-16 by its byte-order mark, or cp1252).
    read : callable
        ``read(raw_bytes, source, units)`` → the file's records; ``units`` only reaches a
        format with ``own_units`` False.
    extensions : tuple of str
        The file name endings it usually has (said in docs and help, never used to choose).
    extra : Extra or None
        The optional package its reader needs, checked before it is called.
    own_units : bool
        The file names its units, so ``--units`` is refused for it.
    catch_all : bool
        Tried after every other format (delimited text: whatever no other format claims).
    """

    name: str
    label: str
    detect: Callable[[bytes, str], bool]
    read: Callable[[bytes, str, tuple | None], list[RawRecord]]
    extensions: tuple[str, ...]
    extra: Extra | None = None
    own_units: bool = True
    catch_all: bool = False


def _read_tdms(raw: bytes, src: str, units) -> list[RawRecord]:
    return [read_tdms(src, src)]  # npTDMS reads the file itself


def _read_uff(raw: bytes, src: str, units) -> list[RawRecord]:
    return [read_uff58(src, src)]  # pyuff reads the file itself


def _read_lvm(raw: bytes, src: str, units) -> list[RawRecord]:
    _refuse_nul_bytes(raw, src)
    text = _text(raw)
    del raw  # the text is all that is needed now; a large record should not be held twice
    return read_lvm(text, src)


def _read_text(raw: bytes, src: str, units) -> list[RawRecord]:
    _refuse_nul_bytes(raw, src)
    if raw[:2] not in _UTF16_BOMS:
        # the numbers are ASCII whatever the encoding: only the header lines are decoded
        return [read_delimited(raw, src, units=units, decode=_text)]
    text = _text(raw)
    del raw
    return [read_delimited(text, src, units=units)]


def _is_text(raw: bytes, head: str) -> bool:
    # UTF-16 text has NUL bytes by design; otherwise one NUL in the first 4 KiB says binary
    return raw[:2] in _UTF16_BOMS or b"\x00" not in raw[:4096]


#: name → RecordFormat: the record formats ribbonopt reads, in the order help texts list them.
FORMATS: dict[str, RecordFormat] = {}


def register_format(fmt: RecordFormat) -> RecordFormat:
    """Add a record format; reading, the refusals and the help texts take it from here."""
    return register(FORMATS, fmt.name, fmt, "record format")


recipe(KindRecipe(
    "record format", "identify/readers/__init__.py: FORMATS",
    "RecordFormat: name, label, detect, read, extensions, optional pip extra, own units",
    ("identify/readers/<name>.py", "identify/readers/__init__.py"), ("docs/identify.md",),
    "the reader in its own module, and its RecordFormat entry (how it is recognised from the "
    "content, never the name; how it is read; its usual extensions; the pip extra it needs)",
    "detection, the --units refusal, the missing-extra refusal, identify --record's help and the "
    "refusal of an unknown binary"))


for _fmt in (RecordFormat("text", "CSV", _is_text, _read_text, (".csv", ".txt", ".tsv", ".dat"), own_units=False,
                          catch_all=True),
             RecordFormat("lvm", "LabVIEW .lvm", lambda raw, head: is_lvm(head), _read_lvm, (".lvm",)),
             RecordFormat("tdms", "LabVIEW .tdms", lambda raw, head: is_tdms(raw), _read_tdms, (".tdms",),
                          extra=Extra("tdms", "npTDMS", "nptdms")),
             RecordFormat("uff", "UFF 58", lambda raw, head: is_uff(head), _read_uff, (".uff", ".unv"),
                          extra=Extra("uff", "pyuff", "pyuff"))):
    register_format(_fmt)


def formats_summary() -> str:
    """The formats as help texts and refusals name them: "CSV, LabVIEW .lvm, LabVIEW .tdms, UFF 58"."""
    return ", ".join(f.label for f in FORMATS.values())


def _format_of(raw: bytes) -> RecordFormat | None:
    head = _text(raw[:8192] if raw[:2] in _UTF16_BOMS else raw[:4096])
    ordered = [f for f in FORMATS.values() if not f.catch_all] + [f for f in FORMATS.values() if f.catch_all]
    return next((f for f in ordered if f.detect(raw, head)), None)


def detect_format(raw: bytes) -> str:
    """The name of the format of a file's bytes, or "binary" when no format claims them."""
    fmt = _format_of(raw)
    return "binary" if fmt is None else fmt.name


def _check_extra(fmt: RecordFormat, src: str) -> None:
    x = fmt.extra
    if x is not None and importlib.util.find_spec(x.module) is None:
        raise ProblemError(f"reading {fmt.label} needs the optional package {x.distribution}: "
                           f"pip install 'ribbonopt[{x.name}]'", file=src)


def read_raw(path: str | Path, *, units=None) -> list[RawRecord]:
    """Every record of a file, by the format its content shows. ``units``: the unit of
    every column, time first, for delimited text (a headerless file needs them); refused
    for the formats that carry their own."""
    path = Path(path)
    src = str(path)
    raw = _bytes(path)
    fmt = _format_of(raw)
    if fmt is None:
        raise ProblemError(f"a binary file of no format ribbonopt reads; records are {formats_summary()}", file=src)
    if units is not None and fmt.own_units:
        raise ProblemError(f"--units is for delimited text records; this one is {fmt.name}, which names its own units",
                           file=src, key="units")
    _check_extra(fmt, src)
    box = [raw]
    del raw  # the reader holds the only reference, so it can drop the bytes once it has decoded them
    return fmt.read(box.pop(), src, units)
