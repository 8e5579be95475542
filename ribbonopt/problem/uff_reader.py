"""Mode shapes from a universal file (UFF/UNV): dataset 55 (data at nodes, normal modes)
with the nodes' coordinates from dataset 2411 or 15 in the same file.

What is read of each dataset 55 of analysis type 2 (normal mode): its mode number, the
frequency (Hz), the modal mass and the viscous damping ratio (record 8), and per node
the displacement component that is vertical. A node's deck position is its coordinate
along the deck axis less ``origin_m``; nodes at one position (the two edges of a deck,
say) are averaged, so a torsion's opposite edges cancel and a bending shape remains. A
modal mass of 0 in the file means shapes scaled to unit modal mass (the common FE
convention). Numbers are read as they stand, so fields that touch (``1.0E+00-2.0E+00``)
are two numbers.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.io.read import read_user_text

__all__ = ["UffModes", "read_uff_modes", "AXES"]

AXES = ("x", "y", "z")
_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[EeDd][-+]?\d+)?")


@dataclass(frozen=True)
class UffModes:
    """Retained modes as read: stations (m), per mode (number, Hz, kg, ζ, shape at the stations)."""

    stations_m: tuple[float, ...]
    numbers: tuple[int, ...]
    frequencies_hz: tuple[float, ...]
    modal_masses_kg: tuple[float, ...]
    damping_ratios: tuple[float, ...]
    shapes: tuple[tuple[float, ...], ...]


def _numbers(line: str) -> list[float]:
    return [float(x.replace("D", "E").replace("d", "e")) for x in _NUMBER.findall(line)]


def _datasets(text: str) -> list[tuple[int, list[str]]]:
    """(dataset number, its lines) between ``-1`` delimiter lines."""
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        if lines[i].strip() == "-1" and i + 1 < len(lines) and lines[i + 1].strip().isdigit():
            j = i + 2
            while j < len(lines) and lines[j].strip() != "-1":
                j += 1
            out.append((int(lines[i + 1].strip()), lines[i + 2:j]))
            i = j + 1
        else:
            i += 1
    return out


def _nodes(sets, path: Path, key: str) -> dict[int, np.ndarray]:
    nodes: dict[int, np.ndarray] = {}
    for number, lines in sets:
        if number == 2411:  # two records per node: label …, then x y z
            for a, b in zip(lines[0::2], lines[1::2]):
                head, xyz = _numbers(a), _numbers(b)
                if len(head) >= 1 and len(xyz) >= 3:
                    nodes[int(head[0])] = np.array(xyz[:3])
        elif number == 15:  # one record per node: label, 3 integers, x y z
            for a in lines:
                v = _numbers(a)
                if len(v) >= 7:
                    nodes[int(v[0])] = np.array(v[4:7])
    if not nodes:
        raise ProblemError("no node coordinates (dataset 2411 or 15) in the file: the deck positions of the "
                           "shapes' nodes are needed", file=str(path), key=key)
    return nodes


def read_uff_modes(path: Path, key: str, *, vertical: str = "z", deck_axis: str = "x", origin_m: float = 0.0,
                   modes: tuple[int, ...] | None = None) -> UffModes:
    """The normal modes of a universal file, as deck stations (see the module docstring)."""
    text = read_user_text(path, "universal file (UFF)")
    sets = _datasets(text)
    nodes = _nodes(sets, path, key)
    iv, ia = AXES.index(vertical), AXES.index(deck_axis)
    found = []
    for number, lines in sets:
        if number != 55 or len(lines) < 8:
            continue
        r6 = _numbers(lines[5])
        if len(r6) < 6 or int(r6[1]) != 2:  # analysis type 2: normal mode
            continue
        ndv = int(r6[5])  # values per node: x, y, z (then rotations) of the displacement
        if int(r6[4]) in (5, 6):
            raise ProblemError("complex mode shapes (data type 5/6) are not read; export real normal modes",
                               file=str(path), key=key)
        if ndv < iv + 1:
            raise ProblemError(f"a mode holds {ndv} value(s) per node; the vertical component {vertical!r} is "
                               f"not among them", file=str(path), key=key)
        r7, r8 = _numbers(lines[6]), _numbers(lines[7])
        mode_no = int(r7[3]) if len(r7) >= 4 else len(found) + 1
        freq, mass, zeta = r8[0], (r8[1] if len(r8) > 1 else 0.0), (r8[2] if len(r8) > 2 else 0.0)
        values: dict[int, float] = {}
        rest = lines[8:]
        for a, b in zip(rest[0::2], rest[1::2]):
            label, vals = _numbers(a), _numbers(b)
            if label and len(vals) >= ndv:
                values[int(label[0])] = vals[iv]
        missing = [n for n in values if n not in nodes]
        if missing:
            raise ProblemError(f"mode {mode_no}: node {missing[0]} has no coordinates in the file", file=str(path),
                               key=key)
        found.append((mode_no, freq, mass if mass > 0 else 1.0, zeta, values))
    if not found:
        raise ProblemError("no normal modes (dataset 55, analysis type 2) in the file", file=str(path), key=key)
    if modes is not None:
        have = {m[0] for m in found}
        absent = [m for m in modes if m not in have]
        if absent:
            raise ProblemError(f"mode {absent[0]} is not in the file; it holds modes {sorted(have)}",
                               file=str(path), key=key)
        found = [m for m in found if m[0] in modes]
    labels = sorted(set().union(*(m[4] for m in found)))
    pos = np.array([nodes[n][ia] - origin_m for n in labels])
    stations = np.unique(np.round(pos, 9))
    shapes = []
    for m in found:
        v = np.array([m[4].get(n, np.nan) for n in labels])
        if np.isnan(v).any():
            raise ProblemError(f"mode {m[0]} lacks values at some nodes the other modes have", file=str(path), key=key)
        shapes.append(tuple(float(v[np.isclose(np.round(pos, 9), s)].mean()) for s in stations))
    return UffModes(tuple(map(float, stations)), tuple(m[0] for m in found), tuple(m[1] for m in found),
                    tuple(m[2] for m in found), tuple(m[3] for m in found), tuple(shapes))
