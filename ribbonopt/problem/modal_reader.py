"""Read ``[bridge] kind = "modal"``: retained modes from a table in the problem file or
from a CSV of stations × modes beside it (docs/modal-bridge.md).

A table::

    [bridge]
    kind = "modal"
    length_m = 30.0
    stations_m = [0, 7.5, 15, 22.5, 30]
    [[bridge.modes]]
    frequency_hz = 2.0
    damping_percent = 0.5
    modal_mass_kg = 15000       # φᵀ M φ of the shape as given
    shape = [0, 0.707, 1, 0.707, 0]

A CSV (``shapes_csv``, relative to the problem file) holds the stations in its first
column and one column per mode; ``[[bridge.modes]]`` then gives frequency, damping and
modal mass only. Separators ``,`` ``;`` or tabs; with ``;`` or tabs a decimal comma is read
as a point; a header line is optional; ``#`` starts a comment.
"""

from __future__ import annotations

import math
from pathlib import Path

from ribbonopt.io.read import read_user_text
from ribbonopt.problem.limits import BRIDGE_LIMITS
from ribbonopt.problem.reader import TableReader
from ribbonopt.problem.schema import SHAPE_INTERPOLATIONS, ModalBridgeSpec, ModeSpec

__all__ = ["read_modal_bridge", "read_shape_csv", "MAX_MODES"]

#: More retained modes than any footbridge design needs (a typo must not build a huge model).
MAX_MODES = 100
#: Stations closer than this to the deck's ends count as on them (m).
_END_TOLERANCE_M = 1e-6


def read_shape_csv(path: Path, key: str) -> tuple[tuple[float, ...], tuple[tuple[float, ...], ...]]:
    """(stations, shapes per mode) of a stations × modes CSV; ProblemError naming line and column."""
    from ribbonopt.errors import ProblemError

    text = read_user_text(path, "mode-shape CSV")
    rows = []
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        sep = ";" if ";" in line else ("\t" if "\t" in line else ",")
        cells = [c.strip() for c in line.split(sep)]
        if sep != ",":
            cells = [c.replace(",", ".") for c in cells]
        try:
            values = [float(c) for c in cells]
        except ValueError:
            if not rows:  # a header line
                continue
            raise ProblemError(f"line {lineno}: {line!r} is not a row of numbers", file=str(path), key=key) from None
        if not all(math.isfinite(v) for v in values):
            raise ProblemError(f"line {lineno}: a value is not finite", file=str(path), key=key)
        rows.append((lineno, values))
    if len(rows) < 2:
        raise ProblemError(f"{len(rows)} station row(s); a shape needs at least 2 stations", file=str(path), key=key)
    width = len(rows[0][1])
    for lineno, values in rows:
        if len(values) != width:
            raise ProblemError(f"line {lineno}: {len(values)} columns, the first row has {width}", file=str(path),
                               key=key)
    if width < 2:
        raise ProblemError("needs a station column and at least one mode column", file=str(path), key=key)
    stations = tuple(v[0] for _, v in rows)
    shapes = tuple(tuple(v[j] for _, v in rows) for j in range(1, width))
    return stations, shapes


def read_modal_bridge(r: TableReader) -> ModalBridgeSpec:
    """The modal bridge of ``[bridge]`` (``kind`` already read)."""
    L = r.number("length_m", positive=True, maximum=BRIDGE_LIMITS["length_m"])
    tables = r.tables("modes")
    if not tables:
        raise r.error("modes", "a modal bridge needs at least one [[bridge.modes]] entry")
    if len(tables) > MAX_MODES:
        raise r.error("modes", f"{len(tables)} modes are above the limit of {MAX_MODES}")
    csv = r.raw("shapes_csv", None)
    if csv is not None:
        csv = r.string("shapes_csv")
        path = Path(csv) if Path(csv).is_absolute() else Path(r.file).parent / csv
        if r.has("stations_m"):
            raise r.error("stations_m", "give the stations in shapes_csv's first column or here, not both")
        stations, csv_shapes = read_shape_csv(path, r.key("shapes_csv"))
        if len(csv_shapes) != len(tables):
            raise r.error("shapes_csv", f"{csv} holds {len(csv_shapes)} mode column(s) but {len(tables)} "
                                        f"[[bridge.modes]] are given; give one entry per column")
        key_st = "shapes_csv"
    else:
        stations = r.numbers("stations_m", minimum=0.0, maximum=L + _END_TOLERANCE_M)
        csv_shapes = None
        key_st = "stations_m"
    if len(stations) < 2 or any(b <= a for a, b in zip(stations, stations[1:])):
        raise r.error(key_st, f"stations {list(stations)} must be at least two increasing deck positions (m)")
    if stations[0] > _END_TOLERANCE_M or abs(stations[-1] - L) > _END_TOLERANCE_M or stations[-1] > L + _END_TOLERANCE_M:
        raise r.error(key_st, f"stations {stations[0]:g} … {stations[-1]:g} m must run from 0 to length_m "
                              f"{L:g} m: people stand anywhere on the deck, and a shape is not extrapolated")
    modes = []
    for i, t in enumerate(tables):
        if csv_shapes is None:
            shape = t.numbers("shape", length=len(stations))
        else:
            if t.has("shape"):
                raise t.error("shape", "the shape is shapes_csv's column; give it there or here, not both")
            shape = csv_shapes[i]
        if max(abs(x) for x in shape) == 0:
            raise t.error("shape", "the shape is zero at every station")
        modes.append(ModeSpec(
            frequency_hz=t.number("frequency_hz", positive=True, maximum=1e4),
            damping_ratio=t.number("damping_percent", minimum=0.0, maximum=100.0) / 100,
            modal_mass_kg=t.number("modal_mass_kg", positive=True, maximum=BRIDGE_LIMITS["total_mass_kg"]),
            shape=tuple(shape),
        ))
        t.finish()
    f = [m.frequency_hz for m in modes]
    if f != sorted(f):
        raise r.error("modes", f"frequencies {f} Hz must be in increasing order (mode 1 first)")
    spec = ModalBridgeSpec(
        length_m=L,
        stations_m=tuple(float(x) for x in stations),
        modes=tuple(modes),
        interpolation=r.string("interpolation", "cubic_spline", choices=SHAPE_INTERPOLATIONS),
        deck_width_m=r.number("deck_width_m", 2.0, positive=True, maximum=100.0),
        source=r.string("source", ""),
    )
    r.finish()
    return spec
