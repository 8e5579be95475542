"""What robustness to loop delay costs: ``python -m ribbonopt.report.robustness_tradeoff``.

Tunes the default problem with a declared loop-delay uncertainty of ±0, 10, 20 and 40 ms
(``[tuning] extra_loop_delay_ms``) alone, whatever else the file declares (the shipped
set-up A declares a gain range and the bridge's intervals too: left out here, so that
each row is the price of the delay), and prints one Markdown row per box: the design, its
worst-case ζ₁ over scenarios × box and its ζ₁ on the empty deck at the nominal loop, or
why no useful design exists. With a path to a PNG, also draws it.

``python -m ribbonopt.report.robustness_tradeoff --structures [MS]`` tunes the default
problem with ±MS ms (default 20) declared, once per filter structure of
:data:`~ribbonopt.control.loop.filters.AUTO_STRUCTURES`, and prints one row per structure;
``--structures-box`` does so for −5 … +20 ms and gain ×0.7 … 1.3, with the certificates
and the margins. ``--shipped-search`` tunes the shipped set-up A with all its declared
uncertainty and ``structure = "auto"`` as ``ribbonopt tune`` searches (ranking, finalists
in full, certificates) and prints the table, the chosen design, what binds and each
mode's margins against 20 ms and ×1.3.
"""

from __future__ import annotations

import dataclasses
import sys

__all__ = ["tradeoff_rows", "markdown_table", "tradeoff_figure", "DELAYS_MS", "DELAY_ALONE", "structure_rows",
           "structure_table", "shipped_search", "margins_lines"]

DELAYS_MS = (0.0, 10.0, 20.0, 40.0)
#: Every other declared uncertainty of ``[tuning]`` at "not declared".
DELAY_ALONE = dict(actuator_gain_range=(1.0, 1.0), prestress_range_N=None, bearing_stiffness_range_N_per_m=None,
                   mass_scale_range=(1.0, 1.0), force_loop_time_scale=(1.0, 1.0), sample_jitter_s=0.0)


def tradeoff_rows(problem_path: str = "problems/tub_setup_a.toml", delays_ms=DELAYS_MS) -> list[dict]:
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.tuner.tuning import tune
    from ribbonopt.errors import DesignGoalError
    from ribbonopt.problem.loader import load_problem

    problem = load_problem(problem_path)
    loop = equivalent_loop(problem).equivalent
    rows = []
    for d in delays_ms:
        p = dataclasses.replace(problem, tuning=dataclasses.replace(problem.tuning, **DELAY_ALONE,
                                                                    extra_loop_delay_s=(-d / 1e3, d / 1e3)))
        try:
            r = tune(p, loop, compare_nominal=False, certify=False)
        except DesignGoalError as exc:
            rows.append({"delay_ms": d, "feasible": False, "reason": str(exc)})
            continue
        rows.append({"delay_ms": d, "feasible": True, "gain_Ns_per_m": r.params.gains_Ns_per_m[0],
                     "delay_s": r.params.delay_s, "lowpass_hz": r.params.lowpass_hz,
                     "worst_case_zeta1": r.worst_case_zeta1, "nominal_zeta1": r.nominal_zeta1,
                     "worst_scenario": r.worst_scenario.name, "rows": len(r.scenario_names)})
    return rows


def markdown_table(rows: list[dict]) -> str:
    out = ["| declared loop delay | gain | delay | low-pass | worst-case ζ₁ | empty deck ζ₁ (nominal loop) | binding row |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        if not r["feasible"]:
            out.append(f"| ±{r['delay_ms']:g} ms | – | – | – | no useful design | – | {r['reason']} |")
            continue
        out.append(f"| ±{r['delay_ms']:g} ms | {r['gain_Ns_per_m']:.0f} N s/m | {1e3 * r['delay_s']:.1f} ms | "
                   f"{r['lowpass_hz']:.2f} Hz | {100 * r['worst_case_zeta1']:.2f} % | {100 * r['nominal_zeta1']:.2f} % | "
                   f"{r['worst_scenario']} |")
    return "\n".join(out)


def structure_rows(problem_path: str = "problems/tub_setup_a.toml", delay_ms=(-20.0, 20.0), gain_range=(1.0, 1.0),
                   structures=None, certify: bool = False) -> list[dict]:
    """Per filter structure, the design for the declared loop delay ``delay_ms`` (less,
    more) and ``gain_range``, the problem's other declared uncertainty left out; without the certificates the worst case is over the design
    set (as in the table above) and the margins are not computed."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.loop.filters import AUTO_STRUCTURES
    from ribbonopt.control.tuner.structures import search_structures
    from ribbonopt.control.tuner.tuning import tune
    from ribbonopt.problem.loader import load_problem

    problem = load_problem(problem_path)
    loop = equivalent_loop(problem).equivalent
    # the loop's box alone, as the table above: the file's bridge intervals left out
    p = dataclasses.replace(problem, tuning=dataclasses.replace(
        problem.tuning, **{**DELAY_ALONE, "extra_loop_delay_s": tuple(d / 1e3 for d in delay_ms),
                           "actuator_gain_range": tuple(gain_range)}))
    _, rows = search_structures(p, tuple(structures or AUTO_STRUCTURES),
                                lambda pr, say: tune(pr, loop, compare_nominal=False, certify=certify))
    return list(rows)


def shipped_search(problem_path: str = "problems/tub_setup_a.toml"):
    """The shipped file with all its declared uncertainty and ``structure = "auto"``, as
    ``ribbonopt tune`` searches it (ranking, finalists in full, certificates): its result."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.tuner.tuning import tune
    from ribbonopt.problem.loader import load_problem

    problem = load_problem(problem_path)
    p = dataclasses.replace(problem, tuning=dataclasses.replace(problem.tuning, structure=("auto",)))
    return tune(p, equivalent_loop(p).equivalent, compare_nominal=False)


def margins_lines(res, delay_goal_ms: float = 20.0, gain_goal: float = 1.3) -> list[str]:
    """Per mode, its extra-delay and gain margin (least over the nominal design scenarios)
    against ``delay_goal_ms`` and ``gain_goal``, as Markdown list items."""
    import numpy as np

    m = res.margins
    out = []
    for j in range(m.floors.size):
        d = m.extra_delay_to_floor_s[:, j]
        g = m.gain_up_to_floor[:, j]
        dm, gm = float(np.min(d)), float(np.min(g))
        dt = "beyond the scan" if not np.isfinite(dm) else f"{1e3 * dm:.1f} ms"
        gt = "beyond the scan" if not np.isfinite(gm) else f"×{gm:.2f}"
        ok = (not np.isfinite(dm) or dm >= delay_goal_ms / 1e3) and (not np.isfinite(gm) or gm >= gain_goal)
        out.append(f"* mode {j + 1}: extra delay {dt}, gain {gt} ({'meets' if ok else 'misses'} "
                   f"{delay_goal_ms:g} ms / ×{gain_goal:g})")
    return out


def structure_table(rows: list[dict]) -> str:
    """Markdown, one row per structure; with the margins when they were computed."""
    margins = any(r.get("extra_delay_margin_ms") is not None for r in rows)
    head = ["structure", "gain", "delay", "low-pass", "further filter values", "worst-case ζ₁", "empty deck ζ₁"]
    head += ["delay margin + / −", "gain margin"] if margins else []
    head += ["C: operations / bytes", "binding row"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    ms = lambda v: "–" if v is None else f"{v:.1f}"  # noqa: E731
    for r in rows:
        c = r.get("c_cost")
        if not r["feasible"]:
            out.append(f"| {r['structure']} | " + " | ".join(["–"] * 4) + " | no useful design | – | "
                       + ("– | – | " if margins else "") + f"– | {r['reason'].removeprefix('no useful design: ')} |")
            continue
        vals = ", ".join(f"{v:.3g}" for v in r["filter_values"]) or "–"
        if r.get("worst_case_zeta1") is None:  # the search ranked it and did not tune it in full
            row = [r["structure"], f"{r['gain_Ns_per_m']:.0f} N s/m", f"{1e3 * r['delay_s']:.1f} ms",
                   f"{r['lowpass_hz']:.2f} Hz", vals, f"not a finalist (ranked {100 * r['ranking_worst_case_zeta1']:.2f} %)",
                   "–"] + (["–", "–"] if margins else []) + [f"{c['operations']} / {c['bytes']} B", "–"]
            out.append("| " + " | ".join(row) + " |")
            continue
        row = [r["structure"] + (" (chosen)" if r.get("chosen") else ""), f"{r['gain_Ns_per_m']:.0f} N s/m", f"{1e3 * r['delay_s']:.1f} ms", f"{r['lowpass_hz']:.2f} Hz",
               vals, f"{100 * r['worst_case_zeta1']:.2f} %", f"{100 * r['nominal_zeta1']:.2f} %"]
        if margins:
            g = r.get("gain_up_margin")
            row += [f"{ms(r.get('extra_delay_margin_ms'))} / {ms(r.get('less_delay_margin_ms'))} ms",
                    "–" if g is None else f"×{g:.2f}"]
        row += [f"{c['operations']} / {c['bytes']} B", r["worst_scenario"]]
        out.append("| " + " | ".join(row) + " |")
    return "\n".join(out)


def tradeoff_figure(rows: list[dict]):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 3.5))
    ax = fig.add_subplot()
    ok = [r for r in rows if r["feasible"]]
    ax.plot([r["delay_ms"] for r in ok], [100 * r["worst_case_zeta1"] for r in ok], "o-", label="worst case over scenarios × box")
    ax.plot([r["delay_ms"] for r in ok], [100 * r["nominal_zeta1"] for r in ok], "s--", label="empty deck, nominal loop")
    ax.set_xlabel("declared loop-delay uncertainty ± (ms)")
    ax.set_ylabel("mode-1 damping ζ₁ (%)")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


if __name__ == "__main__":
    if "--structures" in sys.argv:
        rest = [a for a in sys.argv[sys.argv.index("--structures") + 1:] if not a.startswith("-")]
        d = float(rest[0]) if rest else 20.0
        print(structure_table(structure_rows(delay_ms=(-d, d))))
        sys.exit(0)
    if "--shipped-search" in sys.argv:  # the shipped set-up A, all its declared uncertainty, the search
        res = shipped_search()
        print(structure_table(list(res.structure_search)))
        print(f"\nchosen: {res.params.structure}, worst-case ζ₁ {100 * res.worst_case_zeta1:.2f} %, held-out worst "
              f"{100 * res.heldout.zeta[:, 0].min():.2f} %, checks {'hold' if res.heldout_ok else 'VIOLATED'}")
        print("binding: " + "; ".join(res.binding()))
        print("\n".join(margins_lines(res)))
        sys.exit(0)
    if "--structures-box" in sys.argv:  # set-up A's realistic box, with the certificates
        print(structure_table(structure_rows(delay_ms=(-5.0, 20.0), gain_range=(0.7, 1.3), certify=True)))
        sys.exit(0)
    rows = tradeoff_rows(sys.argv[1] if len(sys.argv) > 1 and sys.argv[1].endswith(".toml") else "problems/tub_setup_a.toml")
    print(markdown_table(rows))
    png = [a for a in sys.argv[1:] if a.endswith(".png")]
    if png:
        from ribbonopt.io.atomic import save_figure

        save_figure(png[0], tradeoff_figure(rows))
