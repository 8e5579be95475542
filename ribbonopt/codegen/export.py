"""The export stage: controller choice + problem → C package text, manifest, sizes."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

from ribbonopt.version import __version__
from ribbonopt.codegen.config import RuntimeConfig, runtime_config
from ribbonopt.control.tuned_controller import ControllerChoice
from ribbonopt.problem.hashing import problem_hash
from ribbonopt.codegen.render import render_package

__all__ = ["ExportResult", "export_controller", "state_bytes"]


@dataclass(frozen=True)
class ExportResult:
    files: dict[str, str]
    config: RuntimeConfig
    manifest: dict


def state_bytes(cfg: RuntimeConfig, real_bytes: int) -> int:
    """sizeof(ro_state) on a 64-bit host (the layout in ribbonopt_ctrl.h; alignment 8)."""
    S, M, P, L = cfg.n_sensors, cfg.n_muscles, cfg.n_pairs, cfg.ring_length
    r, i = real_bytes, 4
    params = r * (1 + 4 + 4 + 4 + P * S + P + 4 + 3 + 2 + 6 + 2) + i * 4  # reals and int32s of ro_params
    state = r * (3 * S + L * S + S + S + S + 4 * M) + i * (1 + 1 + S + M + 1 + 1)
    total = params + state
    return int(math.ceil(total / 8) * 8)


def export_controller(problem, choice: ControllerChoice | None, tuning_sha256: str | None) -> ExportResult:
    cfg = runtime_config(problem, choice)
    p = None if choice is None else choice.params
    manifest = {
        "generator": f"ribbonopt {__version__}",
        "problem": problem.name,
        "problem_file": problem.source_file,
        "problem_sha256": problem_hash(problem),
        "tuning_sha256": tuning_sha256,
        "controller": {
            "gain_matrix_Ns_per_m": [list(r) for r in cfg.gain_Ns_per_m],
            "delay_s": 0.0 if p is None else p.delay_s,
            "variant": "none" if p is None else p.variant,
            "highpass_hz": 0.0 if p is None else p.highpass_hz,
            "lowpass_hz": 0.0 if p is None else p.lowpass_hz,
            "sample_time_s": cfg.sample_time_s,
        },
        "runtime": json.loads(json.dumps(cfg.to_json())),
        "state_bytes_double": state_bytes(cfg, 8),
        "state_bytes_float": state_bytes(cfg, 4),
    }
    files = render_package(problem, cfg, manifest)
    return ExportResult(files, cfg, json.loads(files["manifest.json"]))
