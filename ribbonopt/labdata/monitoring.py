"""Monitoring exports the way structural-health-monitoring systems write them.

A monitoring system logs a bridge for minutes to months at 50–200 Hz: accelerometers
beside strain gauges, load cells and inclinometers, with a date-time column from the
logging computer's clock. :func:`monitoring_record` makes such a record with a known
truth (ambient response of given modes); :func:`write_monitoring` writes it with the
time column in one of :data:`TIME_VARIANTS` and in one of :data:`DIALECTS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ribbonopt.labdata.modal import ModalSystem, ambient_record

__all__ = ["MonitoringRecord", "monitoring_record", "write_monitoring", "TIME_VARIANTS", "DIALECTS", "iso_times"]

G0 = 9.80665

#: How the time column is written (all of one instant in :func:`iso_times`).
TIME_VARIANTS = ("iso-t", "iso-space", "iso-z", "iso-offset", "iso-offset-compact", "iso-microseconds",
                 "epoch-s", "epoch-ms", "day-first")
#: Separators and the rest: "excel" is what a German Excel saves (semicolons, decimal
#: commas, quoted headers, a byte-order mark, CRLF).
DIALECTS = ("comma", "semicolon-decimal-comma", "tab", "excel")


@dataclass(frozen=True)
class MonitoringRecord:
    """Columns as written: ``t_s`` from the start, ``columns`` (name, unit, values in that unit)."""

    t_s: np.ndarray
    columns: tuple[tuple[str, str, np.ndarray], ...]
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray


def monitoring_record(*, duration_s: float = 720.0, fs: float = 100.0, seed: int = 0,
                      frequencies_hz=(1.9, 4.3), damping_ratios=(0.015, 0.01)) -> MonitoringRecord:
    """Ambient response of two modes: an accelerometer (g) that sees only the first, a
    strain gauge (µm/m) that sees both, a load cell (kN, a cable force of 120 kN with the
    first mode on it) and an inclinometer (deg, drifting), each with its noise."""
    rng = np.random.default_rng(seed)
    f = np.asarray(frequencies_hz, float)
    z = np.asarray(damping_ratios, float)
    shapes = np.array([[1.0, 0.0], [0.5, 1.0]])  # (channels, modes): the accelerometer sits on a node of mode 2
    sysm = ModalSystem(f, z, shapes, np.eye(2), ("acc", "strain"))
    rec = ambient_record(sysm, fs=fs, duration_s=duration_s, seed=seed)
    a = rec.data[:, 0] / np.std(rec.data[:, 0]) * 0.01  # m/s² rms 0.01
    s = rec.data[:, 1] / np.std(rec.data[:, 1]) * 20.0  # µm/m rms 20
    n = rec.t_s.size
    acc_g = a / G0 + 2e-5 * rng.standard_normal(n) + 1.0  # a vertical accelerometer reads 1 g at rest
    strain = s + 0.5 * rng.standard_normal(n) + 150.0
    force = 120.0 + 0.4 * a / 0.01 + 0.02 * rng.standard_normal(n)
    incl = 0.05 + 0.01 * np.sin(2 * math.pi * rec.t_s / 3600) + 1e-4 * rng.standard_normal(n)
    cols = (("Acc_Z", "g", acc_g), ("Strain_1", "µm/m", strain), ("Cable_force", "kN", force), ("Incl_X", "deg", incl))
    return MonitoringRecord(rec.t_s, cols, f, z)


def iso_times(t_s: np.ndarray, variant: str, start_utc: str = "2024-06-10T06:00:00", offset_h: float = 2.0,
              digits: int = 3) -> np.ndarray:
    """The time column's cells for times ``t_s`` (s) from ``start_utc``, as ``variant``
    writes them; a local-time variant writes the clock ``offset_h`` hours ahead of UTC."""
    unit = {0: "s", 3: "ms", 6: "us", 9: "ns"}[digits if variant != "iso-microseconds" else 6]
    t0 = np.datetime64(start_utc, "ns")
    ns = np.round(np.asarray(t_s) * 1e9).astype(np.int64)
    utc = t0 + ns.astype("timedelta64[ns]")
    local = utc + np.timedelta64(int(round(offset_h * 3600)), "s")
    if variant in ("epoch-s", "epoch-ms"):
        sec = (utc - np.datetime64("1970-01-01T00:00:00", "ns")).astype(np.int64)
        return np.char.mod("%.3f", sec / 1e9) if variant == "epoch-s" else np.char.mod("%d", np.round(sec / 1e6))
    if variant in ("iso-t", "iso-space", "day-first"):  # a local clock without a zone
        s = np.datetime_as_string(local, unit=unit)
    elif variant == "iso-z":
        s = np.char.add(np.datetime_as_string(utc, unit=unit), "Z")
    else:
        h, m = divmod(int(round(abs(offset_h) * 60)), 60)
        zone = f"{'+' if offset_h >= 0 else '-'}{h:02d}{':' if variant != 'iso-offset-compact' else ''}{m:02d}"
        s = np.char.add(np.datetime_as_string(local, unit=unit), zone)
    if variant in ("iso-space", "day-first"):
        s = np.char.replace(s, "T", " ")
    if variant == "day-first":  # dd.mm.yyyy hh:mm:ss.fff
        s = np.char.add(np.char.add(np.char.add(np.char.add(_sl(s, 8, 10), "."), np.char.add(_sl(s, 5, 7), ".")),
                                    _sl(s, 0, 4)), _sl(s, 10, None))
    return s


def _sl(s: np.ndarray, a: int, b: int | None) -> np.ndarray:
    return np.array([x[a:b] for x in s.tolist()])


def write_monitoring(path, rec: MonitoringRecord, *, time: str = "iso-t", dialect: str = "comma",
                     t_s: np.ndarray | None = None, header: bool = True, time_header: str = "Time (-)",
                     digits: int = 3) -> Path:
    """Write ``rec`` (with its times replaced by ``t_s`` if given: gaps, repeats, jitter)."""
    if time not in TIME_VARIANTS:
        raise ValueError(f"time variant {time!r}; allowed: {', '.join(TIME_VARIANTS)}")
    if dialect not in DIALECTS:
        raise ValueError(f"dialect {dialect!r}; allowed: {', '.join(DIALECTS)}")
    t = rec.t_s if t_s is None else np.asarray(t_s)
    sep = {"comma": ",", "tab": "\t"}.get(dialect, ";")
    comma = dialect in ("semicolon-decimal-comma", "excel")
    quote = '"' if dialect == "excel" else ""
    tcol = iso_times(t, time, digits=digits)
    if comma and (dialect == "excel" or time.startswith("epoch") or time == "day-first"):
        # the decimal sign of the seconds only (a day-first date keeps its points)
        tcol = np.array([c[:19] + c[19:].replace(".", ",") if not time.startswith("epoch") else c.replace(".", ",")
                         for c in tcol.tolist()])
    cells = [tcol]
    for _, _, v in rec.columns:
        c = np.char.mod("%.7g", v[: t.size])
        cells.append(np.char.replace(c, ".", ",") if comma else c)
    nl = "\r\n" if dialect == "excel" else "\n"
    lines = []
    if header:
        lines.append(sep.join(f"{quote}{h}{quote}" for h in [time_header] + [f"{n} [{u}]" for n, u, _ in rec.columns]))
    lines += [sep.join(r) for r in zip(*(c.tolist() for c in cells))]
    text = nl.join(lines) + nl
    data = text.encode("utf-8")
    if dialect == "excel":
        data = b"\xef\xbb\xbf" + data
    p = Path(path)
    p.write_bytes(data)
    return p
