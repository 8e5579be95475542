"""The JSON Schema of ``tuning.json`` (draft 2020-12): what the one reader,
:meth:`ribbonopt.control.controller.TunedController.from_json`, and the re-verification
take from a tuning file. Data only, kept apart from the reader that checks the content."""

from __future__ import annotations

__all__ = ["TUNING_SCHEMA", "REQUIRED_KEYS"]

#: The keys every tuning file holds, whatever its form.
REQUIRED_KEYS = ("gain_Ns_per_m", "sign", "delay_s", "filter", "sample_time_s", "problem_sha256", "actuator", "sensor")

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
    "else": {"required": list(REQUIRED_KEYS)},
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
                                  "discretisation": {"const": "tustin"},
                                  # a structure beyond today's (control/loop/filters.py); absent: today's
                                  "structure": {"type": "string"},
                                  "lowpass_kind": {"type": "string"},
                                  "lowpass_args": _NUMBERS,
                                  "stages": {"type": "array", "items": {
                                      "type": "object", "required": ["kind", "values"],
                                      "properties": {"kind": {"type": "string"}, "values": _NUMBERS}}}}},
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
                                                         "force_distribution": _NUMBERS,
                                                         # the channel's structure, as filter's; absent: today's
                                                         "structure": {"type": "string"},
                                                         "lowpass_kind": {"type": "string"},
                                                         "lowpass_args": _NUMBERS,
                                                         "stages": {"type": "array", "items": {
                                                             "type": "object", "required": ["kind", "values"],
                                                             "properties": {"kind": {"type": "string"},
                                                                            "values": _NUMBERS}}}}}}}},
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
                      "description": "what the tuner maximised in the worst case (control/tuner/objectives.py)",
                      "properties": {"kind": {"enum": ["worst_zeta1", "worst_decay_rate"]},
                                     "worst_value": {"type": ["number", "null"]},
                                     "reference_rad_s": {"type": ["number", "null"],
                                                         "description": "the empty deck's ω₁ the decay rate is divided by"}}},
        "margins": {"anyOf": [{"type": "null"}, {
            "type": "object", "description": "how much extra or less loop delay, or gain, the design bears before a "
                                             "mode reaches its floor or zero damping (control/checks/margins.py; null "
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
            "type": "object", "description": "the time-varying loop delay the design bears (control/checks/jitter.py): "
                                             "every pattern of delays of 0 … certified_whole_samples samples is "
                                             "stable, on every nominal design scenario",
            "properties": {"margin_samples": _NUMBER, "margin_ms": _NUMBER,
                           "certified_whole_samples": {"type": "integer"}, "scenario": {"type": "string"},
                           "declared_jitter_ms": _NUMBER, "declared_jitter_covered": {"type": "boolean"}}}]},
        "margin_goal": {"anyOf": [{"type": "null"}, {
            "type": "object", "description": "the problem's margin goal ([tuning] min_delay_margin_ms, "
                                             "min_gain_margin) and its checks (control/checks/margin_goal.py): the "
                                             "reported margins, LAPACK at the goal, the held-out scenarios at "
                                             "every margin shift; met when all hold",
            "required": ["min_delay_margin_ms", "min_gain_margin", "met"],
            "properties": {"min_delay_margin_ms": _NUMBER, "min_gain_margin": _NUMBER, "met": {"type": "boolean"},
                           "design_corners": {"type": "array"}, "reported": {"type": "object"},
                           "lapack_check": {"type": "object"}, "heldout_check": {"type": "object"}}}]},
        "loop_margins": {"anyOf": [{"type": "null"}, {
            "type": "object", "description": "classical margins of the sampled loop from its frequency response, "
                                             "per scenario (the empty deck, the worst): gain margins at phase "
                                             "crossovers, phase and delay margins at gain crossovers",
            "additionalProperties": {"type": "object"}}]},
        "scenarios": {"type": "array", "items": {"type": "string"}},
        "zeta_per_scenario": {"type": "array", "items": _NUMBERS, "description": "ζ per design scenario and mode"},
        "frequency_hz_per_scenario": {"type": "array", "items": _NUMBERS,
                                      "description": "multimode: the structural poles' natural frequency (Hz) per "
                                                     "design scenario and mode"},
        "design_scenarios": {"anyOf": [{"type": "null"}, {"type": "array", "items": _SCENARIO}]},
        "force_loop_model": {"type": "object", "required": ["a_s", "b_s", "c_s2", "delay_s"],
                             "properties": {k: _NUMBER for k in ("a_s", "b_s", "c_s2", "delay_s")},
                             "description": "(1 + a s)/(1 + b s + c s²) e^(−s delay)"},
    },
}
