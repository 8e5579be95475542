"""The tuned controller as one artefact: what ``tune`` writes to ``tuning.json`` and what
export, simulate, sweep, study and the headline script read, through :meth:`from_json`
only.

A :class:`TunedController` holds the controller (gain, sign, delay, filter, the loop's
actuator and sensor or its modal weights, sample time), the hash of the problem it was
tuned for, and the design record (worst case, ζ per design scenario, force-loop model)
that export re-verifies. :meth:`TunedController.choice` maps it onto a problem's pairs
and sensors as a :class:`ControllerChoice`, the form the runtime, the twin and the
simulator use.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ribbonopt.control.structure import ControllerParams

if TYPE_CHECKING:
    from ribbonopt.control.multimode.structure import MultiModeController
from ribbonopt.errors import ProblemError
from ribbonopt.io.names import printable

__all__ = ["ControllerChoice", "TunedController", "TUNING_SCHEMA", "read_tuned_controller", "tuning_document", "controller_for",
           "TUNING_FILE"]

#: Where the tune stage's artefact lives in results/<problem>/.
TUNING_FILE = "tuning.json"


@dataclass(frozen=True)
class ControllerChoice:
    """A designed controller and the loop it closes (actuator pair ← sensor), by index."""

    params: ControllerParams
    actuator: int
    sensor: int
    source: str  # where the numbers came from (a tuning.json or the problem)
    input_weights: tuple[float, ...] | None = None  # modal loop: force distribution b over the pairs
    output_weights: tuple[float, ...] | None = None  # modal loop: modal filter w over the sensors
    #: several target modes: one channel each (control/multimode); ``params`` is then its first channel
    multimode: "MultiModeController | None" = None

    def gain_matrix(self, n_pairs: int, n_sensors: int) -> np.ndarray:
        """K (pairs × sensors) with δF_pair = −K v̂: σ g b wᵀ (the static part Σ_j σ_j g_j b_j w_jᵀ
        for several channels)."""
        p = self.params
        if self.multimode is not None:
            return self.multimode.gain_matrix()
        if self.input_weights is not None:
            return p.signs[0] * p.gains_Ns_per_m[0] * np.outer(self.input_weights, self.output_weights)
        K = np.zeros((n_pairs, n_sensors))
        K[self.actuator, self.sensor] = p.signs[0] * p.gains_Ns_per_m[0]
        return K


def _finite(d: dict, key: str, source: str, prefix: str = "") -> float:
    """A number of a tuning file, exactly typed: a boolean, string, list or null is not one."""
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProblemError(f"value {printable(repr(v))} must be a finite number", file=source, key=prefix + key)
    return float(v)


_REQUIRED = ("gain_Ns_per_m", "sign", "delay_s", "filter", "sample_time_s", "problem_sha256", "actuator", "sensor")

_NUMBER = {"type": "number"}
_NUMBERS = {"type": "array", "items": _NUMBER}
_SCENARIO = {"type": "object", "required": ["masses_kg", "positions_m"],
             "properties": {"name": {"type": "string"}, "masses_kg": _NUMBERS, "positions_m": _NUMBERS,
                            "extra_delay_samples": {"type": "integer", "description": "a row at an uncertainty "
                                                    "corner: this many samples more loop delay"},
                            "gain_factor": {"type": "number", "description": "… and the plant's gain times this"},
                            "prestress_N": {"type": "number", "description": "a row on another plant: this prestress"},
                            "bearing_stiffness_N_per_m": {"type": "number", "description": "… this bearing stiffness"},
                            "mass_scale": {"type": "number", "description": "… the deck's masses times this"},
                            "force_loop_time_scale": {"type": "number",
                                                      "description": "… the force loop's time constants times this"},
                            "loop_delay_offset_s": {"type": "number",
                                                    "description": "… the actuation instant this much later"}}}

#: JSON Schema (draft 2020-12) of ``tuning.json``: what :meth:`TunedController.from_json`
#: and the re-verification read (the file holds more: solver statistics, certificates,
#: held-out results). docs/schemas/tuning.schema.json is written from it
#: (``python -m ribbonopt.stages.schemas``) and a test keeps the two equal.
TUNING_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "$id": "https://ribbonopt.invalid/schemas/tuning.schema.json",
    "title": "ribbonopt tuned controller (tuning.json)",
    "type": "object",
    "required": ["problem_sha256", "sample_time_s"],
    # a multimode tuning (control/multimode/document.py) holds its channels under controller
    "if": {"required": ["loop"], "properties": {"loop": {"type": "object", "required": ["kind"],
                                                         "properties": {"kind": {"const": "multimode"}}}}},
    "then": {"required": ["loop", "controller"]},
    "else": {"required": list(_REQUIRED)},
    "properties": {
        "problem": {"type": "string", "description": "the problem's name"},
        "problem_sha256": {"type": "string", "pattern": "^[0-9a-f]{64}$",
                           "description": "SHA-256 of the problem's design content (ribbonopt.problem.hashing)"},
        "gain_Ns_per_m": {"type": "number", "minimum": 0, "description": "g (N s/m)"},
        "sign": {"enum": [-1, 1, -1.0, 1.0], "description": "σ: +1 or −1, whichever adds damping to mode 1"},
        "delay_s": {"type": "number", "minimum": 0, "description": "τ (s)"},
        "sample_time_s": {"type": "number", "exclusiveMinimum": 0},
        "filter": {"type": "object", "required": ["variant", "highpass_hz", "lowpass_hz", "reference_hz"],
                   "properties": {"variant": {"enum": ["velocity", "acceleration"]},
                                  "highpass_hz": {"type": "number", "exclusiveMinimum": 0},
                                  "lowpass_hz": {"type": "number", "exclusiveMinimum": 0},
                                  "reference_hz": {"type": "number", "exclusiveMinimum": 0},
                                  "discretisation": {"const": "tustin"}}},
        "actuator": {"type": "string", "description": "the pair driven, or 'modal'"},
        "sensor": {"type": "string", "description": "the sensor read, or 'modal'"},
        "loop": {"anyOf": [{"type": "null"}, {
            "type": "object", "required": ["kind"],
            "properties": {"kind": {"enum": ["single", "modal", "multimode"]}, "input_weights": _NUMBERS,
                           "output_weights": _NUMBERS,
                           "target_modes": {"type": "array", "items": {"type": "integer", "minimum": 1}},
                           "weights": _NUMBERS, "shared_delay": {"type": "boolean"}}}]},
        "controller": {"type": "object", "description": "multimode: one channel per target mode "
                                                        "(control/multimode/structure.py)",
                       "required": ["highpass_hz", "sample_time_s", "channels"],
                       "properties": {"highpass_hz": {"type": "number", "exclusiveMinimum": 0},
                                      "sample_time_s": {"type": "number", "exclusiveMinimum": 0},
                                      "channels": {"type": "array", "minItems": 1, "maxItems": 6, "items": {
                                          "type": "object",
                                          "required": ["mode", "gain_Ns_per_m", "delay_s", "lowpass_hz", "variant",
                                                       "sign", "reference_hz", "modal_filter", "force_distribution"],
                                          "properties": {"mode": {"type": "integer", "minimum": 1},
                                                         "gain_Ns_per_m": {"type": "number", "minimum": 0},
                                                         "delay_s": {"type": "number", "minimum": 0},
                                                         "lowpass_hz": {"type": "number", "exclusiveMinimum": 0},
                                                         "variant": {"enum": ["velocity", "acceleration"]},
                                                         "sign": {"enum": [-1, 1, -1.0, 1.0]},
                                                         "reference_hz": {"type": "number", "exclusiveMinimum": 0},
                                                         "modal_filter": _NUMBERS,
                                                         "force_distribution": _NUMBERS}}}}},
        "worst_case_zeta1": {"type": "number"},
        "worst_scenario": _SCENARIO,
        "scenario_space": {"type": "object", "description": "the declared pedestrian space the tuner searched",
                           "properties": {"max_count": {"type": "integer"}, "mass_range_kg": _NUMBERS,
                                          "min_spacing_m": _NUMBER, "max_crowd_density_per_m2": _NUMBER,
                                          "deck_width_m": _NUMBER}},
        "worst_case_evidence": {"anyOf": [{"type": "null"}, {
            "type": "object", "description": "how far below the reported worst case the closing scan and the "
                                             "held-out check found ζ₁ (shortfall_pp = 0: nowhere)",
            "properties": {"method": {"type": "string"}, "count": {"type": "integer"}, "worst_zeta1": _NUMBER,
                           "worst_scenario": _SCENARIO, "worst_seen_outside_design_set_zeta1": _NUMBER,
                           "shortfall_pp": {"type": "number", "minimum": 0}}}]},
        "objective": {"type": "object", "required": ["kind"],
                      "description": "what the tuner maximised in the worst case (control/objectives.py)",
                      "properties": {"kind": {"enum": ["worst_zeta1", "worst_decay_rate"]},
                                     "worst_value": {"type": ["number", "null"]},
                                     "reference_rad_s": {"type": ["number", "null"],
                                                         "description": "the empty deck's ω₁ the decay rate is divided by"}}},
        "margins": {"anyOf": [{"type": "null"}, {
            "type": "object", "description": "how much extra or less loop delay, or gain, the design bears before a "
                                             "mode reaches its floor or zero damping (control/margins.py; null "
                                             "entries: no crossing within the scan)",
            "required": ["tolerated", "per_mode_worst", "per_scenario"],
            "properties": {"method": {"type": "string"}, "scan": {"type": "object"},
                           "tolerated": {"type": "object", "properties": {
                               k: {"type": ["number", "null"]} for k in
                               ("extra_delay_ms", "less_delay_ms", "gain_up_factor", "gain_down_factor")}},
                           "per_mode_worst": {"type": "object"}, "per_scenario": {"type": "object"}}}]},
        "uncertainty": {"anyOf": [{"type": "null"}, {
            "type": "object", "description": "the declared uncertainty: the loop box, its corners and the LAPACK "
                                             "check of every design scenario at every corner; the box of plants "
                                             "(bridge parameters, force loop, timing), its vertices and the check "
                                             "of every design scenario on every vertex at every corner",
            "properties": {"extra_loop_delay_ms": _NUMBERS, "actuator_gain_range": _NUMBERS,
                           "corners": {"type": "array"}, "box_check": {"type": ["object", "null"]},
                           "prestress_range_N": {"type": ["array", "null"], "items": _NUMBER},
                           "bearing_stiffness_range_N_per_m": {"type": ["array", "null"], "items": _NUMBER},
                           "mass_scale_range": _NUMBERS, "force_loop_time_scale": _NUMBERS,
                           "sample_jitter_ms": _NUMBER, "plant_variants": {"type": "array"},
                           "plant_check": {"type": ["object", "null"]}}}]},
        "jitter_margin": {"anyOf": [{"type": "null"}, {
            "type": "object", "description": "the time-varying loop delay the design bears (control/jitter.py): "
                                             "every pattern of delays of 0 … certified_whole_samples samples is "
                                             "stable, on every nominal design scenario",
            "properties": {"margin_samples": _NUMBER, "margin_ms": _NUMBER,
                           "certified_whole_samples": {"type": "integer"}, "scenario": {"type": "string"},
                           "declared_jitter_ms": _NUMBER, "declared_jitter_covered": {"type": "boolean"}}}]},
        "loop_margins": {"anyOf": [{"type": "null"}, {
            "type": "object", "description": "classical margins of the sampled loop from its frequency response, "
                                             "per scenario (the empty deck, the worst): gain margins at phase "
                                             "crossovers, phase and delay margins at gain crossovers",
            "additionalProperties": {"type": "object"}}]},
        "scenarios": {"type": "array", "items": {"type": "string"}},
        "zeta_per_scenario": {"type": "array", "items": _NUMBERS, "description": "ζ per design scenario and mode"},
        "design_scenarios": {"anyOf": [{"type": "null"}, {"type": "array", "items": _SCENARIO}]},
        "force_loop_model": {"type": "object", "required": ["a_s", "b_s", "c_s2", "delay_s"],
                             "properties": {k: _NUMBER for k in ("a_s", "b_s", "c_s2", "delay_s")},
                             "description": "(1 + a s)/(1 + b s + c s²) e^(−s delay)"},
    },
}


@dataclass(frozen=True)
class TunedController:
    params: ControllerParams
    actuator: str | None  # None for a modal loop (it drives every pair)
    sensor: str | None  # None for a modal loop (it reads every sensor)
    input_weights: tuple[float, ...] | None
    output_weights: tuple[float, ...] | None
    problem_sha256: str
    source: str
    #: the whole file as read: the design record that export re-verifies
    document: dict = field(default_factory=dict, repr=False, compare=False)
    multimode: "MultiModeController | None" = None

    @property
    def content_sha256(self) -> str:
        """SHA-256 of the controller itself (not of the design record or the formatting)."""
        if self.multimode is not None:
            core = {"multimode": self.multimode.to_json(), "problem_sha256": self.problem_sha256}
            return hashlib.sha256(json.dumps(core, sort_keys=True).encode()).hexdigest()
        p = self.params
        core = {"gain_Ns_per_m": p.gains_Ns_per_m[0], "sign": p.signs[0], "delay_s": p.delay_s,
                "highpass_hz": p.highpass_hz, "lowpass_hz": p.lowpass_hz, "variant": p.variant,
                "reference_hz": p.reference_hz, "sample_time_s": p.sample_time_s, "actuator": self.actuator,
                "sensor": self.sensor, "input_weights": self.input_weights, "output_weights": self.output_weights,
                "problem_sha256": self.problem_sha256}
        return hashlib.sha256(json.dumps(core, sort_keys=True).encode()).hexdigest()

    @staticmethod
    def from_json(js, source: str) -> "TunedController":
        """The controller of a parsed ``tuning.json``; ProblemError naming the field for
        anything missing, mistyped or not a controller."""
        if not isinstance(js, dict):
            raise ProblemError("expected a JSON object", file=source)
        if isinstance(js.get("loop"), dict) and js["loop"].get("kind") == "multimode":
            return TunedController._multimode(js, source)
        missing = [k for k in _REQUIRED if k not in js]
        if missing:
            raise ProblemError(f"missing field(s) {', '.join(missing)}; re-run 'ribbonopt tune'", file=source,
                               key=missing[0])
        f = js["filter"]
        if not isinstance(f, dict):
            raise ProblemError(f"value {printable(repr(f))} must be a table", file=source, key="filter")
        num = {k: _finite(js, k, source) for k in ("gain_Ns_per_m", "sign", "delay_s", "sample_time_s")}
        num.update({k: _finite(f, k, source, "filter.") for k in ("highpass_hz", "lowpass_hz", "reference_hz")})
        variant = f.get("variant")
        if variant not in ("velocity", "acceleration"):
            raise ProblemError(f"value {printable(repr(variant))} is not one of 'velocity', 'acceleration'",
                               file=source, key="filter.variant")
        for k in ("gain_Ns_per_m", "delay_s"):
            if num[k] < 0:
                raise ProblemError(f"value {num[k]:g} must be ≥ 0", file=source, key=k)
        if num["sign"] not in (-1.0, 1.0):
            raise ProblemError(f"value {num['sign']:g} must be 1 or -1", file=source, key="sign")
        if not isinstance(js["problem_sha256"], str):
            raise ProblemError("must be the problem's SHA-256 as text", file=source, key="problem_sha256")
        loop = js.get("loop") or {"kind": "single"}
        if not (isinstance(loop, dict) and loop.get("kind") in ("single", "modal")):
            raise ProblemError(f"value {printable(repr(loop))} must be a table with kind 'single' or 'modal'",
                               file=source, key="loop")
        weights = (None, None)
        actuator, sensor = js["actuator"], js["sensor"]
        if loop["kind"] == "modal":
            b, w = loop.get("input_weights"), loop.get("output_weights")
            if not (isinstance(b, list) and isinstance(w, list) and b and w and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in b + w)):
                raise ProblemError("a modal loop needs input_weights and output_weights, lists of finite numbers",
                                   file=source, key="loop")
            weights = (tuple(float(x) for x in b), tuple(float(x) for x in w))
            actuator = sensor = None
        else:
            for k, v in (("actuator", actuator), ("sensor", sensor)):
                if not isinstance(v, str):
                    raise ProblemError(f"value {printable(repr(v))} must be a name", file=source, key=k)
        params = ControllerParams(gains_Ns_per_m=(num["gain_Ns_per_m"],), delay_s=num["delay_s"],
                                  highpass_hz=num["highpass_hz"], lowpass_hz=num["lowpass_hz"], variant=variant,
                                  reference_hz=num["reference_hz"], signs=(num["sign"],),
                                  sample_time_s=num["sample_time_s"])
        return TunedController(params, actuator, sensor, *weights, js["problem_sha256"], source, js)

    @staticmethod
    def _multimode(js: dict, source: str) -> "TunedController":
        from ribbonopt.control.multimode.document import parse_multimode

        if not isinstance(js.get("problem_sha256"), str):
            raise ProblemError("must be the problem's SHA-256 as text", file=source, key="problem_sha256")
        mm = parse_multimode(js, source)
        return TunedController(mm.channel_params(0), None, None, None, None, js["problem_sha256"], source, js, mm)

    def check_problem(self, problem) -> None:
        """ProblemError unless this controller was tuned for ``problem`` (its content hash)."""
        from ribbonopt.problem.hashing import problem_hash

        want = problem_hash(problem)
        if self.problem_sha256 != want:
            from pathlib import Path

            from ribbonopt.io.results_owner import owner_of

            owner = owner_of(Path(self.source).parent)
            if owner is not None and Path(owner).is_file() and Path(owner).resolve() != Path(problem.source_file).resolve():
                # the tuning belongs to another problem file: re-tuning this one would not repair it
                advice = (f"it was tuned for {owner}: give that problem file, or tune this one with "
                          f"'ribbonopt tune {problem.source_file}' (into its own results folder)")
            else:
                advice = f"re-run 'ribbonopt tune {problem.source_file}'"
            raise ProblemError(f"tuned for a different problem (hash {printable(self.problem_sha256, 14)}, "
                               f"{problem.source_file} has {want[:12]}…); {advice}",
                               file=self.source, key="problem_sha256")

    def choice(self, problem) -> ControllerChoice:
        """This controller on ``problem``'s pairs and sensors (names must exist, modal
        weights must have one entry per pair and per sensor). The problem's hash is not
        checked here: a sweep applies one controller to variants of its problem."""
        acts, sens = [a.name for a in problem.actuators], [s.name for s in problem.sensors]
        if self.multimode is not None:
            mm = self.multimode
            if len(mm.modal_filter[0]) != len(sens) or len(mm.force_distribution[0]) != len(acts):
                raise ProblemError(f"the channels need a modal_filter entry for each of the {len(sens)} sensors and a "
                                   f"force_distribution entry for each of the {len(acts)} pairs of the problem",
                                   file=self.source, key="controller.channels")
            return ControllerChoice(self.params, 0, 0, self.source, multimode=mm)
        if self.input_weights is not None:
            if len(self.input_weights) != len(acts) or len(self.output_weights) != len(sens):
                raise ProblemError(f"a modal loop needs input_weights for the {len(acts)} pairs and output_weights "
                                   f"for the {len(sens)} sensors of the problem", file=self.source, key="loop")
            return ControllerChoice(self.params, 0, 0, self.source, self.input_weights, self.output_weights)
        if self.actuator not in acts:
            raise ProblemError(f"actuator {printable(repr(self.actuator))} is not in the problem; allowed: "
                               f"{', '.join(acts)}", file=self.source, key="actuator")
        if self.sensor not in sens:
            raise ProblemError(f"sensor {printable(repr(self.sensor))} is not in the problem; allowed: "
                               f"{', '.join(sens)}", file=self.source, key="sensor")
        return ControllerChoice(self.params, acts.index(self.actuator), sens.index(self.sensor), self.source)


def read_tuned_controller(path: str | Path) -> tuple[TunedController, str]:
    """(controller, SHA-256 of the file's bytes) of a tuning file."""
    from ribbonopt.io.read import parse_user_json, read_user_bytes

    raw = read_user_bytes(path, "tuning file")
    return TunedController.from_json(parse_user_json(raw, path, "tuning file"), str(path)), \
        hashlib.sha256(raw).hexdigest()


def tuning_document(problem, result, continuous_check: dict | None = None) -> dict:
    """The tune stage's file: the controller with the problem's hash and the design record."""
    from ribbonopt.io.atomic import json_safe
    from ribbonopt.problem.hashing import problem_hash

    acts, sens = problem.actuators, problem.sensors
    modal = problem.tuning.loop == "modal"
    js = {"problem": problem.name, "problem_sha256": problem_hash(problem),
          "actuator": "modal" if modal else problem.tuning.actuator or acts[0].name,
          "sensor": "modal" if modal else problem.tuning.sensor or sens[0].name,
          **result.to_json()}
    if continuous_check is not None:
        js["continuous_check"] = {**continuous_check, "zeta1_discrete": result.nominal_zeta1}
    return json_safe(js)  # a score that could not be computed (e.g. −inf) is written as null


def controller_for(problem, js, source: str) -> ControllerChoice:
    """A parsed tuning file on the problem it was tuned for (hash checked)."""
    tc = TunedController.from_json(js, source)
    tc.check_problem(problem)
    return tc.choice(problem)
