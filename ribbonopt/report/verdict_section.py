"""The report's first section: is the bridge comfortable, per load case of the design code."""

from __future__ import annotations

from ribbonopt.codes import code_title
from ribbonopt.report.html import esc, table
from ribbonopt.simulate.verdict import CaseVerdict, Verdict

__all__ = ["verdict_section", "VERDICT_HEADING"]

VERDICT_HEADING = "Verdict: is the bridge comfortable?"


def _peak(value: float, rng) -> str:
    return f"{value:.2f}" if rng is None else f"{value:.2f} ({rng[0]:.2f}–{rng[1]:.2f})"


def _comfort(c: CaseVerdict) -> str:
    if c.meets_goal is None:
        return "not judged (no code load)"
    before = "meets" if c.meets_goal_uncontrolled else "fails"
    return f"{before} → {'MEETS' if c.meets_goal else 'FAILS'}"


def _actuator(c: CaseVerdict) -> list[str]:
    a = c.actuator
    lo, hi = a.contraction_range_pct
    mark = lambda ok: "" if ok else " ✗"  # noqa: E731 - a table cell's flag
    return [f"{a.force_min_N:.0f}–{a.force_max_N:.0f} of {a.force_limit_N:.0f}{mark(a.within_force)}",
            f"{a.pressure_max_bar:.2f} of {a.pressure_limit_bar:g}{mark(a.within_pressure)}",
            f"{lo:.1f}–{hi:.1f} of {a.stroke_range_pct[0]:g}–{a.stroke_range_pct[1]:g}{mark(a.within_stroke)}",
            "within" if a.within else "EXCEEDED"]


def verdict_section(v: Verdict, *, uncertainty: str = "") -> tuple[str, str]:
    """(heading, HTML) of the verdict table; ``uncertainty`` says what the peak ranges cover."""
    g = v.goal
    head = (f"<p>Design code <code>{esc(v.design_code)}</code>: {esc(code_title(v.design_code))}. "
            f"Goal: a controlled peak midspan acceleration {'at or below' if g.inclusive else 'below'} "
            f"{g.limit_m_per_s2:g} m/s² ({esc(g.name)}, {'the design code’s own requirement' if g.source == 'design code' else 'set by [study] comfort_goal'}) "
            "in every load case the code defines, with the muscles within their force, pressure and stroke "
            "limits.</p>")
    fails = v.failures()
    if fails:
        verdict = (f"<p class='warn'><b>Not met</b> in {len(fails)} of {len(v.cases)} cases: "
                   + esc("; ".join(f"{k}: {', '.join(w)}" for k, w in fails.items())) + ".</p>")
    else:
        verdict = (f"<p class='ok'><b>Met</b> in all {len(v.cases)} cases, the actuator within its limits.</p>")
    rows = [[c.case, f"{c.limit_m_per_s2:g}" if c.judged else "–", _peak(c.peak_uncontrolled_m_per_s2, c.peak_range_uncontrolled_m_per_s2),
             _peak(c.peak_controlled_m_per_s2, c.peak_range_controlled_m_per_s2),
             f"{c.class_uncontrolled} → {c.class_controlled}", _comfort(c), *_actuator(c),
             "pass" if c.passes else "FAIL"] for c in v.cases]
    ranged = any(c.peak_range_controlled_m_per_s2 for c in v.cases)
    note = ("<p>Peaks in m/s² at midspan" + (f"; in brackets their range over {esc(uncertainty)}" if ranged else
                                               "; the nominal model only (no declared uncertainty was simulated)")
            + ". Muscle force in N (lowest–highest of the limit at full pressure), pressure in bar gauge, "
              "contraction in % of the nominal length (the stroke the muscle allows); ✗ marks a limit exceeded. "
              "The free decay is the paper's 10 mm test, not a code load: only its actuator is judged.</p>")
    return VERDICT_HEADING, head + verdict + table(
        ["load case", "limit (m/s²)", "peak uncontrolled", "peak controlled", "class", "comfort goal",
         "muscle force (N)", "pressure (bar)", "contraction (%)", "actuator", "verdict"], rows) + note
