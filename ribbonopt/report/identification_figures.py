"""Figures of the identification stage."""

from __future__ import annotations

import numpy as np

from ribbonopt.identify.decay import bandpass

__all__ = ["frequency_figure", "decay_figure", "estimates_figure", "correlation_figure"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def frequency_figure(fit):
    plt = _plt()
    n = fit.measured_hz.size
    x = np.arange(1, n + 1)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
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


def decay_figure(rec, ch):
    """The channel's record, and per identified mode its band-passed decay with the
    fitted envelope and the analysis window."""
    plt = _plt()
    x = rec.channel(ch.channel)
    t = rec.t_s
    good = [m for m in ch.modes if m.fit is not None or m.log_decrement is not None]
    fig, axes = plt.subplots(1 + len(good), 1, figsize=(8, 1.9 * (1 + len(good))), sharex=True, squeeze=False)
    ax = axes[0, 0]
    ax.plot(t, x, lw=0.4, color="0.3")
    ax.set_ylabel("m/s²")
    ax.set_title(f"{rec.source} — {ch.channel}")
    for m, a in zip(good, axes[1:, 0]):
        est = m.fit or m.log_decrement
        yb = bandpass(x, rec.sample_rate_hz, m.peak_hz)
        a.plot(t, yb, lw=0.4, color="C0")
        w0, w1 = (m.log_decrement or est).window_s
        a.axvspan(w0, w1, color="C2", alpha=0.08)
        if m.fit is not None:
            f = m.fit
            tt = t[(t >= f.window_s[0]) & (t <= f.window_s[1])]
            env = f.amplitude * np.exp(-f.zeta * 2 * np.pi * f.frequency_hz * (tt - f.window_s[0]))
            a.plot(tt, env, color="C3", lw=1)
            a.plot(tt, -env, color="C3", lw=1)
        txt = f"mode {m.mode}: {est.frequency_hz:.3f} Hz"
        if m.fit is not None:
            txt += f", ζ fit {100 * m.fit.zeta:.3f} %"
        if m.log_decrement is not None:
            txt += f", log-dec {100 * m.log_decrement.zeta:.3f} %"
        a.set_title(txt, fontsize=8, loc="left")
        a.set_ylabel("m/s²")
    axes[-1, 0].set_xlabel("time (s)  — shaded: analysis window, red: fitted envelope")
    fig.tight_layout()
    return fig


def estimates_figure(result):
    """ζ per mode: every channel's two estimates with their 95 % intervals, and the combined value."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    k = 0
    for ch in result.damping:
        for m in ch.modes:
            for est, c, off in ((m.log_decrement, "0.5", -0.12), (m.fit, "C3", 0.12)):
                if est is None:
                    continue
                lo, hi = est.zeta_ci95
                ax.errorbar(m.mode + off + 0.03 * k, 100 * est.zeta, yerr=[[100 * (est.zeta - lo)], [100 * (hi - est.zeta)]],
                            fmt="o", color=c, ms=3, capsize=2)
        k += 1
    for mode, v in result.modal_damping.items():
        ax.hlines(100 * v["zeta"], mode - 0.3, mode + 0.3, color="k", lw=2)
    ax.plot([], [], "o", color="0.5", label="log decrement (paper)")
    ax.plot([], [], "o", color="C3", label="damped-sine fit")
    ax.plot([], [], "-", color="k", lw=2, label="combined")
    ax.set_xlabel("mode")
    ax.set_ylabel("damping ratio (%)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def correlation_figure(fit):
    plt = _plt()
    n = len(fit.parameters)
    fig, ax = plt.subplots(figsize=(2.2 + 1.1 * n, 1.8 + 1.0 * n))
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
