"""Figures of the simulation stage."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d

from ribbonopt.simulate.assess import COMFORT_LIMITS_M_PER_S2, running_rms
from ribbonopt.report.figure import subplots

__all__ = ["acceleration_figure", "spectrum_figure", "actuator_figure", "comfort_figure"]

_COLORS = {"uncontrolled": "0.55", "controlled": "C3"}




def _mid(run, res):
    lo, hi = res.slices["midspan"]
    return run.series.y[:, lo]


def _bands(ax):
    prev = 0.0
    for (name, lim), c in zip(COMFORT_LIMITS_M_PER_S2[:3], ("#e8f5e9", "#fffde7", "#fff3e0")):
        ax.axhspan(prev, lim, color=c, zorder=0)
        mid = np.sqrt(prev * lim) if ax.get_yscale() == "log" and prev > 0 else (prev + lim) / 2
        ax.text(1.001, mid, name, transform=ax.get_yaxis_transform(), fontsize=7, va="center")
        prev = lim


def acceleration_figure(res):
    fig, (ax, ax2) = subplots(2, 1, figsize=(8, 5.2), sharex=True)
    for r in res.runs:
        a = _mid(r, res)
        ax.plot(r.series.t_s, a, lw=0.6, color=_COLORS.get(r.label), label=f"{r.label}: peak {np.abs(a).max():.2f} m/s²")
        n = int(round(1 / res.sample_time_s))
        # the comfort classes are limits on the peak: their bands go behind the peak envelope
        ax2.plot(r.series.t_s, maximum_filter1d(np.abs(a), size=n, mode="nearest"), color=_COLORS.get(r.label),
                 label=f"{r.label}: peak |a| over 1 s")
        ax2.plot(r.series.t_s, running_rms(a, n), color=_COLORS.get(r.label), lw=0.6, ls=":",
                 label=f"{r.label}: 1 s running RMS")
    ax.set_ylabel("midspan acceleration (m/s²)")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{res.case.label}" + (f" at {res.load['pacing_hz']:.2f} Hz" if res.load.get("pacing_hz") else ""))
    _bands(ax2)
    ax2.legend(loc="upper right", fontsize=7)
    ax2.set_ylabel("peak |a| over 1 s (m/s²);\nHiVoSS classes are peak limits")
    ax2.set_xlabel("time (s)")
    ax2.set_ylim(bottom=0)
    fig.tight_layout()
    return fig


def spectrum_figure(res):
    fig, ax = subplots(figsize=(7, 3.6))
    for r in res.runs:
        a = _mid(r, res)
        w = np.hanning(a.size)
        A = np.abs(np.fft.rfft((a - a.mean()) * w)) * 2 / w.sum()
        f = np.fft.rfftfreq(a.size, res.sample_time_s)
        keep = f <= 15
        ax.semilogy(f[keep], np.maximum(A[keep], 1e-6), color=_COLORS.get(r.label), lw=0.8, label=r.label)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude (m/s²)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def actuator_figure(res, problem):
    r = res.runs[-1]
    lo, hi = res.slices["force"]
    plo, phi = res.slices["pressure"]
    ms = problem.muscle
    fig, (a1, a2, a3) = subplots(3, 1, figsize=(8, 6.5), sharex=True)
    t = r.series.t_s
    for m in range(hi - lo):
        a1.plot(t, r.series.y[:, lo + m], lw=0.6, label=f"muscle {m} force")
        a1.plot(t, r.series.force_ref_N[:, m], lw=0.5, ls="--", label=f"muscle {m} reference")
        a2.plot(t, (r.series.y[:, plo + m] - ms.muscle.atmosphere_Pa) * 1e-5, lw=0.6, label=f"muscle {m}")
        a3.plot(t, r.series.spool[:, m], lw=0.5, label=f"muscle {m}")
    a1.axhline(ms.control.min_force_N, color="k", lw=0.6, ls=":")
    a1.set_ylabel(f"force (N), {r.label}")
    a1.legend(loc="upper right", fontsize=7, ncol=2)  # "best" searches every sample of every line
    a2.axhline(ms.muscle.max_pressure_bar, color="k", lw=0.6, ls=":")
    a2.set_ylabel("pressure (bar g)")
    a3.set_ylabel("spool command")
    a3.set_ylim(-1.05, 1.05)
    a3.set_xlabel("time (s)")
    fig.tight_layout()
    return fig


def comfort_figure(summary: list[dict]):
    """Peak midspan acceleration per load case, uncontrolled vs controlled, on the comfort
    bands; a log axis, so a 30 m/s² case leaves CL1–CL3 readable beside it."""
    fig, ax = subplots(figsize=(max(5, 1.3 * len(summary)), 3.8))
    names = [s["case"] for s in summary]
    x = np.arange(len(names))
    peaks = [s["runs"].get(lb, {}).get("peak_acceleration_m_per_s2", np.nan) for s in summary
             for lb in ("uncontrolled", "controlled")]
    pos = [v for v in peaks if np.isfinite(v) and v > 0]
    bottom = min([0.05] + [0.5 * v for v in pos])
    ax.set_yscale("log")
    for off, label in ((-0.2, "uncontrolled"), (0.2, "controlled")):
        vals = [s["runs"].get(label, {}).get("peak_acceleration_m_per_s2", np.nan) for s in summary]
        ax.bar(x + off, [max(v, bottom) - bottom if np.isfinite(v) else np.nan for v in vals], bottom=bottom,
               width=0.38, color=_COLORS[label], label=label, zorder=2)
        for xi, v, s in zip(x + off, vals, summary):
            if np.isfinite(v):
                ax.text(xi, v, s["runs"][label]["comfort_class"], ha="center", va="bottom", fontsize=7)
    _bands(ax)
    ax.set_ylim(bottom, max([2.0 * v for v in pos] + [3.0]))
    ax.set_xticks(x, names, rotation=20)
    ax.set_ylabel("peak midspan acceleration (m/s², log)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
