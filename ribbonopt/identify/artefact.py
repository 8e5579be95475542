"""``identification/identification.json``: its schema and its one reader (written by
``IdentificationResult.to_json``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ribbonopt.io.artefact import NUMBER, NUMBERS, STRING, STRINGS, array, closed, nullable, open_object, read_artefact, \
    schema_document

__all__ = ["IDENTIFICATION_FILE", "IDENTIFICATION_SCHEMA", "IdentificationRecord", "read_identification_record"]

IDENTIFICATION_FILE = "identification.json"  # in the stage's folder identification/

_FIT_MODE = closed(["mode", "measured_hz", "fitted_hz", "residual_percent"], {
    "mode": {"type": "integer"}, "type": STRING, "model_mode": {"type": "integer"},
    "measured_hz": NUMBER, "initial_hz": NUMBER, "fitted_hz": NUMBER,
    "initial_residual_percent": NUMBER, "residual_percent": NUMBER})

_FREQUENCY_FIT = closed(
    ["configuration", "parameters", "values", "ci95"],
    {"configuration": STRING, "parameters": STRINGS,
     "values": open_object("fitted value per parameter (SI units of the problem key)", NUMBER),
     "start": open_object("the problem's value per parameter", NUMBER),
     "ci95": open_object("95 % interval per parameter", {"type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2}),
     "std": open_object("standard deviation per parameter", NUMBER),
     "correlation": array(NUMBERS), "condition_number": NUMBER, "modes": array(_FIT_MODE),
     "warnings": STRINGS, "iterations": {"type": "integer"}, "converged": {"type": "boolean"},
     "prior_sd": nullable(open_object("prior standard deviation per parameter (SI units; null: none)", nullable(NUMBER))),
     "frequency_sd": nullable(NUMBER), "covariance_scale": NUMBER},
    "stiffness (and mass) fitted to measured natural frequencies")

_DAMPING = closed(["zeta"], {
    "zeta": NUMBER, "ci95": nullable({"type": "array", "items": NUMBER}), "frequency_hz": nullable(NUMBER),
    "frequency_ci95_hz": nullable({"type": "array", "items": NUMBER}), "estimates": {"type": "integer", "minimum": 1},
    "spread": nullable(NUMBER), "methods": STRINGS}, "combined estimate of one model mode over records")

_N = nullable(NUMBER)  # a figure that may be undefined (written as null, never NaN)
_PAIR = {"type": "array", "items": _N, "minItems": 2, "maxItems": 2}
_INT = {"type": "integer"}
_BOOL = {"type": "boolean"}

_STRETCH = closed(["late_to_early_rms", "envelope_slope_per_s", "envelope_r2"], {
    "late_to_early_rms": {**NUMBER, "description": "rms of the stretch's last third over its first"},
    "envelope_slope_per_s": {**NUMBER, "description": "slope of the fitted log-envelope (1/s)"},
    "envelope_r2": NUMBER}, "the envelope after one impulse (or the release)")

_KIND_FIGURES = closed(
    ["crest_factor", "kurtosis", "impulses", "impulse_stretches", "free_impulses", "rms_cv", "rms_trend_tau",
     "rms_trend_p", "lead_in_to_median"],
    {"crest_factor": {**NUMBER, "description": "peak over rms of the band signal"},
     "kurtosis": {**NUMBER, "description": "3 for a Gaussian stationary response, 1.5 for a sinusoid"},
     "impulses": {**_INT, "description": "impulses found (hits within 0.25 s are one)"},
     "impulse_stretches": array(nullable(_STRETCH)),
     "free_impulses": {**_INT, "description": "impulses the response decays freely from"},
     "rms_cv": {**NUMBER, "description": "coefficient of variation of the rms over 20 windows"},
     "rms_trend_tau": {**NUMBER, "description": "Kendall's tau of the window rms against time"},
     "rms_trend_p": NUMBER,
     "lead_in_to_median": {**NUMBER, "description": "the first window's rms over the median window's"},
     "release_stretch": _STRETCH,
     "free_tail_s": {**NUMBER, "description": "length of the free tail (a forced record's end)"},
     "free_tail_slope_per_s": NUMBER, "free_tail_r2": NUMBER,
     "free_tail_end_to_start": {**NUMBER, "description": "the tail's last level over its first"},
     "above_band_after_stop": {**NUMBER, "description": "the level above the band in the tail over its level "
                                                        "before the drive stopped"}},
    "impulsiveness, envelope decay after each impulse and stationarity (docs/identify.md)")

_KIND_FROM = closed(["kind", "from", "reason", "figures", "free_stretches_s"], {
    "kind": {"enum": ["hammer", "release", "forced", "ambient"]},
    "from": {"enum": ["signal", "given"], "description": "told from the signal, or given (--kind, [identification] kind)"},
    "reason": STRING, "figures": _KIND_FIGURES,
    "free_stretches_s": array({"type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2})},
    "which kind of record, and from which figures")

_ESTIMATE = closed(["method", "frequency_hz", "zeta", "window_s"], {
    "method": STRING, "frequency_hz": _N, "frequency_ci95_hz": _PAIR, "zeta": _N, "zeta_ci95": _PAIR,
    "window_s": _PAIR, "amplitude": _N, "n_cycles": _N, "rms_residual": _N},
    "one decay estimate: the window it came from and its figures")

_DECAY = closed(["impact", "channel"], {
    "impact": {**_INT, "description": "1-based"}, "channel": STRING, "log_decrement": nullable(_ESTIMATE),
    "damped_sine_fit": nullable(_ESTIMATE), "problem": STRING}, "one mode in one free stretch and channel")

_SSI_MODE = closed(["frequency_hz", "zeta", "order"], {
    "frequency_hz": NUMBER, "zeta": NUMBER, "shape": NUMBERS, "frequency_ci95_hz": _PAIR, "zeta_ci95": _PAIR,
    "stable_poles": _INT, "order": _INT, "mpc": {**NUMBER, "description": "modal phase collinearity (1: real)"}},
    "the mode as SSI-cov found it")

_OTHER = closed(["method", "frequency_hz", "zeta"], {
    "method": STRING, "frequency_hz": _N, "zeta": _N, "frequency_ci95_hz": _PAIR, "zeta_ci95": _PAIR},
    "the other analysis's estimate of the same mode")

_MODE = closed(["frequency_hz", "zeta", "method", "reason", "ssi_only"], {
    "frequency_hz": _N, "zeta": _N, "frequency_ci95_hz": _PAIR, "zeta_ci95": _PAIR,
    "method": {**STRING, "description": "the estimate used: damped_sine_fit, log_decrement, ssi_cov, fdd_half_power"},
    "shape": NUMBERS, "ssi": nullable(_SSI_MODE), "fdd_hz": _N, "decays": array(_DECAY),
    "amplitude_dependence": nullable(closed(["frequency_drifts", "zeta_drifts"], {
        "amplitude_m_per_s2": NUMBERS, "frequency_hz": NUMBERS, "zeta": NUMBERS, "t_s": NUMBERS,
        "frequency_drifts": _BOOL, "zeta_drifts": _BOOL}, "f(a) and zeta(a) over sliding windows of the decay")),
    "problem": {**STRING, "description": "why no estimate could be made (empty when one was)"},
    "other_method": nullable(_OTHER),
    "reason": {**STRING, "description": "why this estimate is the one used"},
    "ssi_only": {**_BOOL, "description": "found stable by SSI-cov, not estimated by the decay analysis"}},
    "one mode found in the record")

_ANALYSIS = closed(["file", "kind", "method", "methods", "kind_from", "band_hz", "modes", "notes"], {
    "file": STRING, "kind": {"enum": ["hammer", "release", "forced", "ambient"]},
    "method": {"enum": ["decay", "ssi", "fdd"], "description": "the analysis the record's kind calls for"},
    "methods": {"type": "array", "items": {"enum": ["decay", "ssi", "fdd"]}, "description": "the analyses run"},
    "kind_from": nullable(_KIND_FROM), "band_hz": _PAIR, "impacts_s": NUMBERS, "impact_peaks_m_per_s2": NUMBERS,
    "analysed_from_s": NUMBER, "noise_floor_from": STRING, "fdd_peaks_hz": NUMBERS, "ssi_block_rows": _INT,
    "modes": array(_MODE), "notes": STRINGS}, "how the record was analysed and the modes found")

_GAP = closed(["at_s", "length_s", "missing_samples"], {"at_s": NUMBER, "length_s": NUMBER, "missing_samples": _INT})

_TIME_BASE = closed(["step_s", "gaps", "repeated_stamps", "duplicate_rows", "jitter_max_s", "resampled"], {
    "start": nullable({**STRING, "description": "the first stamp as a date-time, when the file gives one"}),
    "step_s": NUMBER, "gaps": array(_GAP),
    "repeated_stamps": {**_INT, "description": "stamps equal to the one before, with new samples"},
    "duplicate_rows": {**_INT, "description": "rows written twice (dropped)"},
    "jitter_max_s": {**NUMBER, "description": "largest distance of a stamp from the uniform grid"},
    "jitter_percent_of_step": _N, "resampled": _BOOL,
    "parts": {**_INT, "description": "stretches the record was split into at its gaps"}, "left_out": STRINGS},
    "what the time column held: gaps, repeats, jitter")

_PAIRING = closed(["measured", "model_mode", "frequency_error", "mac", "reason"], {
    "measured": {**_INT, "description": "1-based mode of the record"},
    "model_mode": nullable({**_INT, "description": "1-based; null: unpaired"}),
    "frequency_error": {**_N, "description": "relative, measured against the model"}, "mac": _N, "reason": STRING},
    "one row of the pairing table")

_MATCH = closed(["matches", "reason", "expected_modes", "found_modes", "missing_modes", "model_modes"], {
    "matches": _BOOL, "reason": STRING, "expected_modes": array(_INT), "found_modes": array(_INT),
    "missing_modes": array(_INT),
    "model_modes": array(closed(["mode", "frequency_hz", "asked", "resolvable"], {
        "mode": _INT, "frequency_hz": NUMBER, "asked": _BOOL, "resolvable": _BOOL, "why_not_resolvable": STRING,
        "found": nullable({**_INT, "description": "the record's 1-based mode paired with it"})}))},
    "the record against the model as a set")

_RECORD = closed(["file", "channels", "sample_rate_hz", "analysis", "pairing"], {
    "file": STRING, "channels": STRINGS, "units_in": STRINGS, "format": STRING, "samples": _INT,
    "sample_rate_hz": NUMBER, "duration_s": NUMBER, "cleaning": STRINGS,
    "quantities": {**STRINGS, "description": "per channel: acceleration, strain, force, …"},
    "skipped_channels": STRINGS, "time_base": nullable(_TIME_BASE),
    "warnings": {**STRINGS, "description": "what in the file is not what it should be"},
    "analysis": _ANALYSIS, "pairing": array(_PAIRING), "match": _MATCH},
    "one record: provenance, cleaning, analysis and pairing")

IDENTIFICATION_SCHEMA = schema_document(
    "identification.json", "ribbonopt parameter identification (identification/identification.json)", closed(
        ["problem", "frequency_fit", "records", "modal_damping", "warnings", "missing"],
        {"problem": STRING,
         "frequency_fit": nullable(_FREQUENCY_FIT),
         "records": array(_RECORD),
         "parameters": array(closed(["name", "prior", "posterior", "ci95", "identified", "written"], {
             "name": STRING, "prior": NUMBER, "prior_sd": nullable(NUMBER), "posterior": NUMBER,
             "ci95": {"type": "array", "items": nullable(NUMBER)}, "identified": {"type": "boolean"},
             "why_not_identified": STRING, "written": NUMBER},
             "a fitted parameter: prior, posterior, whether the data identify it, the value written")),
         "declared_uncertainty": open_object("[tuning] range key → the identified parameters' 95 % interval",
                                             {"type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2}),
         "refused": {"type": "boolean", "description": "a record does not match the model: no identified problem"},
         "asked_modes": nullable({"type": "array", "items": {"type": "integer"}}),
         "modal_damping": open_object("per model mode (1-based, as a string)", _DAMPING),
         "rejected_damping": open_object("per model mode: an estimate not written (interval too wide)", {"type": "object"}),
         "unpaired_modes": array(closed(["file", "frequency_hz", "zeta", "reason"], {
             "file": STRING, "frequency_hz": NUMBER, "zeta": _N, "shape": NUMBERS, "reason": STRING},
             "a mode found in a record that pairs with no model mode")),
         "model_frequencies_hz": NUMBERS, "model_mode_types": STRINGS,
         "warnings": STRINGS, "missing": {**STRINGS, "description": "what was asked for and not estimated"}}))


@dataclass(frozen=True)
class IdentificationRecord:
    """What the reports and the study read of an identification."""

    problem: str
    fitted: dict  # parameter → value
    ci95: dict  # parameter → (lo, hi)
    configuration: str | None
    fit_modes: tuple[dict, ...]
    modal_damping: dict  # model mode (int) → combined estimate
    warnings: tuple[str, ...]
    missing: tuple[str, ...]
    document: dict = field(default_factory=dict, repr=False, compare=False)

    @staticmethod
    def from_json(doc: dict) -> "IdentificationRecord":
        ff = doc.get("frequency_fit") or {}
        return IdentificationRecord(
            str(doc["problem"]), dict(ff.get("values") or {}), {k: tuple(v) for k, v in (ff.get("ci95") or {}).items()},
            ff.get("configuration"), tuple(ff.get("modes") or ()),
            {int(k): v for k, v in (doc.get("modal_damping") or {}).items()},
            tuple(doc.get("warnings") or ()), tuple(doc.get("missing") or ()), doc)


def read_identification_record(folder: str | Path, *, missing_ok: bool = False) -> IdentificationRecord | None:
    """From a results folder (the file is ``identification/identification.json`` in it)."""
    doc = read_artefact(Path(folder) / "identification" / IDENTIFICATION_FILE, IDENTIFICATION_SCHEMA,
                        "identification file (identification.json)", missing_ok=missing_ok)
    return None if doc is None else IdentificationRecord.from_json(doc)
