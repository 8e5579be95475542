"""The comfort verdict on the console, and the exit status it sets (``study``, ``simulate``)."""

from __future__ import annotations

import sys

__all__ = ["print_verdict", "verdict_status"]


def print_verdict(con, v) -> None:
    """One row per load case: limit, peaks, the code's classes, the goal and the actuator."""
    from rich.table import Table

    from ribbonopt.codes import code_title
    from ribbonopt.report.verdict_section import peak_range_text

    g = v.goal
    t = Table(title=f"verdict: {code_title(v.design_code)}; goal {g.name}, "
                    f"{'≤' if g.inclusive else '<'} {g.limit_m_per_s2:g} m/s²")
    for c in ("case", "limit", "peak uncontrolled", "peak controlled", "range over the uncertainty", "class",
              "comfort goal", "actuator", "verdict"):
        t.add_column(c, justify="left" if c in ("case", "actuator") else "right")
    for c in v.cases:
        t.add_row(c.case, f"{c.limit_m_per_s2:g} m/s²", f"{c.peak_uncontrolled_m_per_s2:.3f} m/s²",
                  f"{c.peak_controlled_m_per_s2:.3f} m/s²", peak_range_text(c, "not simulated" if v.skipped else "none declared"),
                  f"{c.class_uncontrolled} → {c.class_controlled}",
                  "not judged" if c.meets_goal is None else ("meets" if c.meets_goal else "fails"),
                  "within its limits" if c.actuator.within else "; ".join(c.actuator.exceeded()),
                  "[green]pass[/green]" if c.passes else "[red]FAIL[/red]")
    con.print(t)
    con.print(f"uncertainty: {v.uncertainty_text}" + ("; judged on the worst of the model and every vertex"
                                                     if v.uncertainty else ""))


def verdict_status(v) -> int:
    """1 (after saying which cases fail and why, on stderr) when a case fails, else 0."""
    if v is None or v.passes:
        return 0
    from ribbonopt.io.names import printable

    print(f"ribbonopt: design goal not met (everything is written): {printable(v.message(), 2000)}", file=sys.stderr)
    return 1
