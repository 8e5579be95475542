"""Is the bridge comfortable, and did the actuator stay within its limits: the verdict.

One row per simulated load case of the problem's design code: the limit the goal sets,
the uncontrolled and controlled peaks, the code's class of each, whether the controlled
peak meets the goal, and whether the muscles stayed within their force, pressure and
stroke limits (a muscle pulls only: one that goes slack, 0 N, is beyond its force
range; a dip under the force loop's floor ``min_force_N`` in a transient is shown, not
failed). The study's report opens with it, ``study --json`` and ``simulate --json``
carry it, and both commands exit 1 when a case fails it (:func:`failures`).

The goal (``[study] comfort_goal``) is a class of the code or a peak limit in m/s²; by
default the code's own requirement (:func:`ribbonopt.codes.verdict`). A
class is a half-open band (HiVoSS CL2 is 0.5 ≤ a < 1.0 m/s²), so a class goal needs a
peak below its upper end; a limit in m/s² (the UK a_lim, EN 1990's 0.7 m/s², a number
given by the user) is met at equality.

When the problem declares the bridge's parameters as intervals, each case was also
simulated at the box's vertices (:mod:`ribbonopt.simulate.uncertainty`): the peaks are
then ranges over the model and the vertices, the goal is held to the worst of them (the
largest controlled peak) and the actuator to the muscles' extremes over all of them.

The free decay is no load of any code (a 10 mm initial deflection, the paper's test):
its comfort is not judged, its actuator is.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ribbonopt.codes import CodeOptions, design_code, verdict

__all__ = ["ComfortGoal", "comfort_goal", "ActuatorCheck", "InertialCheck", "actuator_check", "CaseVerdict", "Verdict",
           "study_verdict", "STROKE_RANGE_PCT"]

#: The muscle's usable stroke as contraction of its nominal length (%): the Festo DMSP
#: contracts by up to about 25 % and may be pre-stretched by up to about 5 %
#: (manufacturer figures; /work/shared/reference, docs/simulate.md).
STROKE_RANGE_PCT = (-5.0, 25.0)

#: Load kinds that are no code's load (their comfort is not judged).
_UNJUDGED = ("free",)


@dataclass(frozen=True)
class ComfortGoal:
    """A peak limit and how it was named."""

    limit_m_per_s2: float
    name: str  # "HiVoSS CL2", "Sétra mean", "UK NA a_lim", "1.2 m/s²", …
    inclusive: bool  # a peak equal to the limit meets it (a limit), or not (a class's upper end)
    source: str  # "design code" | "[study] comfort_goal"

    def met_by(self, peak_m_per_s2: float) -> bool:
        return peak_m_per_s2 <= self.limit_m_per_s2 if self.inclusive else peak_m_per_s2 < self.limit_m_per_s2


def comfort_goal(code: CodeOptions, goal: str | float | None = None) -> ComfortGoal:
    """The goal under ``code``: ``goal`` a class of the code, a limit in m/s², or None (the code's own)."""
    dc = design_code(code.design_code)
    if goal is None:
        v = verdict(code, 0.0)
        name = f"{dc.goal_source} {v['required']}".strip()
        return ComfortGoal(float(v["limit_m_per_s2"]), name, dc.limit_inclusive, "design code")
    if isinstance(goal, str):
        # a class the loader accepted for this code ([study] comfort_goal)
        return ComfortGoal(float(dict(dc.goal_classes)[goal]), f"{dc.goal_source} {goal}", False,
                           "[study] comfort_goal")
    return ComfortGoal(float(goal), f"{float(goal):g} m/s²", True, "[study] comfort_goal")


@dataclass(frozen=True)
class ActuatorCheck:
    """The muscles' extremes in one run against their limits."""

    force_max_N: float
    force_limit_N: float  # at the muscle's maximum pressure and operating contraction
    force_min_N: float
    min_force_N: float  # the force loop's reference floor; a transient dip under it is shown, not failed
    pressure_max_bar: float
    pressure_limit_bar: float
    contraction_range_pct: tuple[float, float]
    stroke_range_pct: tuple[float, float]

    @property
    def within_force(self) -> bool:
        return self.force_min_N > 0.0 and self.force_max_N <= self.force_limit_N

    @property
    def within_pressure(self) -> bool:
        return self.pressure_max_bar <= self.pressure_limit_bar

    @property
    def within_stroke(self) -> bool:
        lo, hi = self.contraction_range_pct
        return self.stroke_range_pct[0] <= lo and hi <= self.stroke_range_pct[1]

    @property
    def within(self) -> bool:
        return self.within_force and self.within_pressure and self.within_stroke

    def exceeded(self) -> list[str]:
        """What went beyond a limit, in words with the numbers."""
        out = []
        if self.force_max_N > self.force_limit_N:
            out.append(f"muscle force {self.force_max_N:.0f} N above its {self.force_limit_N:.0f} N maximum")
        if self.force_min_N <= 0.0:
            out.append("a muscle went slack (0 N; it pulls only)")
        if not self.within_pressure:
            out.append(f"pressure {self.pressure_max_bar:.2f} bar above its {self.pressure_limit_bar:g} bar maximum")
        if not self.within_stroke:
            lo, hi = self.contraction_range_pct
            out.append(f"contraction {lo:.1f}…{hi:.1f} % outside the stroke {self.stroke_range_pct[0]:g}…"
                       f"{self.stroke_range_pct[1]:g} %")
        return out

    def to_json(self) -> dict:
        return {**asdict(self), "within_force": self.within_force, "within_pressure": self.within_pressure,
                "within_stroke": self.within_stroke, "within_limits": self.within}


@dataclass(frozen=True)
class InertialCheck:
    """A proof-mass actuator's extremes in one run against its limits: the stroke (beyond it
    the mass is on its end stops) and the command (beyond the coil's force it is clipped)."""

    peak_stroke_m: float
    stroke_limit_m: float
    stroke_saturated_s: float
    peak_command_N: float
    force_limit_N: float
    force_saturated_s: float

    @property
    def within_stroke(self) -> bool:
        return self.peak_stroke_m <= self.stroke_limit_m

    @property
    def within_force(self) -> bool:
        return self.peak_command_N <= self.force_limit_N

    @property
    def within(self) -> bool:
        return self.within_stroke and self.within_force

    def exceeded(self) -> list[str]:
        out = []
        if not self.within_stroke:
            # two decimals and ms: a design held at its stroke touches the stops by a hair
            out.append(f"stroke {1e3 * self.peak_stroke_m:.2f} mm beyond its {1e3 * self.stroke_limit_m:.1f} mm "
                       f"(on the end stops for {self.stroke_saturated_s:.3f} s)")
        if not self.within_force:
            out.append(f"command {self.peak_command_N:.0f} N clipped at the coil's {self.force_limit_N:.0f} N "
                       f"for {self.force_saturated_s:.2f} s")
        return out

    def to_json(self) -> dict:
        return {**asdict(self), "within_force": self.within_force, "within_stroke": self.within_stroke,
                "within_limits": self.within}


def actuator_check(run: dict) -> ActuatorCheck | InertialCheck:
    """From one run's metrics (``simulation.json`` runs.controlled)."""
    if run.get("actuator_kind") == "inertial":
        return InertialCheck(*(float(run[k]) for k in ("peak_stroke_m", "stroke_limit_m", "stroke_saturated_s",
                                                       "peak_command_N", "force_limit_N", "force_saturated_s")))
    k = run.get("contraction_range_pct") or [math.nan, math.nan]
    return ActuatorCheck(float(run["muscle_force_max_N"]), float(run["muscle_force_limit_N"]),
                         float(run["muscle_force_min_N"]), float(run["min_force_N"]), float(run["pressure_max_bar"]),
                         float(run["pressure_limit_bar"]), (float(k[0]), float(k[1])), STROKE_RANGE_PCT)


@dataclass(frozen=True)
class CaseVerdict:
    case: str
    kind: str
    judged: bool  # a code's load (False: the free decay)
    limit_m_per_s2: float
    peak_uncontrolled_m_per_s2: float
    peak_controlled_m_per_s2: float
    class_uncontrolled: str  # the design code's class (of the worst peak, when ranged)
    class_controlled: str
    meets_goal: bool | None  # None: not judged
    meets_goal_uncontrolled: bool | None
    actuator: ActuatorCheck | InertialCheck
    within_model_range: bool
    #: (low, high) of each peak over the model and the declared uncertainty's vertices, when simulated
    peak_range_uncontrolled_m_per_s2: tuple[float, float] | None = None
    peak_range_controlled_m_per_s2: tuple[float, float] | None = None
    worst_vertex: str | None = None  # the vertex with the largest controlled peak

    @property
    def worst_peak_controlled_m_per_s2(self) -> float:
        """What the goal is held to: the largest controlled peak over the model and the vertices."""
        r = self.peak_range_controlled_m_per_s2
        return self.peak_controlled_m_per_s2 if r is None else max(self.peak_controlled_m_per_s2, r[1])

    @property
    def passes(self) -> bool:
        return self.meets_goal is not False and self.actuator.within

    def reasons(self, goal: ComfortGoal) -> list[str]:
        out = []
        if self.meets_goal is False:
            limit = f"{goal.limit_m_per_s2:g} m/s²"
            worst = self.worst_peak_controlled_m_per_s2
            at = (f" (model {self.peak_controlled_m_per_s2:.2f}; {self.worst_vertex})"
                  if worst > self.peak_controlled_m_per_s2 and self.worst_vertex else "")
            out.append(f"controlled peak {worst:.2f} m/s²{at} "
                       f"{'above' if goal.inclusive else 'not below'} {limit}"
                       + (f" ({goal.name})" if goal.name != limit else ""))
        return out + self.actuator.exceeded()

    def to_json(self) -> dict:
        js = {k: v for k, v in asdict(self).items() if k != "actuator"}
        return {**js, "actuator": self.actuator.to_json(), "passes": self.passes}


@dataclass(frozen=True)
class Verdict:
    """Every case of a study or a ``simulate`` run against one goal."""

    design_code: str
    goal: ComfortGoal
    cases: tuple[CaseVerdict, ...]
    #: what the peak ranges cover, in words; "" when no uncertainty of the bridge was simulated
    uncertainty: str = ""
    #: declared uncertainty not simulated (the loop's; the tuner certifies it on the linear loop)
    not_simulated: tuple[str, ...] = ()
    #: the bridge's declared box when its vertices were not run on request (simulate --nominal-only)
    skipped: str = ""

    @property
    def uncertainty_text(self) -> str:
        """What the ranges cover, or that nothing was declared: said, never left blank."""
        rest = (f"; declared and not simulated (the tuner's linear certificates cover them): "
                f"{', '.join(self.not_simulated)}" if self.not_simulated else "")
        if self.uncertainty:
            return self.uncertainty + rest
        if self.skipped:
            return f"the model only: {self.skipped} declared, its vertices not simulated (--nominal-only)" + rest
        return ("no declared uncertainty of the bridge" + rest) if self.not_simulated else "no declared uncertainty"

    @property
    def passes(self) -> bool:
        return all(c.passes for c in self.cases)

    def failures(self) -> dict[str, list[str]]:
        """Case → why it fails (empty when every case passes)."""
        return {c.case: c.reasons(self.goal) for c in self.cases if not c.passes}

    def message(self) -> str:
        """One line naming every failing case and why."""
        return "; ".join(f"{case}: {', '.join(why)}" for case, why in self.failures().items())

    def to_json(self) -> dict:
        return {"design_code": self.design_code, "goal": asdict(self.goal), "passes": self.passes,
                "failures": self.failures(), "uncertainty": self.uncertainty_text,
                "judged_on": "the worst of the model and every vertex of the declared uncertainty" if self.uncertainty
                else "the model", "cases": [c.to_json() for c in self.cases]}


def _kind(summary: dict) -> str:
    case = summary.get("case")
    if isinstance(case, dict):
        return str(case.get("kind"))
    return str((summary.get("load") or {}).get("kind") or str(case).split("_")[0])


def study_verdict(summaries: list[dict], code: CodeOptions, goal: str | float | None = None) -> Verdict:
    """The verdict of simulated cases (what ``write_simulations`` returns, or
    ``simulation/summary.json``'s cases) under ``code`` and ``goal``."""
    g = comfort_goal(code, goal)
    rows = []
    covers, left, skipped = "", (), ""
    for s in summaries:
        u, c = s["runs"]["uncontrolled"], s["runs"]["controlled"]
        unc = s.get("uncertainty") or {}
        covers, left = covers or str(unc.get("covers") or ""), left or tuple(unc.get("not_simulated") or ())
        skipped = skipped or str(unc.get("skipped") or "")
        kind = _kind(s)
        judged = kind not in _UNJUDGED
        pu, pc = float(u["peak_acceleration_m_per_s2"]), float(c["peak_acceleration_m_per_s2"])
        ru, rc = _range(unc, "uncontrolled"), _range(unc, "controlled")
        # the goal and the classes on the worst of the model and the vertices
        wu, wc = max(pu, ru[1]) if ru else pu, max(pc, rc[1]) if rc else pc
        label = s["case"]["name"] or kind if isinstance(s["case"], dict) else str(s["case"])
        rows.append(CaseVerdict(
            label, kind, judged, g.limit_m_per_s2, pu, pc, verdict(code, wu)["class"], verdict(code, wc)["class"],
            g.met_by(wc) if judged else None, g.met_by(wu) if judged else None,
            actuator_check({**c, **(unc.get("controlled_actuator_envelope") or {})}),
            bool(u.get("within_model_range", True) and c.get("within_model_range", True)
                 and unc.get("within_model_range", True)),
            ru, rc, unc.get("worst_vertex")))
    return Verdict(code.design_code, g, tuple(rows), covers, left, skipped)


def _range(unc: dict, run: str):
    r = unc.get(f"peak_range_{run}_m_per_s2")
    return None if r is None else (float(r[0]), float(r[1]))
