"""LabVIEW TDMS (binary) files, through the optional package npTDMS.

Channels with waveform properties (``wf_increment``) in one group form the record; the
unit comes from ``unit_string``. ``pip install 'ribbonopt[tdms]'``.
"""

from __future__ import annotations

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers.raw import RawRecord, printable

__all__ = ["read_tdms", "is_tdms"]


def is_tdms(head: bytes) -> bool:
    return head[:4] == b"TDSm"


def read_tdms(path: str, source: str) -> RawRecord:
    try:
        from nptdms import TdmsFile
    except ImportError:
        raise ProblemError("reading TDMS needs the optional package npTDMS: pip install 'ribbonopt[tdms]'",
                           file=source) from None
    try:
        f = TdmsFile.read(str(path))
    except Exception as exc:  # npTDMS raises assorted exceptions on malformed files
        raise ProblemError(f"not a readable TDMS file ({printable(exc, 100)})", file=source) from None
    groups = [(g, [c for c in g.channels() if "wf_increment" in c.properties]) for g in f.groups()]
    groups = [(g, ch) for g, ch in groups if ch]
    if not groups:
        raise ProblemError("the TDMS file has no waveform channel (a channel with wf_increment)", file=source)
    if len(groups) > 1:
        raise ProblemError(f"the TDMS file has waveform channels in {len(groups)} groups "
                           f"({', '.join(printable(g.name) for g, _ in groups)}); one record is one group",
                           file=source)
    g, chans = groups[0]
    dt = {float(c.properties["wf_increment"]) for c in chans}
    n = {len(c) for c in chans}
    if len(dt) > 1 or len(n) > 1:
        raise ProblemError(f"the channels of group {printable(g.name)!r} have different sample times or lengths",
                           file=source)
    step = dt.pop()
    if not step > 0:
        raise ProblemError(f"wf_increment {step!r} is not a positive sample time", file=source, key="wf_increment")
    t0 = float(chans[0].properties.get("wf_start_offset", 0.0))
    data = np.column_stack([np.asarray(c[:], float) for c in chans])
    t = t0 + step * np.arange(data.shape[0])
    units = tuple(printable(str(c.properties.get("unit_string", "")).strip()) for c in chans)
    return RawRecord(t, data, tuple(printable(c.name) for c in chans), units, "tdms")
