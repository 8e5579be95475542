"""Figures of the tuning stage."""

from __future__ import annotations

import matplotlib
import numpy as np

from ribbonopt.control.loop.closed_loop import z_to_s
from ribbonopt.control.loop.evaluate import evaluate_batch
from ribbonopt.report.figure import subplots

__all__ = ["plane_figure", "root_locus_figure", "damping_figure", "worst_case_plane", "root_locus_data",
           "locus_scenarios"]




def worst_case_plane(res, n: int = 25, n_scenarios: int = 10):
    """Worst-case ζ1 (%) on a (g, τ) grid at the design's filter, over the scenarios that
    bind (lowest ζ1 or margin at the optimum); NaN where another mode falls below the floor
    the optimiser designed to (so no feasible point looks better than the optimum for a
    looser constraint)."""
    pl = res.plants
    order = np.argsort(res.zeta[:, 0])[:n_scenarios]
    bank = pl.bank.subset(order)
    p = res.params
    sp_hi = 2 * p.gains_Ns_per_m[0]
    gains = np.linspace(sp_hi / n, sp_hi, n)
    delays = np.linspace(max(0.0, p.delay_s - 0.15), p.delay_s + 0.15, n)
    G, D = np.meshgrid(gains, delays)
    ev = evaluate_batch(bank, p, G.ravel(), D.ravel(), np.full(G.size, p.lowpass_hz), steps=4, newton=3)
    live = bank.other_modes
    floors = res.floors if res.design_floors is None else res.design_floors
    marg = np.where(live[None], ev.zeta - floors[None, None, :], np.inf).min(axis=(1, 2))
    z1 = ev.zeta[:, :, 0].min(axis=1)
    z1 = np.where(ev.converged.all(axis=(1, 2)) & (marg >= 0), z1, np.nan)
    return gains, delays, 100 * z1.reshape(G.shape)


def plane_figure(res):
    g, d, Z = worst_case_plane(res)
    fig, ax = subplots(figsize=(6.5, 4.5))
    m = ax.pcolormesh(g / 1e3, d * 1e3, Z, shading="auto", cmap="viridis")
    fig.colorbar(m, ax=ax, label="worst-case ζ₁ (%)")
    ax.plot(res.params.gains_Ns_per_m[0] / 1e3, res.params.delay_s * 1e3, "r*", ms=14, label="robust optimum")
    g_force = res.params.gains_Ns_per_m[0] * res.force_available_N / max(res.force_amplitude_N, 1e-9)
    ax.axvline(g_force / 1e3, color="w", ls="--", lw=1, label="force limit at design response")
    ax.set_xlabel("gain g (kN s/m)")
    ax.set_ylabel("delay τ (ms)")
    ax.set_title(f"worst-case mode-1 damping, low-pass {res.params.lowpass_hz:.2f} Hz (white: another mode too low)",
                 fontsize=8)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def locus_scenarios(res, most: int = 4) -> list[int]:
    """Rows of the design set the root locus shows: the empty deck, the worst ζ₁, and the
    rows where another mode comes closest to its floor (at most ``most``)."""
    rows = [0, int(np.argmin(res.zeta[:, 0]))]
    live = res.plants.bank.other_modes
    floors = res.floors if res.design_floors is None else res.design_floors
    margin = np.where(live, res.zeta - floors[None, :], np.inf).min(axis=1)
    rows += [int(i) for i in np.argsort(margin)]
    return list(dict.fromkeys(rows))[:most]


def root_locus_data(res, rows, n: int = 60):
    """(gain factors, s-plane poles (n, len(rows), modes)) of the structural modes as the
    gain goes from 0 to 1.5 × the design's, each root followed by the continuation from
    its open-loop pole (so a branch is a mode by construction)."""
    p = res.params
    bank = res.plants.bank.subset(np.asarray(rows, int))
    factors = np.linspace(0.0, 1.5, n)
    ev = evaluate_batch(bank, p, factors * p.gains_Ns_per_m[0], np.full(n, p.delay_s), np.full(n, p.lowpass_hz))
    return factors, z_to_s(ev.z, p.sample_time_s)


def root_locus_figure(res, n: int = 60):
    """The structural poles of the empty deck, the worst scenario and those whose other
    modes bind, from the open loop (o) through the design gain (x) to 1.5 × it."""
    rows = locus_scenarios(res)
    factors, s = root_locus_data(res, rows, n)
    fig, ax = subplots(figsize=(7, 5.2))
    colours = ("tab:blue", "tab:red", "tab:green", "tab:purple")
    i_design = int(np.argmin(np.abs(factors - 1.0)))
    for k, (row, c) in enumerate(zip(rows, colours)):
        for j in range(s.shape[2]):
            b = s[:, k, j]
            ok = np.isfinite(b) & (b.imag < 2 * np.pi * 12)
            ax.plot(b.real[ok], b.imag[ok] / (2 * np.pi), "-", color=c, lw=1,
                    label=res.scenario_names[row] if j == 0 else None)
        ax.plot(s[0, k].real, s[0, k].imag / (2 * np.pi), "o", mfc="none", color=c, ms=5)
        ax.plot(s[i_design, k].real, s[i_design, k].imag / (2 * np.pi), "x", color=c, ms=7)
    for zeta in (0.01, 0.05, 0.1):
        w = np.linspace(0, 2 * np.pi * 12, 50)
        ax.plot(-zeta * w / np.sqrt(1 - zeta**2), w / (2 * np.pi), ":", color="0.6", lw=0.8)
        ax.text(-zeta * w[-1] / np.sqrt(1 - zeta**2), 12, f"ζ={zeta:g}", fontsize=7, color="0.4", clip_on=True,
                in_layout=False)  # a label off the shown range must not squeeze the axes
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlim(max(-15.0, float(np.nanmin(s.real)) * 1.05), None)
    ax.set_ylim(0, 12.5)
    ax.set_xlabel("Re s (1/s)")
    ax.set_ylabel("Im s / 2π (Hz)")
    ax.set_title(f"root locus over {len(rows)} scenarios, gain 0 (o) → design {res.params.gains_Ns_per_m[0]:.0f} "
                 "N s/m (x) → 1.5 ×", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


def damping_figure(res):
    fig, ax = subplots(figsize=(7, 4))
    nm = res.zeta.shape[1]
    rng = np.random.default_rng(0)
    for j in range(nm):
        x = j + 1 + 0.12 * rng.standard_normal(res.zeta.shape[0])
        ax.plot(x, 100 * res.zeta[:, j], ".", color="tab:blue", ms=3, alpha=0.6, label="closed loop" if j == 0 else None)
        ax.plot(x, 100 * res.open_loop_zeta[:, j], ".", color="0.6", ms=3, alpha=0.6, label="open loop" if j == 0 else None)
        ax.hlines(100 * res.floors[j], j + 0.6, j + 1.4, color="tab:red", lw=1, label="floor" if j == 1 else None)
    ax.set_yscale("log")
    ax.set_xticks(range(1, nm + 1), [f"{j+1}\\n{t[:4]}" for j, t in enumerate(res.mode_types)])
    ax.set_ylabel("damping ratio (%)")
    ax.set_title(f"damping per mode, {res.zeta.shape[0]} scenarios: worst ζ₁ {100*res.worst_case_zeta1:.2f} % "
                 f"(open loop {100*res.open_loop_zeta1:.2f} %)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def margins_figure(res):
    """Each mode's worst damping over the design scenarios against extra loop delay and
    against a gain factor, with its floor: where a curve meets its floor is the margin."""
    m = res.margins
    fig, (ax_d, ax_g) = subplots(1, 2, figsize=(10, 4), sharey=True)
    live = m.coupled.any(axis=0)
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for j in np.nonzero(live)[0]:
        c = colours[j % len(colours)]
        zd = np.where(m.coupled[None, :, j], m.zeta_over_delay[:, :, j], np.inf).min(axis=1)
        zg = np.where(m.coupled[None, :, j], m.zeta_over_gain[:, :, j], np.inf).min(axis=1)
        ax_d.plot(1e3 * m.delay_scan_s, 100 * np.maximum(zd, -1.0), color=c, lw=1.2, label=f"mode {j + 1}")
        ax_g.plot(m.gain_scan, 100 * np.maximum(zg, -1.0), color=c, lw=1.2)
        for ax in (ax_d, ax_g):
            ax.axhline(100 * m.floors[j], color=c, lw=0.7, ls="--")
    tol = m.to_json()["tolerated"]
    for ax in (ax_d, ax_g):
        ax.axhline(0, color="k", lw=0.8)
        ax.grid(alpha=0.3)
    ax_d.axvline(0, color="0.4", lw=0.8)
    ax_g.axvline(1, color="0.4", lw=0.8)
    ax_g.set_xscale("log")
    ax_d.set_xlabel("extra loop delay (ms); negative: less")
    ax_g.set_xlabel("gain factor on the design gain")
    ax_d.set_ylabel("worst ζ over the design scenarios (%)")
    ax_d.set_yscale("symlog", linthresh=0.5, linscale=1.5)  # the floors sit at a few tenths of a per cent
    ax_d.set_ylim(-1.0, None)
    ed, bd = tol["extra_delay_ms"], tol["extra_delay_binding"]
    ax_d.set_title("margin to the floor: " + ("more than the scan" if ed is None else f"+{ed:.1f} ms (mode {bd['mode']}, "
                                                                            f"{bd['scenario']})") + "; floors dashed",
                   fontsize=9)
    gu, bg = tol["gain_up_factor"], tol["gain_up_binding"]
    ax_g.set_title("margin to the floor: " + ("more than the scan" if gu is None else f"× {gu:.2f} (mode {bg['mode']}, "
                                                                          f"{bg['scenario']})"), fontsize=9)
    ax_d.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig


def loop_figure(res):
    """The loop L = −G of the empty deck and of the worst scenario: Bode with its gain and
    delay margins marked, and the Nyquist plot of G with the critical point +1 and the
    saturation certificate's sector line Re G = 1/k (circle criterion; the Tsypkin curve
    with the certificate's multiplier η beside it)."""
    fig, (ax_m, ax_p, ax_n) = subplots(1, 3, figsize=(13, 4))
    for (label, lm), c in zip(res.loop_margins.items(), ("tab:blue", "tab:red")):
        f = lm.w_rad_per_sample / (2 * np.pi * lm.Ts)
        L = -lm.G
        band = (f >= 0.3) & (f <= 30.0)  # the structural modes; the delay line winds the phase beyond
        ax_m.semilogx(f[band], 20 * np.log10(np.abs(L[band])), color=c, lw=1, label=label)
        ax_p.semilogx(f[band], np.degrees(np.angle(L[band])), ".", color=c, ms=0.8)
        for h, pm in zip(lm.gain_crossover_hz, lm.phase_margin_deg):
            ax_m.plot(h, 0.0, "o", color=c, ms=3)
            ax_p.plot(h, pm - 180.0 if pm > 0 else pm + 180.0, "o", color=c, ms=3)
        gm, dm = lm.gain_margin_up, lm.min_delay_margin_s
        ax_m.text(0.02, 0.04 if c == "tab:blue" else 0.12, f"{label}: margin to instability: gain × {gm:.2f}, delay "
                  f"+{1e3 * dm:.1f} / −{1e3 * lm.min_less_delay_margin_s:.1f} ms", transform=ax_m.transAxes,
                  fontsize=7, color=c)
        ax_n.plot(lm.G.real, lm.G.imag, color=c, lw=0.8, label=f"G, {label}")
        cert = res.certificate
        if cert is not None and cert.multiplier_eta > 0 and c == "tab:blue":
            Gt = (1 + cert.multiplier_eta * (1 - np.exp(-1j * lm.w_rad_per_sample))) * lm.G
            ax_n.plot(Gt.real, lm.G.imag, color=c, lw=0.6, ls=":", label=f"Tsypkin curve, η = {cert.multiplier_eta:.3g}")
    ax_m.axhline(0, color="k", lw=0.7)
    ax_m.set_ylabel("|L| (dB)")
    ax_m.set_xlabel("frequency (Hz)")
    ax_m.legend(fontsize=7, loc="upper right")
    ax_m.set_ylim(-60, 40)
    ax_p.set_ylabel("∠L (deg, wrapped); gain crossovers marked")
    ax_p.set_xlabel("frequency (Hz)")
    ax_p.set_ylim(-180, 180)
    ax_p.set_yticks([-180, -90, 0, 90, 180])
    ax_n.plot([1], [0], "kx", ms=8, label="critical point +1")
    cert = res.certificate
    if cert is not None and cert.certified_sector > 0:
        ax_n.axvline(1 / cert.certified_sector, color="tab:green", lw=1,
                     label=f"sector line Re = 1/k, k = {cert.certified_sector:.2f}")
    ax_n.set_xlim(-2.5, 2.5)
    ax_n.set_ylim(-2.5, 2.5)
    ax_n.set_aspect("equal")
    ax_n.set_xlabel("Re G")
    ax_n.set_ylabel("Im G")
    ax_n.legend(fontsize=6, loc="lower left")
    for ax in (ax_m, ax_p, ax_n):
        ax.grid(alpha=0.3)
    fig.suptitle("the sampled loop: Bode of L = −G (margins), Nyquist of G (positive feedback)", fontsize=9)
    fig.tight_layout()
    return fig
