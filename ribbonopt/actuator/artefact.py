"""``actuator/response.json``: its schema and its one reader (written by the actuator stage,
:func:`ribbonopt.stages.actuator.write_force_loop_response`)."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.io.artefact import NUMBER, NUMBERS, STRING, closed, nullable, read_artefact, schema_document

__all__ = ["RESPONSE_FILE", "RESPONSE_SCHEMA", "read_force_loop_response"]

RESPONSE_FILE = "response.json"  # in actuator/

RESPONSE_SCHEMA = schema_document(RESPONSE_FILE, "ribbonopt force loop at the operating point (actuator/response.json)",
                                  closed(["equivalent_a_s", "equivalent_b_s", "equivalent_c_s2", "equivalent_delay_s"], {
                                      "problem": STRING,
                                      "frequencies_hz": NUMBERS, "gain": NUMBERS, "phase_deg": NUMBERS,
                                      "bandwidth_hz": {**nullable(NUMBER), "description": "−3 dB (null: above the analysed range)"},
                                      "equivalent_model": STRING,
                                      "equivalent_a_s": NUMBER, "equivalent_b_s": NUMBER, "equivalent_c_s2": NUMBER,
                                      "equivalent_delay_s": NUMBER,
                                      "operating_force_N": NUMBER, "operating_contraction_pct": NUMBER, "amplitude_N": NUMBER,
                                      "mode_frequencies_hz": NUMBERS, "phase_lag_at_modes_deg": NUMBERS,
                                      "max_muscle_force_N": NUMBER, "step_overshoot_N": NUMBER}))


def read_force_loop_response(folder: str | Path, *, missing_ok: bool = False) -> dict | None:
    """The checked document, from a results folder (``actuator/response.json`` in it)."""
    return read_artefact(Path(folder) / "actuator" / RESPONSE_FILE, RESPONSE_SCHEMA,
                         "force-loop response (response.json)", missing_ok=missing_ok)
