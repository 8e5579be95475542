"""Universal File Format data sets 58 (function at nodal DOF): time responses only.

A UFF 58 set may hold a time record, a spectrum, an FRF, a coherence …; only function
type 1 (time response) with a time abscissa is a record this stage can analyse. Any
other set is refused with one line naming what it holds. Read with the optional
package pyuff (``pip install 'ribbonopt[uff]'``).
"""

from __future__ import annotations

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.identify.readers.raw import RawRecord, printable

__all__ = ["read_uff58", "is_uff"]

#: UFF 58 function types (record 6, field 1), for the refusal message.
FUNCTION_TYPES = {0: "general or unknown", 1: "time response", 2: "auto spectrum", 3: "cross spectrum",
                  4: "frequency response function", 5: "transmissibility", 6: "coherence", 7: "auto-correlation",
                  8: "cross-correlation", 9: "power spectral density", 10: "energy spectral density",
                  11: "probability density function", 12: "spectrum", 13: "cumulative frequency distribution",
                  14: "peaks valley", 15: "stress/cycles", 16: "strain/cycles", 17: "orbit",
                  18: "mode indicator function", 19: "force pattern", 20: "partial power", 21: "partial coherence",
                  22: "eigenvalue", 23: "eigenvector", 24: "shock response spectrum", 25: "finite impulse response",
                  26: "multiple coherence", 27: "order function", 28: "phase compensation"}
_TIME_ABSCISSA = 17


def is_uff(head: str) -> bool:
    lines = [ln.strip() for ln in head.splitlines() if ln.strip()]
    return len(lines) >= 2 and lines[0] == "-1" and lines[1].split()[0].isdigit()


def read_uff58(path: str, source: str) -> RawRecord:
    try:
        import pyuff
    except ImportError:
        raise ProblemError("reading UFF needs the optional package pyuff: pip install 'ribbonopt[uff]'", file=source) from None
    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as exc:  # pyuff raises bare exceptions on malformed files
        raise ProblemError(f"not a readable UFF file ({printable(exc, 100)})", file=source) from None
    if isinstance(sets, dict):  # pyuff returns a lone set unwrapped
        sets = [sets]
    s58 = [s for s in sets if s.get("type") == 58]
    if not s58:
        kinds = sorted({str(s.get("type")) for s in sets})
        raise ProblemError(f"no UFF 58 (function at nodal DOF) data set in the file; it holds data sets of type "
                           f"{', '.join(kinds) or 'none'}", file=source)
    for k, s in enumerate(s58):
        ft = int(s.get("func_type", -1))
        if ft != 1:
            raise ProblemError(f"UFF 58 data set {k + 1} holds function type {ft} "
                               f"({FUNCTION_TYPES.get(ft, 'unknown')}); only time responses (type 1) can be analysed",
                               file=source, key="func_type")
        if int(s.get("abscissa_spec_data_type", _TIME_ABSCISSA)) not in (0, _TIME_ABSCISSA):
            raise ProblemError(f"UFF 58 data set {k + 1} is a time response over abscissa type "
                               f"{s.get('abscissa_spec_data_type')}, not time (17)", file=source,
                               key="abscissa_spec_data_type")
        if np.iscomplexobj(s.get("data")):
            raise ProblemError(f"UFF 58 data set {k + 1} holds complex values; a time record is real", file=source,
                               key="ord_data_type")
    n = min(len(s["data"]) for s in s58)
    if any(len(s["data"]) != n for s in s58):
        raise ProblemError("the UFF 58 time responses have different lengths: they are not one record", file=source)
    t = np.asarray(s58[0]["x"], float)[:n]
    for k, s in enumerate(s58[1:], start=2):
        if not np.allclose(np.asarray(s["x"], float)[:n], t, rtol=0, atol=1e-9 * max(1.0, abs(t[-1]))):
            raise ProblemError(f"UFF 58 data set {k} has another time axis than set 1: not one record", file=source)
    data = np.column_stack([np.asarray(s["data"], float)[:n] for s in s58])
    names = tuple(printable(str(s.get("id1") or f"node{s.get('rsp_node')}").strip()) for s in s58)
    units = tuple(printable(str(s.get("ordinate_axis_units_lab") or "").strip()) for s in s58)
    return RawRecord(t, data, names, units, "uff58 (time responses)")
