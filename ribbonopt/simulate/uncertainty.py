"""The peaks over the declared uncertainty of the bridge: the box's vertices simulated.

The problem's ``[tuning]`` may declare the bridge's parameters as intervals (the
prestress and the bearing stiffness, absolute; the deck's mass, a factor), as a study's
design does from the identification. The tuner holds its damping floors over the box's
vertices (:func:`ribbonopt.control.plant.variants.plant_variants`); here the same
vertices are simulated, each a bridge with its own equilibrium, sag, modes and damping
matrix solved afresh (:meth:`ribbonopt.simulate.case.Simulator.at_variant`), with the
same load case as the code places it on that bridge (a resonant pacing follows its f1)
and the same controller. A case's peak is then a range over the model and the vertices,
and the verdict holds the worst of them to the goal.

What is not simulated, and why: the loop's extra delay and the actuator's gain factor,
the force loop's time constants and the sample jitter are properties of the loop, not of
the bridge; the simulation runs the muscles' own air and valve physics, which these
factors of the linear loop model do not map onto. The tuner certifies them on the
linear loop (docs/control.md); the verdict table says which were declared and not
simulated.

The range covers the model and the vertices; it is no bound over the box's interior (a
fixed pacing frequency that an interior bridge's f1 meets excites more than any vertex
does; the codes' default pacing follows each bridge's own f1).
"""

from __future__ import annotations

import dataclasses

from ribbonopt.control.plant.variants import PlantVariant, declared_ranges, plant_variants

__all__ = ["simulated_variants", "not_simulated", "box_text", "uncertainty_record", "SIMULATED_DIMENSIONS",
           "VertexRuns"]

#: The PlantVariant fields a simulation can put on the nonlinear bridge.
SIMULATED_DIMENSIONS = ("prestress_N", "bearing_stiffness_N_per_m", "mass_scale")

_WORDS = {"prestress_N": "prestress", "bearing_stiffness_N_per_m": "bearing stiffness", "mass_scale": "deck mass",
          "force_loop_time_scale": "force-loop time constants", "loop_delay_offset_s": "sample jitter"}


def _bridge_only(spec):
    return dataclasses.replace(spec, force_loop_time_scale=(1.0, 1.0), sample_jitter_s=0.0)


def simulated_variants(problem) -> list[PlantVariant]:
    """The vertices of the declared box of the bridge's parameters (2^d for d of
    :data:`SIMULATED_DIMENSIONS` declared; none when none is), as the tuner enumerates them."""
    return plant_variants(_bridge_only(problem.tuning), problem.bridge)


def not_simulated(problem) -> list[str]:
    """The declared uncertainty the simulation leaves to the tuner's linear certificates, in words."""
    spec = problem.tuning
    out = [_WORDS[k] for k in declared_ranges(spec, problem.bridge) if k not in SIMULATED_DIMENSIONS]
    if spec.extra_loop_delay_s != (0.0, 0.0):
        out.append("extra loop delay")
    if spec.actuator_gain_range != (1.0, 1.0):
        out.append("actuator gain")
    return out


def _interval(key: str, lo: float, hi: float) -> str:
    if key == "prestress_N":
        return f"prestress {lo / 1e3:.4g}–{hi / 1e3:.4g} kN"
    if key == "bearing_stiffness_N_per_m":
        return f"bearing stiffness {lo / 1e6:.4g}–{hi / 1e6:.4g} MN/m"
    return f"deck mass ×{lo:.4g}–{hi:.4g}"


def box_text(problem, *, counted: bool = True) -> str:
    """What the ranges cover, in words ('' when nothing of the bridge is declared);
    ``counted``: with how many bridges were simulated."""
    r = declared_ranges(_bridge_only(problem.tuning), problem.bridge)
    if not r:
        return ""
    text = ", ".join(_interval(k, *r[k]) for k in r)
    return f"{text} ({len(simulated_variants(problem))} vertices and the model)" if counted else text


def _peaks(runs: dict) -> dict:
    u, c = runs["uncontrolled"], runs["controlled"]
    return {"peak_uncontrolled_m_per_s2": float(u["peak_acceleration_m_per_s2"]),
            "peak_controlled_m_per_s2": float(c["peak_acceleration_m_per_s2"]),
            "within_model_range": bool(u.get("within_model_range", True) and c.get("within_model_range", True)),
            "controlled_actuator": {k: c[k] for k in ("muscle_force_min_N", "muscle_force_max_N", "pressure_max_bar",
                                                      "contraction_range_pct")}}


def uncertainty_record(problem, nominal_runs: dict, vertices: list[tuple[PlantVariant, dict, float]]) -> dict:
    """A case's ``uncertainty`` in ``simulation.json``: the model's and each vertex's peaks
    and controlled actuator extremes, their range, the worst vertex, and what was declared
    and not simulated. ``vertices``: (variant, its runs' metrics, its f1 in Hz)."""
    rows = [{"variant": v.to_json(), "label": v.label(), "f1_hz": float(f1), **_peaks(runs)} for v, runs, f1 in vertices]
    both = [_peaks(nominal_runs)] + rows
    rng = {run: [min(r[f"peak_{run}_m_per_s2"] for r in both), max(r[f"peak_{run}_m_per_s2"] for r in both)]
           for run in ("uncontrolled", "controlled")}
    acts = [r["controlled_actuator"] for r in both]
    worst = max(rows, key=lambda r: r["peak_controlled_m_per_s2"]) if rows else None
    return {"covers": box_text(problem), "vertices": rows,
            "peak_range_uncontrolled_m_per_s2": rng["uncontrolled"],
            "peak_range_controlled_m_per_s2": rng["controlled"],
            "worst_vertex": None if worst is None else worst["label"],
            # the muscles' extremes over the model and every vertex: the actuator verdict's envelope
            "controlled_actuator_envelope": {
                "muscle_force_min_N": min(a["muscle_force_min_N"] for a in acts),
                "muscle_force_max_N": max(a["muscle_force_max_N"] for a in acts),
                "pressure_max_bar": max(a["pressure_max_bar"] for a in acts),
                "contraction_range_pct": [min(a["contraction_range_pct"][0] for a in acts),
                                          max(a["contraction_range_pct"][1] for a in acts)]},
            "within_model_range": all(r["within_model_range"] for r in both),
            "not_simulated": not_simulated(problem)}


class VertexRuns:
    """The load cases of one simulator (the model's bridge) on every vertex of the
    declared box: each vertex's simulator built once, for every case (its loops compiled
    once, kept by the build cache)."""

    def __init__(self, sim, variants, *, skipped: str = ""):
        """``skipped``: the declared box in words when its vertices are deliberately not run
        (``simulate --nominal-only``), so the record says so instead of "none declared"."""
        self.sim, self.variants, self.skipped = sim, list(variants), skipped
        self._at: dict = {}

    def record(self, case, nominal_runs: dict, progress=None) -> dict | None:
        """The case's ``uncertainty`` (:func:`uncertainty_record`) with ``nominal_runs``, the
        model's metrics; a line per vertex to ``progress``; None when nothing is declared."""
        say = progress or (lambda s: None)
        pr, n = self.sim.problem, len(self.variants)
        if not self.variants:
            left = not_simulated(pr)
            if self.skipped:
                return {"covers": "", "vertices": [], "not_simulated": left, "skipped": self.skipped}
            return {"covers": "", "vertices": [], "not_simulated": left} if left else None
        rows = []
        for i, v in enumerate(self.variants):
            say(f"{case.label}: vertex {i + 1} of {n} of the declared uncertainty ({v.label()})")
            if v not in self._at:
                self._at[v] = self.sim.at_variant(v)
            res = self._at[v].simulate(case, progress=lambda s, i=i: say(f"{s} at vertex {i + 1} of {n}"))
            rows.append((v, {r.label: r.metrics for r in res.runs}, float(self._at[v].model.modes.frequencies_hz[0])))
        return uncertainty_record(pr, nominal_runs, rows)
