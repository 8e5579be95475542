"""The report's first section: is the bridge comfortable, per load case of the design code."""

from __future__ import annotations

from ribbonopt.codes import code_title
from ribbonopt.report.html import esc, table
from ribbonopt.simulate.verdict import CaseVerdict, InertialCheck, Verdict

__all__ = ["verdict_section", "VERDICT_HEADING", "peak_range_text"]

VERDICT_HEADING = "Verdict: is the bridge comfortable?"


def peak_range_text(c: CaseVerdict, none: str = "no declared uncertainty") -> str:
    """'4.10–5.02 → 1.21–1.60' (uncontrolled → controlled, m/s²), or ``none``."""
    ru, rc = c.peak_range_uncontrolled_m_per_s2, c.peak_range_controlled_m_per_s2
    if ru is None or rc is None:
        return none
    return f"{ru[0]:.2f}–{ru[1]:.2f} → {rc[0]:.2f}–{rc[1]:.2f}"


def _comfort(c: CaseVerdict) -> str:
    if c.meets_goal is None:
        return "not judged (no code load)"
    before = "meets" if c.meets_goal_uncontrolled else "fails"
    return f"{before} → {'MEETS' if c.meets_goal else 'FAILS'}"


def _mark(ok: bool) -> str:  # a table cell's flag
    return "" if ok else " ✗"


def _inertial(c: CaseVerdict) -> list[str]:
    a = c.actuator
    return [f"{1e3 * a.peak_stroke_m:.1f} of {1e3 * a.stroke_limit_m:.0f}{_mark(a.within_stroke)}",
            f"{a.peak_command_N:.0f} of {a.force_limit_N:.0f}{_mark(a.within_force)}",
            f"{a.stroke_saturated_s:.2f} / {a.force_saturated_s:.2f}", "within" if a.within else "EXCEEDED"]


def _actuator(c: CaseVerdict) -> list[str]:
    if isinstance(c.actuator, InertialCheck):
        return _inertial(c)
    a = c.actuator
    lo, hi = a.contraction_range_pct
    mark = _mark
    return [f"{a.force_min_N:.0f}–{a.force_max_N:.0f} of {a.force_limit_N:.0f}{mark(a.within_force)}",
            f"{a.pressure_max_bar:.2f} of {a.pressure_limit_bar:g}{mark(a.within_pressure)}",
            f"{lo:.1f}–{hi:.1f} of {a.stroke_range_pct[0]:g}–{a.stroke_range_pct[1]:g}{mark(a.within_stroke)}",
            "within" if a.within else "EXCEEDED"]


def verdict_section(v: Verdict) -> tuple[str, str]:
    """(heading, HTML) of the verdict table."""
    g = v.goal
    head = (f"<p>Design code <code>{esc(v.design_code)}</code>: {esc(code_title(v.design_code))}. "
            f"Goal: a controlled peak midspan acceleration {'at or below' if g.inclusive else 'below'} "
            f"{g.limit_m_per_s2:g} m/s² ({esc(g.name)}, {'the design code’s own requirement' if g.source == 'design code' else 'set by [study] comfort_goal'}) "
            "in every load case the code defines, with the "
            + ("actuators within their stroke and force" if any(isinstance(c.actuator, InertialCheck) for c in v.cases)
               else "muscles within their force, pressure and stroke") + " limits.</p>")
    none = "not simulated (--nominal-only)" if v.skipped else "no declared uncertainty"
    fails = v.failures()
    if fails:
        verdict = (f"<p class='warn'><b>Not met</b> in {len(fails)} of {len(v.cases)} cases: "
                   + esc("; ".join(f"{k}: {', '.join(w)}" for k, w in fails.items())) + ".</p>")
    else:
        verdict = (f"<p class='ok'><b>Met</b> in all {len(v.cases)} cases, the actuator within its limits.</p>")
    rows = [[c.case, f"{c.limit_m_per_s2:g}" if c.judged else "–", f"{c.peak_uncontrolled_m_per_s2:.2f}",
             f"{c.peak_controlled_m_per_s2:.2f}", peak_range_text(c, none),
             f"{c.class_uncontrolled} → {c.class_controlled}", _comfort(c), *_actuator(c),
             "pass" if c.passes else "FAIL"] for c in v.cases]
    ranged = any(c.peak_range_controlled_m_per_s2 for c in v.cases)
    inertial = any(isinstance(c.actuator, InertialCheck) for c in v.cases)
    what = ("Stroke in mm (the proof mass's peak travel of its limit), command in N (the controller's peak of the "
            "coil's limit), and the time in s on the end stops / with the command clipped" if inertial else
            "Muscle force in N (lowest–highest of the limit at full pressure), pressure in bar gauge, "
            "contraction in % of the nominal length (the stroke the muscle allows)")
    free = ("The free decay is a 10 mm initial deflection of the mode, not a code load" if inertial else
            "The free decay is the paper's 10 mm test, not a code load")
    note = ("<p>Peaks in m/s² at midspan, of the model as fitted; "
            + (f"their range (uncontrolled → controlled) over the model and each vertex of the declared uncertainty, "
               f"{esc(v.uncertainty_text)}. The comfort goal, the classes and the actuator are judged on the worst "
               "of them" if ranged else f"{esc(v.uncertainty_text)}: the model only")
            + f". {what}; ✗ marks a limit exceeded. {free}: only its actuator is judged.</p>")
    return VERDICT_HEADING, head + verdict + table(
        ["load case", "limit (m/s²)", "peak uncontrolled", "peak controlled", "peak range over the uncertainty",
         "class", "comfort goal",
         *(("stroke (mm)", "command (N)", "at a limit (s)") if inertial else
           ("muscle force (N)", "pressure (bar)", "contraction (%)")), "actuator", "verdict"], rows) + note
