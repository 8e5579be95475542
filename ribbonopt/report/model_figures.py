"""Figures of the model stage."""

from __future__ import annotations

import numpy as np

from ribbonopt.model.analysis import ModelResult

__all__ = ["mode_shape_figure"]


def mode_shape_figure(res: ModelResult, n_modes: int = 7):
    from ribbonopt.report.figure import subplots

    n = min(n_modes, res.modes.shapes.shape[1])
    fig, axes = subplots(n + 1, 1, figsize=(7, 1.3 * (n + 1)), sharex=True)
    if res.op is not None:  # the plate chain: its joints and the sagged operating point
        x = res.chain.layout.joint_positions_m
        z0 = np.concatenate([[0], res.op.q, [0]])
        shapes = np.vstack([np.zeros(n), res.modes.shapes[:, :n], np.zeros(n)])
        title = f"{res.problem.name}: operating point (midspan sag {res.op.midspan_sag_m:.3f} m)"
        marker = "-o"
    else:  # a modal bridge: its stations, the shapes read between them as the model does
        lay = res.chain.layout
        x = np.linspace(0.0, lay.length_m, 241)
        z0 = np.zeros_like(x)
        shapes = lay.interpolation_matrix(x) @ res.modes.shapes[:, :n]
        title = f"{res.problem.name}: modal bridge, stations ({lay.interpolation})"
        marker = "-"
        axes[0].plot(lay.stations_m, np.zeros_like(lay.stations_m), "k|", ms=8)
    axes[0].plot(x, z0, "k-o" if res.op is not None else "k-", ms=3)
    axes[0].set_ylabel("z (m)")
    axes[0].set_title(title, fontsize=9)
    for a in res.problem.actuators:
        axes[0].axvline(a.position_m, color="tab:red", lw=0.8, ls="--")
    for s in res.problem.sensors:
        axes[0].plot([s.position_m], [np.interp(s.position_m, x, z0)], "v", color="tab:blue")
    f = res.modes.frequencies_hz
    for j in range(n):
        phi = shapes[:, j]
        ax = axes[j + 1]
        ax.plot(x, phi, marker, ms=3, color="tab:blue" if res.modes.types[j] == "symmetric" else "tab:orange")
        ax.axhline(0, color="0.7", lw=0.5)
        ax.set_ylim(-1.15, 1.15)
        ax.text(0.01, 0.95, f"mode {j+1}: {f[j]:.3f} Hz, {res.modes.types[j]}", transform=ax.transAxes,
                va="top", fontsize=8)
    axes[-1].set_xlabel("deck position (m)")
    fig.tight_layout()
    return fig
