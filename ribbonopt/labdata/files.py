"""Write a record the way laboratories do: CSV dialects, every LabVIEW .lvm layout, UFF 58,
TDMS. ``write_record(path, t, data_m_per_s2, names, variant, unit=…)`` converts to the
unit asked for and writes one of :data:`VARIANTS`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["VARIANTS", "write_record"]

G0 = 9.80665
_FACTOR = {"m/s^2": 1.0, "g": G0, "mg": G0 * 1e-3, "mm/s^2": 1e-3}

#: Every layout this writer makes (and the readers must read to the same numbers).
VARIANTS = ("csv-comma", "csv-semicolon-decimal-comma", "csv-tab", "csv-tab-decimal-comma", "csv-ms",
            "lvm-tab-one", "lvm-comma-one", "lvm-tab-decimal-comma-one", "lvm-tab-multi", "lvm-comma-multi",
            "lvm-tab-no", "lvm-segments", "lvm-as-txt", "uff58", "tdms")


def _num(v: np.ndarray, fmt: str, comma: bool) -> list[str]:
    # Python's %-format on a list of floats: np.char.mod gives the same text at twice the time
    s = [fmt % x for x in v.tolist()]
    return [x.replace(".", ",") for x in s] if comma else s


def _csv(path, t, y, names, unit, sep, comma, ms=False):
    head = ("time [ms]" if ms else "time [s]") + sep + sep.join(f"{n} [{unit}]" for n in names)
    cols = [_num(t * (1e3 if ms else 1.0), "%.6f" if not ms else "%.4f", comma)] + \
           [_num(y[:, j], "%.7e", comma) for j in range(y.shape[1])]
    body = "\n".join(sep.join(r) for r in zip(*cols))
    Path(path).write_text("# written by ribbonopt.labdata\n" + head + "\n" + body + "\n", encoding="utf-8")


def _lvm(path, t, y, names, unit, *, sep="\t", comma=False, xcols="One", segments=1, delta_x_text=None):
    m = len(names)
    L = []
    add = L.append
    cells = lambda *c: sep.join(str(x) for x in c)  # noqa: E731
    for k, line in enumerate([("LabVIEW Measurement", ""), ("Writer_Version", "2"), ("Reader_Version", "2"),
                              ("Separator", "Tab" if sep == "\t" else "Comma"), ("Decimal_Separator", "," if comma else "."),
                              ("Multi_Headings", "Yes" if segments > 1 else "No"), ("X_Columns", xcols),
                              ("Time_Pref", "Relative"), ("Operator", "lab"), ("Date", "2026/03/04"),
                              ("Time", "10:11:12,5" if comma else "10:11:12.5"), ("***End_of_Header***", "")]):
        add(cells(*line))
    add("")
    dx = float(t[1] - t[0])
    dxt = delta_x_text or f"{dx:.6f}"
    if comma:
        dxt = dxt.replace(".", ",")
    bounds = np.linspace(0, t.size, segments + 1).astype(int)
    for s0, s1 in zip(bounds[:-1], bounds[1:]):
        x0 = f"{t[s0]:.10E}".replace(".", "," if comma else ".")
        add(cells("Channels", m, ""))
        add(cells("Samples", *([s1 - s0] * m), ""))
        add(cells("Date", *(["2026/03/04"] * m), ""))
        add(cells("Y_Unit_Label", *([unit] * m), ""))
        add(cells("X_Dimension", *(["Time"] * m), ""))
        add(cells("X0", *([x0] * m), ""))
        add(cells("Delta_X", *([dxt] * m), ""))
        add(cells("***End_of_Header***", *([""] * m)))
        tt = _num(t[s0:s1], "%.6f", comma)
        ys = [_num(y[s0:s1, j], "%.7e", comma) for j in range(m)]
        if xcols == "Multi":
            add(sep.join(sum((["X_Value", n] for n in names), [])) + sep + "Comment")
            rows = [sep.join(sum(([a, b] for a, b in zip([ti] * m, r)), [])) for ti, r in zip(tt, zip(*ys))]
        elif xcols == "No":
            add(sep.join(["X_Value", *names, "Comment"]))
            rows = [sep + sep.join(r) for r in zip(*ys)]
        else:
            add(sep.join(["X_Value", *names, "Comment"]))
            rows = [sep.join(r) for r in zip(tt, *ys)]
        L.extend(rows)
        add("")
    Path(path).write_text("\n".join(L) + "\n", encoding="utf-8")


def _uff(path, t, y, names, unit):
    import pyuff

    Path(path).unlink(missing_ok=True)
    uff = pyuff.UFF(str(path))
    for j, name in enumerate(names):
        uff.write_sets(pyuff.prepare_58(
            binary=0, id1=name, id2="NONE", id3="NONE", id4="NONE", id5="NONE", func_type=1, ver_num=0,
            load_case_id=0, rsp_ent_name="NONE", rsp_node=j + 1, rsp_dir=3, ref_ent_name="NONE", ref_node=0, ref_dir=0,
            ord_data_type=4, num_pts=t.size, abscissa_spacing=1, abscissa_min=float(t[0]), abscissa_inc=float(t[1] - t[0]),
            z_axis_value=0.0, abscissa_spec_data_type=17, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0,
            abscissa_temp_unit_exp=0, abscissa_axis_units_lab="s", ordinate_spec_data_type=12, ordinate_len_unit_exp=1,
            ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0, ordinate_axis_units_lab=unit,
            orddenom_spec_data_type=0, orddenom_len_unit_exp=0, orddenom_force_unit_exp=0, orddenom_temp_unit_exp=0,
            orddenom_axis_units_lab="NONE", z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
            z_axis_temp_unit_exp=0, z_axis_axis_units_lab="NONE", data=y[:, j], x=t, spec_data_type=12,
            byte_ordering=1, fp_format=2, n_ascii_lines=11, n_bytes=0), mode="add")


def _tdms(path, t, y, names, unit):
    from nptdms import ChannelObject, TdmsWriter

    with TdmsWriter(str(path)) as w:
        w.write_segment([ChannelObject("accelerations", n, y[:, j],
                                       properties={"wf_increment": float(t[1] - t[0]), "wf_start_offset": float(t[0]),
                                                   "unit_string": unit})
                         for j, n in enumerate(names)])


def write_record(path, t_s, data_m_per_s2, names, variant: str, *, unit: str = "g", delta_x_text: str | None = None) -> Path:
    """Write ``data`` (n, channels) in m/s² as ``unit`` in the layout ``variant``."""
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r}; one of {', '.join(VARIANTS)}")
    t = np.asarray(t_s, float)
    y = np.asarray(data_m_per_s2, float) / _FACTOR[unit]
    names = list(names)
    path = Path(path)
    if variant.startswith("csv"):
        sep = {"comma": ",", "semicolon": ";", "tab": "\t", "ms": ","}[variant.split("-")[1]]
        _csv(path, t, y, names, unit, sep, variant.endswith("decimal-comma"), ms=variant == "csv-ms")
    elif variant.startswith("lvm"):
        sep = "," if "-comma-" in variant and "decimal" not in variant else "\t"
        xcols = "Multi" if "multi" in variant else ("No" if variant.endswith("-no") else "One")
        _lvm(path, t, y, names, unit, sep=sep, comma="decimal-comma" in variant, xcols=xcols,
             segments=3 if variant == "lvm-segments" else 1, delta_x_text=delta_x_text)
    elif variant == "uff58":
        _uff(path, t, y, names, unit)
    else:
        _tdms(path, t, y, names, unit)
    return path
