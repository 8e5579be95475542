"""Read ``[bridge] kind = "modal"``: retained modes from a table in the problem file, from
a CSV of stations × modes beside it, from a universal file's dataset 55
(``uff_file``, :mod:`ribbonopt.problem.uff_reader`) or from ``identify``'s result with the
channels' positions (``identification``, :mod:`ribbonopt.problem.identified_reader`;
docs/modal-bridge.md).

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

import numpy as np

from ribbonopt.io.read import read_user_text
from ribbonopt.problem.limits import BRIDGE_LIMITS
from ribbonopt.problem.reader import TableReader
from ribbonopt.problem.schema import SHAPE_INTERPOLATIONS, ModalBridgeSpec, ModeSpec
from ribbonopt.problem.uff_reader import AXES, read_uff_modes

__all__ = ["read_modal_bridge", "read_shape_csv", "check_stations", "modal_spec", "MAX_MODES"]

#: More retained modes than any footbridge design needs (a typo must not build a huge model).
MAX_MODES = 100
#: Stations closer than this to the deck's ends count as on them (m).
_END_TOLERANCE_M = 1e-6


def read_shape_csv(path: Path, key: str) -> tuple[tuple[float, ...], tuple[tuple[float, ...], ...]]:
    """(stations, shapes per mode) of a stations × modes CSV; ProblemError naming line and column."""
    from ribbonopt.errors import ProblemError

    text = read_user_text(path, "mode-shape CSV").lstrip("\ufeff")  # a spreadsheet's byte-order mark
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
    if r.has("uff_file"):
        return _from_uff(r, L)
    if r.has("identification"):
        from ribbonopt.problem.identified_reader import identified_modes

        stations, modes = identified_modes(r, L)
        check_stations(r, L, stations, "identification")
        return modal_spec(r, L, stations, modes, "identification")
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
    check_stations(r, L, stations, key_st)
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
    return modal_spec(r, L, stations, modes, key_st)


def check_stations(r: TableReader, L: float, stations, key: str) -> None:
    if len(stations) < 2 or any(b <= a for a, b in zip(stations, stations[1:])):
        raise r.error(key, f"stations {list(stations)} must be at least two increasing deck positions (m)")
    if stations[0] > _END_TOLERANCE_M or abs(stations[-1] - L) > _END_TOLERANCE_M or stations[-1] > L + _END_TOLERANCE_M:
        raise r.error(key, f"stations {stations[0]:g} … {stations[-1]:g} m must run from 0 to length_m "
                           f"{L:g} m: people stand anywhere on the deck, and a shape is not extrapolated")


def _from_uff(r: TableReader, L: float) -> ModalBridgeSpec:
    """``uff_file``: frequencies, modal masses, damping and shapes from dataset 55."""
    for key in ("modes", "stations_m", "shapes_csv"):
        if r.has(key):
            raise r.error(key, "the universal file (uff_file) gives the modes; leave this out")
    name = r.string("uff_file")
    path = Path(name) if Path(name).is_absolute() else Path(r.file).parent / name
    wanted = r.raw("uff_modes", None)
    if wanted is not None and (not isinstance(wanted, list) or not wanted or any(
            isinstance(m, bool) or not isinstance(m, int) or m < 1 for m in wanted)):
        raise r.error("uff_modes", f"value {wanted!r} must be a list of the file's mode numbers ≥ 1")
    override = r.raw("damping_percent", None)  # read before the file, so a missing file still names its keys
    u = read_uff_modes(path, r.key("uff_file"), vertical=r.string("uff_vertical", "z", choices=AXES),
                       deck_axis=r.string("uff_deck_axis", "x", choices=AXES),
                       origin_m=r.number("uff_origin_m", 0.0, minimum=-1e6, maximum=1e6),
                       modes=None if wanted is None else tuple(wanted))
    zeta = u.damping_ratios
    if override is not None:
        zeta = tuple(z / 100 for z in r.numbers("damping_percent", length=len(u.numbers), minimum=0.0, maximum=100.0))
    elif not any(zeta):
        raise r.error("uff_file", f"{name} gives no damping (record 8's viscous ratio is 0 in every mode); give "
                                  f"damping_percent, one per mode ({len(u.numbers)})")
    check_stations(r, L, u.stations_m, "uff_file")
    modes = [ModeSpec(f, z, m, s) for f, z, m, s in zip(u.frequencies_hz, zeta, u.modal_masses_kg, u.shapes)]
    for i, m in enumerate(modes):
        if max(abs(x) for x in m.shape) == 0:
            raise r.error("uff_file", f"mode {u.numbers[i]}'s vertical shape is zero at every node")
    return modal_spec(r, L, u.stations_m, modes, "uff_file")


def _stiffening(r: TableReader, n_stations: int, n_modes: int):
    key = "weight_stiffening_N_per_m_per_kg"
    v = r.raw(key, None)
    if v is None:
        return None
    try:
        a = np.array(v, float)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (n_stations, n_modes, n_modes) or not np.isfinite(a).all():
        raise r.error(key, f"must be one {n_modes} × {n_modes} matrix of finite numbers per station "
                           f"({n_stations} stations): a list of {n_stations} lists of {n_modes} lists of {n_modes}")
    if np.max(np.abs(a - a.transpose(0, 2, 1))) > 1e-9 * max(1.0, np.max(np.abs(a))):
        raise r.error(key, "each station's matrix must be symmetric (a stiffness)")
    return tuple(tuple(tuple(float(x) for x in row) for row in m) for m in 0.5 * (a + a.transpose(0, 2, 1)))


def modal_spec(r: TableReader, L: float, stations, modes, key_st: str) -> ModalBridgeSpec:
    f = [m.frequency_hz for m in modes]
    if f != sorted(f):
        raise r.error(key_st if key_st == "uff_file" else "modes",
                      f"frequencies {f} Hz must be in increasing order (mode 1 first)")
    spec = ModalBridgeSpec(
        length_m=L,
        stations_m=tuple(float(x) for x in stations),
        modes=tuple(modes),
        interpolation=r.string("interpolation", "cubic_spline", choices=SHAPE_INTERPOLATIONS),
        deck_width_m=r.number("deck_width_m", 2.0, positive=True, maximum=100.0),
        source=r.string("source", ""),
        weight_stiffening_N_per_m_per_kg=_stiffening(r, len(stations), len(modes)),
    )
    r.finish()
    return spec
