"""Figures of the multivariable tuning: the mode-1 / mode-2 Pareto front and the
damping of every mode in every design scenario."""

from __future__ import annotations

import numpy as np

from ribbonopt.report.figure import subplots

__all__ = ["pareto_figure", "multimode_damping_figure", "pareto_table"]


def pareto_figure(js: dict):
    """Worst-case ζ₁ against worst-case ζ₂ from a multimode ``tuning.json``: the solved
    front, the tuned design, and the open loop."""
    f = js["pareto"]
    fig, ax = subplots(figsize=(6, 4.5))
    z1 = np.array([p["worst_zeta1"] for p in f["points"]])
    z2 = np.array([p["worst_zeta2"] for p in f["points"]])
    ok = np.array([p["feasible"] for p in f["points"]])
    ax.plot(100 * z2[ok], 100 * z1[ok], "o-", color="tab:blue", label="front (each point a solved design)")
    if (~ok).any():
        ax.plot(100 * z2[~ok], 100 * z1[~ok], "x", color="tab:red", label="not admissible")
    modes = ", ".join(str(m) for m in js["loop"]["target_modes"])
    ax.plot([100 * f["design"]["worst_zeta2"]], [100 * f["design"]["worst_zeta1"]], "*", ms=12, color="tab:orange",
            label=f"tuned: the largest smallest ζ of modes {modes}")
    ol = js["worst_case"]["open_loop_per_mode"]
    ax.plot([100 * ol[1]], [100 * ol[0]], "s", color="0.5", label="open loop")
    ax.set_xlabel("worst-case ζ₂ (%)")
    ax.set_ylabel("worst-case ζ₁ (%)")
    ax.set_title(f"what mode 2's damping costs mode 1 ({len(js['scenarios'])} design scenarios)", fontsize=9)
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


def pareto_table(js: dict) -> str:
    """The front as a Markdown table (what the figure shows, in numbers)."""
    rows = ["| ε on worst ζ₂ | worst ζ₁ | worst ζ₂ | admissible |", "|---|---|---|---|"]
    pts = js["pareto"]["points"]
    for i, p in enumerate(pts):
        eps = p["epsilon_zeta2"]
        label = ("— (max ζ₁)" if i == 0 else "— (max ζ₂)") if eps is None else f"{100 * eps:.3f} %"
        rows.append(f"| {label} | {100 * p['worst_zeta1']:.3f} % | {100 * p['worst_zeta2']:.3f} % | "
                    f"{'yes' if p['feasible'] else 'no'} |")
    return "\n".join(rows) + "\n"


def main(argv=None) -> int:
    """``python -m ribbonopt.report.multimode_figures [TUNING.json] OUT.png``: the Pareto
    figure of a multimode tuning (default: the shipped set-up B problem's results)."""
    import json
    import sys
    from pathlib import Path

    from ribbonopt.io.atomic import save_figure

    args = list(sys.argv[1:] if argv is None else argv)
    src = Path(args[0]) if len(args) > 1 else Path("results/tub_setup_b_three_modes/tuning.json")
    out = Path(args[-1]) if args else Path("docs/img/pareto_setup_b.png")
    save_figure(out, pareto_figure(json.loads(src.read_text())))
    print(f"wrote {out} from {src}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
