"""A modal bridge from ``identify``'s result: the modes a record showed, with the channels'
positions along the deck (docs/modal-bridge.md)::

    [bridge]
    kind = "modal"
    length_m = 30.0
    identification = "results/tub_setup_a/identification/identification.json"
    identification_record = "beam.csv"      # which record (default: the only one)
    channel_positions_m = { a1 = 7.5, a2 = 15.0, a3 = 22.5 }
    identified_modes = [1, 2]               # the record's modes, 1-based (default: every estimated one)
    supported_ends = true                   # the shape is 0 at both ends (default)
    modal_mass_kg = [15000, 15000]          # of the unit-peak shapes; or:
    # added_mass = { mass_kg = 750, position_m = 15.0, identification = "with_mass/identification.json" }

The shapes are the record's, real, one value per channel, at the channels' positions
(plus the supported ends); frequencies and damping ratios its estimates. A shape alone has
no scale, so the mass scaling is given: a stated modal mass per mode, or an added-mass
test, a second identification with a known mass at a known place: with the unit-peak
shape φ, a mass Δm at x lowers f to f' with f'² (m + Δm φ(x)²) = f² m (Rayleigh, the
shape unchanged to first order), so m = Δm φ(x)² f'² / (f² − f'²), each mode paired with
the loaded record's nearest mode below it. φ(x) is read between the stations as the
model reads it (``interpolation``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from ribbonopt.io.read import read_user_text
from ribbonopt.problem.limits import BRIDGE_LIMITS
from ribbonopt.problem.reader import TableReader
from ribbonopt.problem.schema import ModeSpec

__all__ = ["identified_modes", "added_mass_modal_masses"]

#: A loaded mode is paired with the unloaded one if it lies at most this far below it.
_ADDED_MASS_MAX_SHIFT = 0.3


def _path(r: TableReader, key: str) -> Path:
    name = r.string(key)
    return Path(name) if Path(name).is_absolute() else Path(r.file).parent / name


def _record(r: TableReader, key: str, record_key: str):
    """(file name, channels, modes) of one record of an identification.json."""
    path = _path(r, key)
    text = read_user_text(path, "identification result")
    try:
        doc = json.loads(text)
        records = doc["records"]
    except (json.JSONDecodeError, KeyError, TypeError):
        raise r.error(key, f"{path} is not an identification.json written by 'ribbonopt identify' (no records)") \
            from None
    if not isinstance(records, list) or not records:
        raise r.error(key, f"{path} holds no analysed record")
    names = [str(x.get("file", "")) for x in records]
    want = r.raw(record_key, None)
    if want is None:
        if len(records) > 1:
            raise r.error(record_key, f"{path} holds {len(records)} records ({', '.join(names)}); name one")
        rec = records[0]
    else:
        want = r.string(record_key)
        hits = [x for x, n in zip(records, names) if n == want or Path(n).name == want]
        if len(hits) != 1:
            raise r.error(record_key, f"value {want!r} is not one record of {path} ({', '.join(names)})")
        rec = hits[0]
    try:
        channels = [str(c) for c in rec["channels"]]
        modes = [(float(m["frequency_hz"]) if m.get("frequency_hz") is not None else math.nan,
                  float(m["zeta"]) if m.get("zeta") is not None else math.nan,
                  [float(v) for v in m.get("shape") or []]) for m in rec["analysis"]["modes"]]
    except (KeyError, TypeError, ValueError):
        raise r.error(key, f"{path}: record {rec.get('file')!r} has no analysis with modes and shapes") from None
    return str(rec.get("file")), channels, modes


def _positions(r: TableReader, channels: list[str], L: float) -> dict[int, float]:
    """Channel index → its position (m); channels not given are left out (a lateral sensor)."""
    key = "channel_positions_m"
    v = r.raw(key)
    if not isinstance(v, dict) or not v:
        raise r.error(key, "expected a table of channel name = position along the deck (m), e.g. { a1 = 7.5 }")
    out = {}
    for name, x in v.items():
        if name not in channels:
            raise r.error(f"{key}.{name}", f"the record has no channel {name!r}; its channels: {', '.join(channels)}")
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not (0.0 <= float(x) <= L):
            raise r.error(f"{key}.{name}", f"value {x!r} must be a position on the deck, 0 to {L:g} m")
        out[channels.index(name)] = float(x)
    if len(set(out.values())) != len(out):
        raise r.error(key, "two channels at one position: give one channel per position (average them first)")
    return out


def _shape_at(stations, shape, x: float, interpolation: str) -> float:
    if interpolation == "cubic_spline":
        return float(CubicSpline(stations, shape)(x))
    return float(np.interp(x, stations, shape))


def added_mass_modal_masses(frequencies_hz, loaded_hz, shape_at_mass, mass_kg: float) -> list[float]:
    """m_i = Δm φ_i(x)² f'_i² / (f_i² − f'_i²) per mode (module docstring); NaN where f' is not below f."""
    out = []
    for f, fl, phi in zip(frequencies_hz, loaded_hz, shape_at_mass):
        out.append(mass_kg * phi ** 2 * fl ** 2 / (f ** 2 - fl ** 2) if fl < f else math.nan)
    return out


def identified_modes(r: TableReader, L: float) -> tuple[tuple[float, ...], list[ModeSpec]]:
    """(stations, modes) of ``[bridge] identification`` (keys in the module docstring)."""
    for key in ("modes", "stations_m", "shapes_csv"):
        if r.has(key):
            raise r.error(key, "the identification gives the modes; leave this out")
    for key in ("identified_modes", "supported_ends", "modal_mass_kg", "added_mass", "damping_percent",
                "identification_record"):
        r.raw(key, None)  # every key named before the file is opened (the schema reads them off a probe)
    r.raw("channel_positions_m")
    file, channels, found = _record(r, "identification", "identification_record")
    pos = _positions(r, channels, L)
    wanted = r.raw("identified_modes", None)
    usable = [i for i, (f, z, sh) in enumerate(found) if math.isfinite(f) and math.isfinite(z) and len(sh) == len(channels)]
    if wanted is None:
        picked = usable
    else:
        if not isinstance(wanted, list) or not wanted or any(isinstance(k, bool) or not isinstance(k, int) for k in wanted):
            raise r.error("identified_modes", f"value {wanted!r} must be a list of the record's mode numbers (1-based)")
        bad = [k for k in wanted if k - 1 not in usable]
        if bad:
            raise r.error("identified_modes", f"mode(s) {bad} of {file} have no frequency, damping and shape "
                                              f"estimate; estimated: {[i + 1 for i in usable]}")
        picked = [k - 1 for k in wanted]
    if not picked:
        raise r.error("identification", f"{file} shows no mode with a frequency, damping and shape estimate")
    picked.sort(key=lambda i: found[i][0])
    order = sorted(pos, key=pos.get)
    stations = [pos[i] for i in order]
    supported = r.raw("supported_ends", True)
    if not isinstance(supported, bool):
        raise r.error("supported_ends", f"expected true or false, got {supported!r}")
    shapes = []
    for i in picked:
        s = [found[i][2][c] for c in order]
        if supported:
            if stations[0] > 0.0:
                s = [0.0] + s
            if stations[-1] < L:
                s = s + [0.0]
        peak = max(s, key=abs)
        if peak == 0:
            raise r.error("identification", f"mode {i + 1} of {file} is zero at every given channel")
        shapes.append([v / peak for v in s])  # unit peak: the modal masses below are of these shapes
    if supported:
        stations = ([0.0] if stations[0] > 0.0 else []) + stations + ([L] if stations[-1] < L else [])
    interpolation = r.table.get("interpolation", "cubic_spline")
    masses = _masses(r, L, stations, shapes, [found[i][0] for i in picked], interpolation)
    override = r.raw("damping_percent", None)
    zetas = [found[i][1] for i in picked] if override is None else \
        [z / 100 for z in r.numbers("damping_percent", length=len(picked), minimum=0.0, maximum=100.0)]
    modes = [ModeSpec(found[i][0], z, m, tuple(s)) for i, z, m, s in zip(picked, zetas, masses, shapes)]
    return tuple(stations), modes


def _masses(r: TableReader, L: float, stations, shapes, freqs, interpolation: str) -> list[float]:
    n = len(shapes)
    if r.has("modal_mass_kg") == r.has("added_mass"):
        raise r.error("modal_mass_kg", "a shape from a record has no scale: give modal_mass_kg (one per retained "
                                       f"mode, {n}, of the unit-peak shapes) or an added_mass test, one of them")
    if r.has("modal_mass_kg"):
        return list(r.numbers("modal_mass_kg", length=n, positive=True, maximum=BRIDGE_LIMITS["total_mass_kg"]))
    t = r.sub("added_mass")
    dm = t.number("mass_kg", positive=True, maximum=BRIDGE_LIMITS["total_mass_kg"])
    x = t.number("position_m", minimum=0.0, maximum=L)
    _, _, loaded = _record(t, "identification", "identification_record")
    t.finish()
    lf = sorted(f for f, _, _ in loaded if math.isfinite(f))
    paired = []
    for k, f in enumerate(freqs):
        below = [g for g in lf if f * (1 - _ADDED_MASS_MAX_SHIFT) <= g < f]
        if not below:
            raise t.error("identification", f"no mode of the loaded record lies below mode {k + 1} ({f:.4g} Hz) "
                                            f"within {100 * _ADDED_MASS_MAX_SHIFT:g} %: the added mass did not lower "
                                            "it, so it cannot scale it (put the mass where the mode moves)")
        paired.append(max(below))
    phi = [_shape_at(stations, s, x, interpolation) for s in shapes]
    m = added_mass_modal_masses(freqs, paired, phi, dm)
    for k, v in enumerate(m):
        if not (math.isfinite(v) and abs(phi[k]) >= 0.1):
            raise t.error("position_m", f"mode {k + 1}'s shape is {phi[k]:.3g} at {x:g} m: the mass there hardly "
                                        "moves it, so the test cannot scale it (put it nearer the mode's peak)")
    return m
