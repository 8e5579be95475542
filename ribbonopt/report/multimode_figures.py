"""Figures of the multivariable tuning: the mode-1 / mode-2 Pareto front and the
damping of every mode in every design scenario."""

from __future__ import annotations

import numpy as np

from ribbonopt.report.figure import subplots

__all__ = ["pareto_figure", "multimode_damping_figure", "pareto_table"]


def pareto_figure(res):
    """Worst-case ζ₁ against worst-case ζ₂: the solved front, the tuned design, and the
    open loop."""
    f = res.pareto
    fig, ax = subplots(figsize=(6, 4.5))
    z1 = np.array([p.zeta1 for p in f.points])
    z2 = np.array([p.zeta2 for p in f.points])
    ok = np.array([p.feasible for p in f.points])
    ax.plot(100 * z2[ok], 100 * z1[ok], "o-", color="tab:blue", label="front (each point a solved design)")
    if (~ok).any():
        ax.plot(100 * z2[~ok], 100 * z1[~ok], "x", color="tab:red", label="no admissible design")
    ax.plot([100 * f.design[1]], [100 * f.design[0]], "*", ms=12, color="tab:orange",
            label=f"tuned: max–min over modes {', '.join(str(m) for m in res.controller.modes)}")
    ax.plot([100 * res.open_loop_worst[1]], [100 * res.open_loop_worst[0]], "s", color="0.5", label="open loop")
    ax.set_xlabel("worst-case ζ₂ (%)")
    ax.set_ylabel("worst-case ζ₁ (%)")
    ax.set_title(f"what mode 2's damping costs mode 1 ({len(res.design.scenario_names)} design scenarios)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def multimode_damping_figure(res):
    ev = res.score.evaluation
    zeta = ev.zeta
    P = res.design
    fig, ax = subplots(figsize=(7, 4))
    rng = np.random.default_rng(0)
    nm = zeta.shape[1]
    for j in range(nm):
        x = j + 1 + 0.12 * rng.standard_normal(zeta.shape[0])
        target = j in P.targets
        ax.plot(x, 100 * np.maximum(zeta[:, j], 1e-3), ".", color="tab:orange" if target else "tab:blue", ms=3,
                alpha=0.7, label=("target mode" if target else "other mode") if j in (P.targets[0], 3) else None)
        if np.isfinite(P.floors[j]):
            ax.hlines(100 * P.floors[j], j + 0.6, j + 1.4, color="tab:red", lw=1, label="floor" if j == 3 else None)
        ax.hlines(100 * res.open_loop_worst[j], j + 0.6, j + 1.4, color="0.5", lw=1, ls=":",
                  label="open loop (worst)" if j == 0 else None)
    ax.set_yscale("log")
    ax.set_xticks(range(1, nm + 1))
    ax.set_xlabel("mode")
    ax.set_ylabel("damping ratio (%)")
    ax.set_title(f"every mode in every design scenario: worst target-mode ζ {100 * res.score.objective:.2f} %",
                 fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def pareto_table(res) -> str:
    """The front as a Markdown table (what the figure shows, in numbers)."""
    rows = ["| ε on worst ζ₂ | worst ζ₁ | worst ζ₂ | admissible |", "|---|---|---|---|"]
    for p in res.pareto.points:
        eps = "— (max ζ₁)" if p.epsilon_zeta2 is None and p is res.pareto.points[0] else \
            "— (max ζ₂)" if p.epsilon_zeta2 is None else f"{100 * p.epsilon_zeta2:.3f} %"
        rows.append(f"| {eps} | {100 * p.zeta1:.3f} % | {100 * p.zeta2:.3f} % | {'yes' if p.feasible else 'no'} |")
    return "\n".join(rows) + "\n"
