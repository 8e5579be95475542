"""The export stage: controller choice + problem → C package text, manifest, sizes."""

from __future__ import annotations

import json
from dataclasses import dataclass

from ribbonopt.version import __version__
from ribbonopt.codegen.config import RuntimeConfig, runtime_config
from ribbonopt.control.controller import Controller
from ribbonopt.problem.hashing import problem_hash
from ribbonopt.codegen.render import render_package
from ribbonopt.codegen.targets import target_named

__all__ = ["ExportResult", "export_controller", "state_bytes"]


@dataclass(frozen=True)
class ExportResult:
    files: dict[str, str]
    config: RuntimeConfig
    manifest: dict


def state_bytes(cfg: RuntimeConfig, real_bytes: int) -> int:
    """sizeof(ro_state) for the layout in ribbonopt_ctrl.h, with ``real_bytes`` 8 (double)
    or 4 (float). Laid out by ctypes with the host's C rules, which for these members
    (no pointers, no long) are also the ARM EABI's: each aligned to its size."""
    import ctypes

    R = ctypes.c_double if real_bytes == 8 else ctypes.c_float
    i32, u32 = ctypes.c_int32, ctypes.c_uint32
    S, M, P, L, C = cfg.n_sensors, cfg.n_muscles, cfg.n_pairs, cfg.ring_length, cfg.n_channels
    q15 = cfg.ring_format == "q15"
    Q = cfg.n_sos
    params = [("sample_time_s", R), ("filter_b", R * 4 * C), ("filter_a", R * 4 * C), ("sos", R * 6 * Q * C),
              ("delay_n0", i32 * C),
              ("delay_w", R * 4 * C), ("gain", R * C * P), ("pretension", R * P), ("reals", R * 9),
              ("feedforward", i32), ("ranges", R * 6), ("counts", i32 * 2)] + \
        ([("quanta", R * C * 2)] if q15 else []) + ([("channel_input", R * S * C)] if cfg.mixed else []) + \
        ([("coil", R * 2)] if cfg.inertial else []) + \
        ([("stroke_obs", R * 18), ("stroke_deck_w", R * S * P), ("stroke_reals", R * 5)] if cfg.stroke_limiter else [])
    ring = ctypes.c_int16 if q15 else R
    state = [("par", type("ro_params", (ctypes.Structure,), {"_fields_": params})), ("z", R * 3 * C),
             ("sos_z", R * 2 * Q * C),
             ("ring", ring * L * C), ("head", i32), ("offset", R * S), ("offset_sum", R * S), ("settle_count", i32),
             ("prev_acc", R * S), ("same_count", i32 * S), ("integral", R * M), ("prev_ref", R * M),
             ("kappa_prev", R * M), ("kappa_rate", R * M), ("kappa_valid", i32 * M)] + \
        ([("stroke_x", R * 3 * P), ("stroke_u_hist", R * (cfg.stroke_lag_samples + 1) * P), ("stroke_a_prev", R * P),
          ("stroke_head", i32)] if cfg.stroke_limiter else []) + \
        [("last_tick", u32), ("started", i32)]
    return ctypes.sizeof(type("ro_state", (ctypes.Structure,), {"_fields_": state}))


def export_controller(problem, choice: Controller | None, tuning_sha256: str | None, *,
                      ring_format: str | None = None, target: str = "host", figures: dict | None = None) -> ExportResult:
    """The package for ``target`` (:data:`ribbonopt.codegen.targets.TARGETS`); the delay
    line's format defaults to the target's; ``figures``: what was measured on the target
    (:func:`ribbonopt.stages.export.write_export` measures them), kept in the manifest."""
    tgt = target_named(target)
    cfg = runtime_config(problem, choice, ring_format or tgt.ring_format)
    p = None if choice is None else choice.params
    several = choice is not None and len(choice.channels) > 1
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
            **({"target_modes": list(choice.modes), "channels": [c.to_json() for c in choice.channels]}
               if several else {}),
        },
        "runtime": json.loads(json.dumps(cfg.to_json())),
        "state_bytes_double": state_bytes(cfg, 8),
        "state_bytes_float": state_bytes(cfg, 4),
        "delay_line": {"format": cfg.ring_format, "samples": cfg.ring_length,
                       "quantum_per_sensor": list(cfg.ring_quantum),  # per channel: a sensor's, or a mode's
                       "force_error_bound_N": cfg.ring_force_error_bound_N},
        "target": {"name": tgt.name, "compiler": tgt.compiler, "cflags": list(tgt.cflags),
                   "qemu_machine": tgt.qemu_machine, "figures": figures},
    }
    files = render_package(problem, cfg, manifest, tgt)
    return ExportResult(files, cfg, json.loads(files["manifest.json"]))
