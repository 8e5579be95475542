"""Figures of the identification stage, built on :class:`matplotlib.figure.Figure`
(no pyplot state, no backend switching: safe inside a notebook)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ribbonopt.identify.decay import bandpass
from ribbonopt.identify.survey import mode_band

__all__ = ["frequency_figure", "correlation_figure", "spectrum_figure", "stabilisation_figure", "decay_figure",
           "amplitude_figure", "estimates_figure"]


def frequency_figure(fit) -> Figure:
    fig = Figure(figsize=(7, 5))
    a1, a2 = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    n = fit.measured_hz.size
    x = np.arange(1, n + 1)
    a1.plot(x, fit.measured_hz, "ks", label="measured")
    a1.plot(x, fit.initial_hz, "o", mfc="none", color="0.5", label="model, start")
    a1.plot(x, fit.fitted_hz, "x", color="C3", ms=8, label="model, fitted")
    a1.set_ylabel("frequency (Hz)")
    a1.legend(fontsize=8)
    a1.set_title(f"natural frequencies: {fit.configuration}")
    w = 0.38
    a2.bar(x - w / 2, fit.initial_residual_percent, w, color="0.7", label="start")
    a2.bar(x + w / 2, fit.residual_percent, w, color="C3", label="fitted")
    a2.axhline(0, color="k", lw=0.6)
    a2.set_ylabel("model − measured (%)")
    a2.set_xlabel("mode")
    a2.set_xticks(x)
    a2.legend(fontsize=8)
    fig.tight_layout()
    return fig


def correlation_figure(fit) -> Figure:
    n = len(fit.parameters)
    fig = Figure(figsize=(2.2 + 1.1 * n, 1.8 + 1.0 * n))
    ax = fig.subplots()
    C = np.nan_to_num(fit.correlation)
    im = ax.imshow(C, vmin=-1, vmax=1, cmap="RdBu_r")
    for i in range(n):
        for j in range(n):
            ax.text(j, i, f"{C[i, j]:+.2f}", ha="center", va="center", fontsize=9)
    ax.set_xticks(range(n), fit.parameters, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(n), fit.parameters, fontsize=8)
    ax.set_title(f"parameter correlation (cond. {fit.condition_number:.3g})", fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    return fig


def _short(s: str, n: int = 50) -> str:
    return s if len(s) <= n else "…" + s[-(n - 1):]


def spectrum_figure(an, model_hz, pairing) -> Figure:
    """Singular values of the spectral matrix with the found modes, the model's modes and
    the mains lines."""
    sp = an.spectrum
    fig = Figure(figsize=(8, 4))
    ax = fig.subplots()
    for k in range(sp.singular_values.shape[1]):
        ax.semilogy(sp.f_hz, sp.singular_values[:, k], lw=0.9 if k == 0 else 0.6, color="k" if k == 0 else f"0.{5 + min(k, 4)}",
                    label="singular values" if k == 0 else None)
    top = float(np.max(sp.singular_values[:, 0])) if sp.f_hz.size else 1.0
    for p in an.fdd:
        ax.plot(p.frequency_hz, p.height * 1.6, "v", color="C0", ms=5)
    ax.plot([], [], "v", color="C0", label="FDD peaks")
    for m, pr in zip(an.modes, pairing):
        c = "C3" if pr.model_mode is not None else "C1"
        ax.axvline(m.frequency_hz, color=c, lw=1.0, ls="--")
        ax.text(m.frequency_hz, top * 3, f"{m.frequency_hz:.3g}" + ("" if pr.model_mode is None else f"\n(M{pr.model_mode})"),
                color=c, fontsize=7, ha="center", va="bottom")
    ax.plot([], [], "--", color="C3", label="found, paired with model mode M")
    ax.plot([], [], "--", color="C1", label="found, not in the model")
    for k, f in enumerate(model_hz):
        if an.band_hz[0] <= f <= an.band_hz[1]:
            ax.axvline(f, color="0.6", lw=0.8, ls=":")
    ax.plot([], [], ":", color="0.6", label="model modes")
    for f in an.mains_hz:
        ax.axvline(f, color="m", lw=0.8, ls="-.")
    if an.mains_hz:
        ax.plot([], [], "-.", color="m", label="mains lines")
    ax.set_xlim(an.band_hz)
    floor = float(np.percentile(sp.singular_values[:, -1], 5)) if sp.f_hz.size else top * 1e-6
    ax.set_ylim(max(0.3 * floor, top * 1e-10), top * 30)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("singular value ((m/s²)²/Hz)")
    ax.set_title(f"{_short(an.record.source)}: spectral matrix, {an.kind} record", fontsize=9)
    ax.legend(fontsize=7, loc="lower left", ncol=2)
    ax.grid(alpha=0.25, which="both")
    fig.tight_layout()
    return fig


def stabilisation_figure(an) -> Figure:
    """SSI-cov poles per model order: stable ones filled, the selected modes as lines."""
    P = an.ssi.poles
    fig = Figure(figsize=(8, 4.2))
    ax = fig.subplots()
    for o, f, st in zip(P.orders, P.f_hz, P.stable):
        ax.plot(f[~st], np.full((~st).sum(), o), ".", color="0.75", ms=2)
        ax.plot(f[st], np.full(st.sum(), o), "o", color="C0", ms=3, mfc="none")
    ax.plot([], [], ".", color="0.75", label="pole")
    ax.plot([], [], "o", color="C0", mfc="none", label="stable (f 1 %, ζ 5 %, MAC 0.98)")
    for m in an.ssi.modes:
        ax.axvline(m.frequency_hz, color="C3", lw=0.8)
    ax.plot([], [], "-", color="C3", label="selected mode")
    ax2 = ax.twinx()
    ax2.semilogy(an.spectrum.f_hz, an.spectrum.singular_values[:, 0], color="k", lw=0.5, alpha=0.5)
    ax2.set_yticks([])
    ax.set_xlim(an.band_hz)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("model order")
    ax.set_title(f"{_short(an.record.source)}: SSI-cov stabilisation diagram ({an.ssi.block_rows} block rows, "
                 f"{an.ssi.sample_rate_hz:.4g} Hz)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


def decay_figure(an) -> Figure | None:
    """Per found mode of a decay record: the band-passed channel that carried it best, the
    band and the window analysed, and the fitted envelope."""
    items = []
    for m in an.modes:
        fits = [d for d in m.decays if d.fit is not None]
        if fits:
            items.append((m, max(fits, key=lambda d: d.fit.amplitude)))
    if not items:
        return None
    rec = an.record
    fig = Figure(figsize=(8, 1.9 * len(items) + 0.6))
    axes = np.atleast_1d(fig.subplots(len(items), 1, sharex=True, squeeze=False)[:, 0])
    t = rec.t_s
    for (m, d), ax in zip(items, axes):
        f = d.fit
        lo, hi = mode_band(m.frequency_hz, [x.frequency_hz for x in an.modes])
        x = bandpass(rec.channel(d.channel), rec.sample_rate_hz, m.frequency_hz, band=(lo, hi))
        ax.plot(t, x, lw=0.3, color="C0")
        ax.axvspan(f.window_s[0], f.window_s[1], color="C2", alpha=0.1)
        tt = t[(t >= f.window_s[0]) & (t <= f.window_s[1])]
        env = f.amplitude * np.exp(-f.zeta * 2 * np.pi * f.frequency_hz * (tt - f.window_s[0]))
        ax.plot(tt, env, color="C3", lw=1)
        ax.plot(tt, -env, color="C3", lw=1)
        for ti in an.excitation.times_s:
            ax.axvline(ti, color="k", lw=0.5, ls=":")
        ax.set_title(f"{m.frequency_hz:.4g} Hz, ζ {100 * m.zeta:.3f} %: channel {d.channel}, impact {d.impact}, "
                     f"band {lo:.3g}–{hi:.3g} Hz, window {f.window_s[0]:.2f}–{f.window_s[1]:.2f} s",
                     fontsize=8, loc="left")
        ax.set_ylabel("m/s²")
    axes[-1].set_xlabel("time (s) — shaded: analysis window; red: fitted envelope; dotted: impacts")
    fig.suptitle(f"{_short(rec.source)}: free decays", fontsize=9)
    fig.tight_layout()
    return fig


def amplitude_figure(an) -> Figure | None:
    """f(a) and ζ(a) of every mode whose sliding-window fits exist; drifting ones marked."""
    ms = [m for m in an.modes if m.amplitude is not None]
    if not ms:
        return None
    fig = Figure(figsize=(8, 4))
    a1, a2 = fig.subplots(1, 2)
    for k, m in enumerate(ms):
        A = m.amplitude
        c = f"C{k % 10}"
        lab = f"{m.frequency_hz:.4g} Hz" + (" (f drifts)" if A.frequency_drifts else "") + \
              (" (ζ drifts)" if A.zeta_drifts else "")
        a1.semilogx(A.amplitude_m_per_s2, 100 * (A.frequency_hz / m.frequency_hz - 1), "o-", color=c, ms=3, label=lab)
        a1.axhspan(100 * (m.frequency_ci95_hz[0] / m.frequency_hz - 1), 100 * (m.frequency_ci95_hz[1] / m.frequency_hz - 1),
                   color=c, alpha=0.08)
        a2.semilogx(A.amplitude_m_per_s2, 100 * A.zeta, "o-", color=c, ms=3)
        a2.axhspan(100 * m.zeta_ci95[0], 100 * m.zeta_ci95[1], color=c, alpha=0.08)
    a1.set_xlabel("amplitude (m/s²)")
    a1.set_ylabel("f / f_reported − 1 (%)")
    a2.set_xlabel("amplitude (m/s²)")
    a2.set_ylabel("ζ (%)")
    a1.legend(fontsize=7)
    for a in (a1, a2):
        a.grid(alpha=0.3, which="both")
    fig.suptitle(f"{_short(an.record.source)}: frequency and damping against amplitude "
                 "(sliding 6-period windows; shaded: reported 95 % interval)", fontsize=9)
    fig.tight_layout()
    return fig


def estimates_figure(result) -> Figure:
    """ζ per model mode: every record's estimate with its 95 % interval, and the combined value."""
    fig = Figure(figsize=(7, 3.8))
    ax = fig.subplots()
    for k, (an, pr) in enumerate(zip(result.analyses, result.pairings)):
        for m, p in zip(an.modes, pr):
            if p.model_mode is None or not m.estimated:
                continue
            lo, hi = m.zeta_ci95
            yerr = [[100 * (m.zeta - lo)], [100 * (hi - m.zeta)]] if math.isfinite(lo) else None
            ax.errorbar(p.model_mode + 0.06 * (k - 0.5 * (len(result.analyses) - 1)), 100 * m.zeta, yerr=yerr,
                        fmt="o", color=f"C{k % 10}", ms=3, capsize=2)
    for mode, v in result.modal_damping.items():
        ax.hlines(100 * v["zeta"], mode - 0.3, mode + 0.3, color="k", lw=2)
    ax.plot([], [], "o", color="C0", label="one record (colour per record)")
    ax.plot([], [], "-", color="k", lw=2, label="combined, written into the problem")
    ax.set_xlabel("model mode")
    ax.set_ylabel("damping ratio (%)")
    ax.set_title("modal damping estimates paired with the model", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
