"""Measured static maps of a muscle: CSV in, validated arrays out."""

from __future__ import annotations

import csv
import io
import math
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ribbonopt.actuator.forcemap import SarosiMap
from ribbonopt.errors import ProblemError
from ribbonopt.io.names import printable
from ribbonopt.io.read import read_user_text

__all__ = ["StaticMapData", "read_static_map_csv", "parse_static_map_csv", "published_sarosi_dmsp20",
           "published_dmsp20_points", "PRESSURE_RANGE_BAR", "CONTRACTION_RANGE_PCT"]

PRESSURE_RANGE_BAR = (0.0, 10.0)
CONTRACTION_RANGE_PCT = (-5.0, 40.0)  # a muscle may be pre-stretched a few %, contracts ≤ ~25 %
_PRESSURE_COLS = {"pressure_bar": 1.0, "pressure_kpa": 0.01, "pressure_pa": 1e-5}


@dataclass(frozen=True)
class StaticMapData:
    """Points of a static map; pressure gauge (bar), contraction (%), force (N)."""

    p_bar: np.ndarray
    kappa_pct: np.ndarray
    force_N: np.ndarray
    source: str
    nominal_length_m: float | None = None

    @property
    def pressure_levels_bar(self) -> np.ndarray:
        return np.unique(np.round(self.p_bar, 9))

    def __len__(self) -> int:
        return len(self.force_N)


def _num(s: str, file: str, line: int, col: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise ProblemError(f"line {line}: column {col!r} has {s!r}, not a number", file=file, key=col) from None
    if not math.isfinite(v):
        raise ProblemError(f"line {line}: column {col!r} has {s!r}; finite numbers only", file=file, key=col)
    return v


#: Forces above this are not a pneumatic muscle's (the largest Festo muscle, DMSP-40,
#: gives about 6 kN): a value like 1e303 is a unit or file error.
MAX_FORCE_N = 1e5


def _nominal_length(text: str, file: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and 0 < v <= 10):
        raise ProblemError(f"the comment '# nominal_length_m = {text}' needs a length in (0, 10] m", file=file,
                           key="nominal_length_m")
    return v


def parse_static_map_csv(text: str, *, file: str = "<csv>", nominal_length_m: float | None = None) -> StaticMapData:
    """Parse CSV text with columns pressure_bar|pressure_kPa|pressure_Pa,
    contraction_pct|length_m, force_N; ``# nominal_length_m = L`` in a comment or the
    argument gives the nominal length needed for ``length_m``."""
    body = []
    for ln in text.splitlines():
        m = re.match(r"\s*#\s*nominal_length_m\s*[=:]\s*(\S*)", ln)
        if m and nominal_length_m is None:
            nominal_length_m = _nominal_length(m.group(1), file)
        if not ln.lstrip().startswith("#"):
            body.append(ln)
    rows = list(csv.reader(io.StringIO("\n".join(body))))
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ProblemError("empty file: no header and no data", file=file)
    header = [h.strip().lower() for h in rows[0]]
    pcol = next((c for c in header if c in _PRESSURE_COLS), None)
    if pcol is None:
        raise ProblemError(f"missing pressure column; need one of pressure_bar, pressure_kPa, pressure_Pa (have {printable(rows[0], 160)})", file=file)
    kcol = "contraction_pct" if "contraction_pct" in header else ("length_m" if "length_m" in header else None)
    if kcol is None:
        raise ProblemError(f"missing column contraction_pct or length_m (have {printable(rows[0], 160)})", file=file)
    if "force_n" not in header:
        raise ProblemError(f"missing column force_N (have {printable(rows[0], 160)})", file=file)
    if kcol == "length_m" and (nominal_length_m is None or not nominal_length_m > 0):
        raise ProblemError("column length_m needs the nominal length: add '# nominal_length_m = 0.3' "
                           "or pass --nominal-length-m", file=file)
    data = rows[1:]
    if not data:
        raise ProblemError("no data rows below the header", file=file)
    ip, ik, iF = header.index(pcol), header.index(kcol), header.index("force_n")
    P, K, F = [], [], []
    for n, r in enumerate(data, start=2):
        if len(r) < len(header):
            raise ProblemError(f"line {n}: {len(r)} fields, header has {len(header)}", file=file)
        P.append(_num(r[ip], file, n, rows[0][ip]) * _PRESSURE_COLS[pcol])
        k = _num(r[ik], file, n, rows[0][ik])
        K.append(k if kcol == "contraction_pct" else 100 * (nominal_length_m - k) / nominal_length_m)
        F.append(_num(r[iF], file, n, rows[0][iF]))
    P, K, F = map(np.asarray, (P, K, F))
    lo, hi = PRESSURE_RANGE_BAR
    if np.any((P < lo) | (P > hi)):
        bad = P[(P < lo) | (P > hi)][0]
        raise ProblemError(f"pressure {bad:g} bar is out of range; allowed {lo:g} to {hi:g} bar (gauge)", file=file, key=pcol)
    lo, hi = CONTRACTION_RANGE_PCT
    if np.any((K < lo) | (K > hi)):
        bad = K[(K < lo) | (K > hi)][0]
        raise ProblemError(f"contraction {bad:.4g} % is out of range; allowed {lo:g} to {hi:g} %", file=file, key=kcol)
    if np.any(F < 0):
        raise ProblemError(f"force {F[F < 0][0]:g} N is negative; a muscle only pulls", file=file, key="force_N")
    if np.any(F > MAX_FORCE_N):
        raise ProblemError(f"force {F[F > MAX_FORCE_N][0]:g} N is above {MAX_FORCE_N:g} N, more than any pneumatic "
                           "muscle gives; check the unit (N) and the column", file=file, key="force_N")
    if not np.any(F > 0):
        raise ProblemError("every force is 0 N: there is no map to fit", file=file, key="force_N")
    keys = list(zip(np.round(P, 9), np.round(K, 9)))
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ProblemError(f"duplicate point at {dup[0]:g} bar, {dup[1]:.4g} % contraction; average repeats first", file=file)
    for p in np.unique(np.round(P, 9)):
        sel = np.round(P, 9) == p
        order = np.argsort(K[sel])
        f_sorted = F[sel][order]
        if np.any(np.diff(f_sorted) > 1e-9):
            i = int(np.argmax(np.diff(f_sorted) > 1e-9))
            raise ProblemError(
                f"non-monotone points at {p:g} bar: force rises from {f_sorted[i]:g} to {f_sorted[i+1]:g} N as "
                f"contraction grows from {K[sel][order][i]:.4g} to {K[sel][order][i+1]:.4g} %; a static map falls "
                "with contraction (split loading and unloading branches, or average them)", file=file)
    return StaticMapData(P, K, F, source=file, nominal_length_m=nominal_length_m)


def read_static_map_csv(path: str | Path, nominal_length_m: float | None = None) -> StaticMapData:
    text = read_user_text(path, "data file")
    return parse_static_map_csv(text, file=str(path), nominal_length_m=nominal_length_m)


def _data_file(name: str) -> Path:
    return Path(str(resources.files("ribbonopt") / "data" / name))


def published_dmsp20_points() -> StaticMapData:
    return read_static_map_csv(_data_file("dmsp20_300_600kPa.csv"))


def published_sarosi_dmsp20() -> SarosiMap:
    d = tomllib.loads(_data_file("sarosi_dmsp20.toml").read_text())
    return SarosiMap(*(float(d[k]) for k in "abcdef"))
