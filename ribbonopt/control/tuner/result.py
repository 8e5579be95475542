"""The tuning stage's result and its one serialiser (``tuning.json``, read back by
:mod:`ribbonopt.control.controller`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.plant.bank import ScenarioPlants
from ribbonopt.control.checks.certify import SectorCertificate, Verification
from ribbonopt.control.loop.directions import LoopDirections
from ribbonopt.control.checks.margins import Margins
from ribbonopt.control.loop.structure import ControllerParams, structure_json
from ribbonopt.problem.schema import PedestrianScenario

__all__ = ["TuningResult"]


#: Another mode within this much damping of its design floor is on it (binds the design).
ON_FLOOR = 1e-5


@dataclass(frozen=True)
class TuningResult:
    """What the single-loop tuner returns: the design, its worst cases, its checks and everything
    ``tuning.json`` records (:meth:`to_json`)."""

    params: ControllerParams
    worst_case_zeta1: float
    nominal_zeta1: float
    open_loop_zeta1: float
    min_other_zeta: float
    worst_scenario: PedestrianScenario
    scenario_names: tuple[str, ...]
    zeta: np.ndarray  # (S, modes) final design, by continuation
    open_loop_zeta: np.ndarray
    mode_types: tuple[str, ...]
    floors: np.ndarray
    force_amplitude_N: float
    force_available_N: float
    heldout: Verification | None
    design_check: Verification | None
    heldout_ok: bool
    certificate: SectorCertificate | None
    nominal_design: ControllerParams | None
    nominal_score: dict | None
    loop: LoopModel
    stats: dict = field(default_factory=dict)
    plants: ScenarioPlants | None = field(default=None, repr=False, compare=False)
    directions: LoopDirections | None = None
    #: the floors the optimiser designed to: ``floors`` plus FLOOR_BACKOFF (capped at the
    #: open-loop damping), so unseen scenarios do not cross the real ones
    design_floors: np.ndarray | None = None
    #: what was maximised (control/tuner/objectives.py), its worst value over the design set,
    #: and the reference frequency it is measured against
    objective: str = "worst_zeta1"
    worst_case_objective: float | None = None
    objective_reference_rad_s: float | None = None
    #: the declared scenario space searched, and the evidence for the reported worst case
    #: (the closing scan and the held-out check: how far below it they found ζ₁)
    scenario_space: dict = field(default_factory=dict)
    evidence: dict = field(default_factory=dict)
    #: delay and gain margins of the final design per scenario and mode (with the certificates)
    margins: Margins | None = field(default=None, repr=False, compare=False)
    #: the declared uncertainty box, its corners and the LAPACK check over all of them
    uncertainty: dict = field(default_factory=dict)
    #: classical margins of the sampled loop (Bode, Nyquist) on the empty deck and the worst scenario
    loop_margins: dict = field(default_factory=dict, repr=False, compare=False)
    #: the time-varying delay the loop bears (control/checks/jitter.py), the least over the nominal rows
    jitter: dict = field(default_factory=dict)
    #: with several ``[tuning] structure`` candidates: one row per structure tuned (structures.py)
    structure_search: tuple = ()
    #: the margin goal and its checks (control/checks/margin_goal.py); empty without a goal
    margin_goal: dict = field(default_factory=dict)
    #: inertial actuators: the proof mass's stroke at the design response (the largest over the
    #: design set, control/tuner/stroke.py) and the limit held there (the stroke limiter's
    #: start with the limiter on, the full stroke with it off), the actuator's full stroke
    #: and why the limit is what it is; None for muscle pairs
    stroke_at_design_response_m: float | None = None
    stroke_limit_m: float | None = None
    stroke_full_m: float | None = None
    stroke_limit_reason: str | None = None

    @property
    def stroke_ratio(self) -> float | None:
        """The stroke at the design response over its limit (None for muscle pairs)."""
        if self.stroke_at_design_response_m is None:
            return None
        return self.stroke_at_design_response_m / self.stroke_limit_m

    @property
    def worst_row(self) -> int | None:
        """The design-set row with the least ζ₁ (None without the plants); a margin goal's
        rows hold floors only, never the worst case of ζ₁."""
        if self.plants is None:
            return None
        return int(np.argmin(np.where(self.plants.bank.objective_rows, self.zeta[:, 0], np.inf)))

    def _corner_fields(self, row: int | None) -> dict:
        """A row at an uncertainty corner or on another plant says which (the nominal rows
        say nothing)."""
        if row is None or self.plants is None:
            return {}
        out = self.plants.variant_of[row].to_json()
        k, g = self.plants.corner_of[row]
        if (k, g) != (0, 1):
            out.update({"extra_delay_samples": int(k), "gain_factor": float(g)})
        return out

    def to_json(self) -> dict:
        """The result as ``tuning.json`` holds it, less the problem's name and hash and the loop's
        pair and sensor (:func:`~ribbonopt.control.controller.tuning_document` adds them)."""
        p = self.params
        w = self.worst_scenario
        js = {
            "gain_Ns_per_m": p.gains_Ns_per_m[0],
            "sign": p.signs[0],
            "delay_s": p.delay_s,
            "variant": p.variant,
            "filter": {"variant": p.variant, "highpass_hz": p.highpass_hz, "lowpass_hz": p.lowpass_hz,
                       "reference_hz": p.reference_hz, "discretisation": "tustin", **structure_json(p)},
            "sample_time_s": p.sample_time_s,
            "worst_case_zeta1": self.worst_case_zeta1,
            "nominal_zeta1": self.nominal_zeta1,
            "open_loop_zeta1": self.open_loop_zeta1,
            "min_other_zeta": self.min_other_zeta,
            "worst_scenario": {"name": w.name, "masses_kg": list(w.masses_kg), "positions_m": list(w.positions_m),
                               **self._corner_fields(self.worst_row)},
            "certified_sector": None if self.certificate is None else self.certificate.certified_sector,
            "certificate": None if self.certificate is None else self.certificate.to_json(),
            "force_amplitude_at_design_response_N": self.force_amplitude_N,
            "force_available_N": self.force_available_N,
            "mode_types": list(self.mode_types),
            "mode_floors": self.floors.tolist(),
            "mode_design_floors": None if self.design_floors is None else self.design_floors.tolist(),
            "scenarios": list(self.scenario_names),
            # every design scenario in full, so export can rebuild each one and re-verify it
            "design_scenarios": None if self.plants is None else [
                {"name": sc.name, "masses_kg": list(sc.masses_kg), "positions_m": list(sc.positions_m),
                 **self._corner_fields(i)} for i, sc in enumerate(self.plants.scenarios)],
            "zeta_per_scenario": self.zeta.tolist(),
            "open_loop_zeta_per_scenario": self.open_loop_zeta.tolist(),
            "heldout": None if self.heldout is None else {
                "count": int(self.heldout.zeta.shape[0]),
                "worst_zeta1": float(self.heldout.zeta[:, 0].min()),
                "min_margin_other_modes": float((self.heldout.zeta[:, 1:] - self.floors[None, 1:]).min()),
                "max_spectral_radius": float(self.heldout.spectral_radius.max()),
                "max_tracking_mismatch": self.heldout.max_mismatch,
                "all_constraints_hold": self.heldout_ok},
            "nominal_tuned": None if self.nominal_design is None else {
                "gain_Ns_per_m": self.nominal_design.gains_Ns_per_m[0], "delay_s": self.nominal_design.delay_s,
                "lowpass_hz": self.nominal_design.lowpass_hz, "variant": self.nominal_design.variant,
                **(self.nominal_score or {})},
            "force_loop_model": {"a_s": self.loop.a_s, "b_s": self.loop.b_s, "c_s2": self.loop.c_s2,
                                 "delay_s": self.loop.delay_s},
            "solver": self.stats,
            "loop": None if self.directions is None else self.directions.to_json(),
            "objective": {"kind": self.objective, "worst_value": self.worst_case_objective,
                          "reference_rad_s": self.objective_reference_rad_s},
            "scenario_space": self.scenario_space,
            "worst_case_evidence": self.evidence or None,
            "margins": None if self.margins is None else self.margins.to_json(),
            "uncertainty": self.uncertainty or None,
            "loop_margins": {k: v.to_json() for k, v in self.loop_margins.items()} or None,
            "jitter_margin": self.jitter or None,
            "margin_goal": self.margin_goal or None,
        }
        if self.stroke_limit_m is not None:  # inertial actuators only: the muscles' files are unchanged
            js.update(force_ratio=self.force_amplitude_N / self.force_available_N,
                      stroke_at_design_response_m=self.stroke_at_design_response_m, stroke_limit_m=self.stroke_limit_m,
                      stroke_ratio=self.stroke_ratio, stroke_full_m=self.stroke_full_m,
                      stroke_limit_reason=self.stroke_limit_reason)
        if self.structure_search:  # absent for one structure: today's files are unchanged
            js["structure_search"] = [dict(r) for r in self.structure_search]
            js["binding"] = self.binding()
        return js

    def binding(self, most: int = 4) -> list[str]:
        """What binds the design on its design set, as sentences: mode 1's worst row, the
        other modes on their design floors (within :data:`ON_FLOOR` of damping, the tightest
        ``most`` rows) and the force range when the demand is at it."""
        if self.plants is None or self.design_floors is None:
            return []
        out = [f"mode 1: worst-case ζ1 {100 * self.worst_case_zeta1:.2f} % at {self.scenario_names[self.worst_row]}"]
        live = self.plants.bank.floor_modes
        m = np.where(live, self.zeta - self.design_floors[None, :], np.inf)
        m[:, 0] = np.inf  # mode 1 is the objective, its floor rows aside
        rows, modes = np.nonzero(m <= ON_FLOOR)
        for k in np.argsort(m[rows, modes], kind="stable")[:most]:
            i, j = int(rows[k]), int(modes[k])
            out.append(f"mode {j + 1} on its floor ({100 * self.design_floors[j]:.3g} %) at {self.scenario_names[i]}")
        if self.force_amplitude_N >= 0.99 * self.force_available_N:
            out.append(f"the force range: {self.force_amplitude_N:.0f} N of {self.force_available_N:.0f} N at the "
                       "design response")
        if self.stroke_ratio is not None and self.stroke_ratio >= 0.99:
            out.append(f"the stroke: {1e3 * self.stroke_at_design_response_m:.1f} mm of "
                       f"{1e3 * self.stroke_limit_m:.1f} mm at the design response")
        return out
