"""The README's design-code table: ``python -m ribbonopt.report.code_comparison``.

Tunes the default problem once, then runs every load each design code defines (the
resonant walker, runner and crowd; not the free decay) uncontrolled and controlled, and
prints one Markdown row per case: the load, both peaks and the code's verdict.
"""

from __future__ import annotations

import dataclasses
import sys

__all__ = ["code_comparison_rows", "markdown_table"]

_LOAD_WORDS = {"walk": "walker", "run": "runner", "jump": "2 jumping", "crowd": "crowd"}


def _what(kind: str, load: dict) -> str:
    if kind == "crowd":
        cls = load.get("traffic_class") or load.get("footbridge_class") or load.get("bridge_class")
        return f"crowd, class {cls}, {load['persons']:.1f} persons, {load['load_amplitude_N_per_m2']:.2f} N/m²"
    n = load.get("persons", 1)
    who = _LOAD_WORDS[kind] if n == 1 else f"group of {n} {_LOAD_WORDS[kind]}s"
    return f"{who} at {load['pacing_hz']:.2f} Hz, {load['speed_m_per_s']:.2f} m/s"


def code_comparison_rows(problem_path: str = "problems/tub_setup_a.toml", duration_s: float = 40.0) -> list[dict]:
    """One row per (code, load kind): the load, peaks (m/s²) and verdicts."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.controller import TunedController, tuning_document
    from ribbonopt.control.tuner.tuning import tune
    from ribbonopt.problem.loader import load_problem
    from ribbonopt.simulate.case import Simulator
    from ribbonopt.codes import DESIGN_CODES
    from ribbonopt.simulate.loads import load_cases

    problem = load_problem(problem_path)
    res = tune(problem, equivalent_loop(problem).equivalent, compare_nominal=False, certify=False)
    choice = TunedController.from_json(tuning_document(problem, res), "code comparison").choice(problem)
    rows = []
    for code in DESIGN_CODES:
        p = dataclasses.replace(problem, simulation=dataclasses.replace(problem.simulation, design_code=code))
        sim = Simulator(p, choice, noise_rms_m_per_s2=0.0)
        for case in load_cases(p, duration_s=duration_s):
            if case.kind in ("free", "jump"):
                continue
            js = sim.simulate(case).to_json()
            u, c = js["runs"]["uncontrolled"], js["runs"]["controlled"]
            rows.append({"code": code, "kind": case.kind, "load": _what(case.kind, js["load"]),
                         "peak_uncontrolled_m_per_s2": u["peak_acceleration_m_per_s2"],
                         "peak_controlled_m_per_s2": c["peak_acceleration_m_per_s2"],
                         "verdict_uncontrolled": u["verdict"]["class"], "verdict_controlled": c["verdict"]["class"],
                         "limit_m_per_s2": c["verdict"]["limit_m_per_s2"], "passes_controlled": c["verdict"]["passes"]})
    return rows


def markdown_table(rows: list[dict]) -> str:
    out = ["| code | load | peak uncontrolled | peak controlled | verdict (limit) |", "|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| `{r['code']}` | {r['load']} | {r['peak_uncontrolled_m_per_s2']:.2f} m/s² | "
                   f"{r['peak_controlled_m_per_s2']:.2f} m/s² | {r['verdict_uncontrolled']} → "
                   f"{r['verdict_controlled']} ({r['limit_m_per_s2']:g} m/s²) |")
    return "\n".join(out)


if __name__ == "__main__":
    print(markdown_table(code_comparison_rows(sys.argv[1] if len(sys.argv) > 1 else "problems/tub_setup_a.toml")))
