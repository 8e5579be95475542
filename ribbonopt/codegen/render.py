"""Render the C package of a controller: pure, returns ``{file name: text}``.

:func:`ribbonopt.codegen.package.write_package` is the one place that touches the disk
(the whole folder at once).
"""

from __future__ import annotations

import hashlib
import json
from importlib import resources
from string import Template

from ribbonopt.version import __version__
from ribbonopt.codegen.config import FAULT_MASK, STATUS_BITS, RuntimeConfig
from ribbonopt.codegen.muscle_terms import muscle_terms_function
from ribbonopt.codegen.sx_emit import emit_c
from ribbonopt.io.names import emit_identifier

__all__ = ["render_package", "SOURCE_FILES"]

SOURCE_FILES = ("ribbonopt_ctrl.h", "ribbonopt_ctrl.c", "example_main.c", "ribbonopt_host.c", "Makefile", "CMakeLists.txt")
#: the bare-metal replay harness of an embedded target's package (copied as they are)
HARNESS_FILES = ("target_startup.c", "target_semihost.h", "target_replay.c")


def _template(name: str) -> Template:
    return Template(_resource(name + ".in"))


def _resource(name: str) -> str:
    return resources.files("ribbonopt.codegen").joinpath("templates", name).read_text()


def _target_subs(target) -> dict:
    from ribbonopt.codegen.firmware import ICOUNT_SHIFT

    prefix = target.compiler.removesuffix("gcc")
    return {"target_name": target.name, "target_description": target.description, "compiler": target.compiler,
            "ar": prefix + "ar", "size": prefix + "size", "arch_flags": " ".join(target.arch_flags),
            "cflags": " ".join(target.cflags), "opt": target.opt, "qemu_machine": target.qemu_machine,
            "qemu_cpu": target.qemu_cpu, "icount_shift": ICOUNT_SHIFT,
            "flash_origin": f"0x{target.flash[0]:08X}", "flash_length": f"0x{target.flash[1]:X}",
            "ram_origin": f"0x{target.ram[0]:08X}", "ram_length": f"0x{target.ram[1]:X}"}


def _target_readme(target, figures: dict | None) -> str:
    head = f"""
## Target: {target.name}

{target.description}. `make` cross-compiles the controller with `{target.compiler}`
and these flags (also in `toolchain-{target.name}.cmake` for CMake):

    {" ".join(target.cflags)}

`-Wdouble-promotion` and `-Werror`: no silent double arithmetic on a single-precision
FPU. `make replay` links the bare-metal replay harness (`target_startup.c`,
`target_replay.c`, `target.ld`); `make run` runs it in QEMU ({target.qemu_machine}) on
`replay_in.bin`, the format in `target_replay.c`.
"""
    if not figures:
        return head + "\nNo figures: the package was exported without the cross toolchain.\n"
    f = figures
    ins = f.get("instructions_per_step")
    rows = [("controller `.text` / `.data` / `.bss`", f"{f['text_bytes']} / {f['data_bytes']} / {f['bss_bytes']} B "
             f"(budget {target.text_budget} B of code)"),
            ("state `ro_state` (caller-owned)", f"{f['state_bytes']} B (budget {target.state_budget} B)"),
            ("stack of `ro_step`, static (`-fstack-usage`)", f"{f['ro_step_stack_bytes']} B along the controller's "
             f"own calls ({f['ro_step_frame_bytes']} B its own frame), plus {', '.join(f['library_callees']) or 'nothing'} "
             "from the C library"),
            ("double-precision operations in the controller's object", str(f["double_operations"]))]
    if ins:
        rows += [("stack of `ro_step`, measured in the emulator (painted stack)",
                  f"{f['measured_stack_bytes']} B (budget {target.stack_budget} B)"),
                 ("instructions per `ro_step`, in the emulator", f"{ins['mean']:.0f} on average, {ins['max']:.0f} at "
                  f"most, over {ins['steps']} steps of a design replay")]
    table = "\n".join(f"| {a} | {b} |" for a, b in rows)
    return head + f"""
Measured at export ({f['compiler']}):

| figure | value |
|---|---|
{table}
"""


#: the biquad sections after the filter head (a structure beyond today's, control/loop/filters.py):
#: each placeholder sits at the end of a line of the templates, so without sections (today's
#: structure) they are empty and the package is byte for byte what it was
_SOS_STEP = """
                ro_real yq = y; /* the biquad sections in series, each direct form II transposed */
                for (j = 0; j < RO_N_SOS; ++j) {
                    const ro_real *qb = c->sos_b[s][j];
                    const ro_real *qa = c->sos_a[s][j];
                    ro_real *w = st->sos_z[s][j];
                    const ro_real u = yq;
                    yq = qb[0] * u + w[0];
                    w[0] = qb[1] * u - qa[1] * yq + w[1];
                    w[1] = qb[2] * u - qa[2] * yq;
                }"""
_SOS_CHECK = """
        for (j = 0; j < RO_N_SOS; ++j) {
            int32_t q;
            if (!(p->sos_a[ch][j][0] == RO_R(1.0))) {
                return 0;
            }
            for (q = 0; q < 3; ++q) {
                if (!isfinite(p->sos_b[ch][j][q]) || !isfinite(p->sos_a[ch][j][q])) {
                    return 0;
                }
            }
        }"""


def _sos_subs(cfg: RuntimeConfig) -> dict:
    n = cfg.n_sos
    if n == 0:
        return dict.fromkeys(("sos_define", "sos_params", "sos_state", "sos_check", "sos_reset", "sos_step", "sos_out"), "")
    return {"sos_define": f"\n#define RO_N_SOS {n}          /* biquad sections after each channel's filter head */",
            "sos_params": "\n    ro_real sos_b[RO_N_CHANNELS][RO_N_SOS][3]; /* the sections, powers of z^-1 */"
                          "\n    ro_real sos_a[RO_N_CHANNELS][RO_N_SOS][3]; /* a[0] = 1 */",
            "sos_state": "\n    ro_real sos_z[RO_N_CHANNELS][RO_N_SOS][2];",
            "sos_check": _SOS_CHECK, "sos_reset": "\n    memset(st->sos_z, 0, sizeof st->sos_z);",
            "sos_step": _SOS_STEP, "sos_out": "q"}


def _lit(x: float) -> str:
    return f"RO_R({float(x)!r})"


def _assignments(cfg: RuntimeConfig) -> str:
    out = [f"    par->sample_time_s = {_lit(cfg.sample_time_s)};"]
    for c in range(cfg.n_channels):
        b, a, n0, w = cfg.channel(c)
        for j in range(4):
            out.append(f"    par->filter_b[{c}][{j}] = {_lit(b[j])};")
            out.append(f"    par->filter_a[{c}][{j}] = {_lit(a[j])};")
            out.append(f"    par->delay_w[{c}][{j}] = {_lit(w[j])};")
        out.append(f"    par->delay_n0[{c}] = {int(n0)};")
        for q, sec in enumerate(cfg.sections(c)):
            for j in range(3):
                out.append(f"    par->sos_b[{c}][{q}][{j}] = {_lit(sec[j])};")
                out.append(f"    par->sos_a[{c}][{q}][{j}] = {_lit(sec[3 + j])};")
        for s, v in enumerate(cfg.channel_input[c] if cfg.mixed else ()):
            out.append(f"    par->channel_input[{c}][{s}] = {_lit(v)};")
    for i, row in enumerate(cfg.gain_Ns_per_m):
        for s, g in enumerate(row):
            out.append(f"    par->gain_Ns_per_m[{i}][{s}] = {_lit(g)};")
    for i, f in enumerate(cfg.pretension_pair_N):
        out.append(f"    par->pretension_pair_N[{i}] = {_lit(f)};")
    for name in ("min_force_N", "force_rate_limit_N_per_s", "k_p_per_s", "k_i_per_s2", "kappa_rate_alpha",
                 "max_pressure_abs_Pa", "polytropic_index", "gas_RT_J_per_kg", "acceleration_limit_m_per_s2"):
        out.append(f"    par->{name} = {_lit(getattr(cfg, name))};")
    out.append(f"    par->feedforward = {1 if cfg.feedforward else 0};")
    for name in ("force_range_N", "pressure_range_abs_Pa", "contraction_range_pct"):
        lo, hi = getattr(cfg, name)
        out.append(f"    par->{name}[0] = {_lit(lo)};")
        out.append(f"    par->{name}[1] = {_lit(hi)};")
    if cfg.inertial:
        out.append(f"    par->coil_force_limit_N = {_lit(cfg.coil_force_limit_N)};")
        out.append(f"    par->force_constant_N_per_A = {_lit(cfg.force_constant_N_per_A)};")
    lim = cfg.limiter_constants
    if lim is not None:
        for name, M in (("stroke_phi", lim.phi), ("stroke_gamma", lim.gamma), ("stroke_deck_w", lim.deck_weights)):
            out += [f"    par->{name}[{i}][{j}] = {_lit(v)};" for i, row in enumerate(M) for j, v in enumerate(row)]
        for name, v in (("stroke_start_m", lim.start_m), ("stroke_inv_span_per_m", lim.inv_span_per_m),
                        ("stroke_stop_s2_per_m", lim.stop_s2_per_m), ("stroke_brake_N", lim.brake_N),
                        ("stroke_inv_brake_speed_s_per_m", lim.inv_brake_speed_s_per_m)):
            out.append(f"    par->{name} = {_lit(v)};")
    out.append(f"    par->stuck_samples = {int(cfg.stuck_samples)};")
    out.append(f"    par->settle_samples = {int(cfg.settle_samples)};")
    for s, (q, inv) in enumerate(zip(cfg.ring_quantum, cfg.ring_inv_quantum)):
        out.append(f"    par->ring_quantum[{s}] = {_lit(q)};")
        out.append(f"    par->ring_inv_quantum[{s}] = {_lit(inv)};")
    return "\n".join(out)


def _ring_words(cfg: RuntimeConfig) -> str:
    if cfg.ring_format != "q15":
        return ""
    q = ", ".join(f"{v:.4g}" for v in cfg.ring_quantum)
    moved = "an actuator's command" if cfg.inertial else "a muscle's force reference"
    return (f" in 16-bit fixed point (quantum {q} per channel, in the filter output's unit); it moves "
            f"{moved} by at most {cfg.ring_force_error_bound_N:.3g} N from a delay line of reals")


def _status_defines() -> str:
    lines = [f"#define RO_ST_{k} (1u << {v.bit_length() - 1})" for k, v in STATUS_BITS.items()]
    lines.append(f"#define RO_FAULT_MASK {FAULT_MASK}u /* the fault bits: any of them puts the controller in the safe state */")
    return "\n".join(lines)


def _readme(problem, cfg: RuntimeConfig, manifest: dict) -> str:
    sens = ", ".join(f"`acceleration[{i}]` = {s.name} at {s.position_m:g} m" for i, s in enumerate(problem.sensors))
    pairs = ", ".join(f"pair {i} = {a.name} at {a.position_m:g} m, muscles {2 * i} and {2 * i + 1}, pre-tension "
                      f"{a.pretension_N:g} N" for i, a in enumerate(problem.actuators))
    bits = "\n".join(f"| {v} | `RO_ST_{k}` |" for k, v in STATUS_BITS.items())
    c = manifest["controller"]
    return f"""# Controller for {emit_identifier(problem.name, "the problem name")}

Generated by ribbonopt {__version__}. Do not edit the C files; regenerate them with
`ribbonopt export`. `manifest.json` holds the hashes of the problem and tuning they came from.

## Build

    make            # double: libribbonopt_ctrl.a and example_main
    make float      # single precision: example_main_float (-DRIBBONOPT_USE_FLOAT)
    ./example_main sensors.csv > commands.csv

Or `add_subdirectory()` this folder in CMake and link `ribbonopt_ctrl`. Compile the
controller with `-ffp-contract=off` if the double build must match the Python twin bit
for bit (fused multiply-add changes the last digits, not the behaviour).

## Timing

Call `ro_step` once every **{cfg.sample_time_s * 1e3:g} ms**, with `in.tick` advancing by one
per call (wrap-around is fine). A tick that does not advance by one flags `MISSED_STEP`
and the controller restarts its vibration path.

## Wiring

- Inputs: {sens}; each muscle's measured tension `force_N[m]` (N), **absolute**
  pressure `pressure_abs_Pa[m]` (Pa) and contraction `contraction_pct[m]` (% of
  {problem.muscle.muscle.nominal_length_m:g} m, positive = shorter).
- Actuators: {pairs}.
- Outputs: `spool[m]` in [−1, 1] to the proportional valve of muscle m (+1 fully open
  to supply, −1 fully open to exhaust, 0 closed); `force_ref_N[m]` for logging.

Sign conventions: accelerations positive **up**, tensions positive. The designed law is
δF_pair = −K v̂(t − τ) with K = {c['gain_matrix_Ns_per_m']} N·s/m, delay {c['delay_s'] * 1e3:.2f} ms, {c['variant']} variant,
filter {c['highpass_hz']:g}–{c['lowpass_hz']:.3g} Hz.

## Safety

On a NaN, ±Inf or implausible reading (|a| > {cfg.acceleration_limit_m_per_s2:g} m/s², force outside
[{cfg.force_range_N[0]:.4g}, {cfg.force_range_N[1]:.4g}] N, pressure outside [{cfg.pressure_range_abs_Pa[0]:.6g},
{cfg.pressure_range_abs_Pa[1]:.6g}] Pa abs, contraction outside [{cfg.contraction_range_pct[0]:g}, {cfg.contraction_range_pct[1]:g}] %),
a stuck accelerometer ({cfg.stuck_samples} identical samples) or a missed step, the vibration feedback is
switched off and the muscles hold the pre-tension (a muscle whose own readings are bad
gets spool 0: the valve closes and holds its air). When the readings are sane again the
controller re-measures the accelerometer offsets for {cfg.settle_samples} samples and resumes.
Outputs are always finite; spool in [−1, 1]; force references in
[{cfg.min_force_N:g} N, F(p_max, κ)], rate limited to {cfg.force_rate_limit_N_per_s:g} N/s.

| bit value | status flag |
|---|---|
{bits}

## Memory

All state lives in one caller-owned `ro_state` ({manifest['state_bytes_double']} bytes in the double build,
{manifest['state_bytes_float']} in float); the delay line holds {cfg.ring_length} samples per sensor{_ring_words(cfg)}. No dynamic
memory, no recursion, no mutable globals: instances do not interfere.
"""


def _inertial_readme(problem, cfg: RuntimeConfig, manifest: dict) -> str:
    sens = ", ".join(f"`acceleration[{i}]` = {s.name} at {s.position_m:g} m" for i, s in enumerate(problem.sensors))
    acts = ", ".join(f"`command_N[{i}]` = {a.name} at {a.position_m:g} m" for i, a in enumerate(problem.actuators))
    c = manifest["controller"]
    return f"""# Controller for {emit_identifier(problem.name, "the problem name")}

Generated by ribbonopt {__version__} for inertial (proof-mass) actuators. Do not edit the C
files; regenerate them with `ribbonopt export`. `manifest.json` holds the hashes of the
problem and tuning they came from.

## Build

    make            # double: libribbonopt_ctrl.a and example_main
    make float      # single precision: example_main_float (-DRIBBONOPT_USE_FLOAT)
    ./example_main sensors.csv > commands.csv   # lines: tick, accelerations

## Timing and wiring

Call `ro_step` once every **{cfg.sample_time_s * 1e3:g} ms**, with `in.tick` advancing by one
per call. Inputs: {sens}. Outputs: {acts}: each actuator's coil force command in N
(positive pushes the deck up), clipped to ±{cfg.coil_force_limit_N:g} N, and `current_A[i]`,
the same divided by the force constant {cfg.force_constant_N_per_A:g} N/A, for a current amplifier.
The designed law is F = −K v̂(t − τ) with K = {c['gain_matrix_Ns_per_m']} N·s/m, delay
{c['delay_s'] * 1e3:.2f} ms, {c['variant']} variant, filter {c['highpass_hz']:g}–{c['lowpass_hz']:.3g} Hz.

## Safety

On a NaN, ±Inf or implausible acceleration (|a| > {cfg.acceleration_limit_m_per_s2:g} m/s²), a stuck
accelerometer ({cfg.stuck_samples} identical samples) or a missed step, the feedback is switched
off (command 0); when the readings are sane again the controller re-measures the offsets for
{cfg.settle_samples} samples and resumes. The command never exceeds the coil's limit
(`FORCE_LIMITED` when it was clipped). {_limiter_words(cfg)}

## Memory

All state lives in one caller-owned `ro_state` ({manifest['state_bytes_double']} bytes in the double
build, {manifest['state_bytes_float']} in float); the delay line holds {cfg.ring_length} samples per
channel{_ring_words(cfg)}. No dynamic memory, no recursion, no mutable globals.
"""


def _limiter_words(cfg: RuntimeConfig) -> str:
    lim = cfg.limiter_constants
    if lim is None:
        return ("There is no stroke limiter in this package (`[actuator] stroke_limiter = false`): keeping "
                "the mass off its end stops is the design's (docs/modal-bridge.md).")
    return (f"The stroke limiter observes each proof mass from the command and the deck's acceleration "
            f"(`stroke_estimate_m[i]`, its predicted peak travel) and above {1e3 * lim.start_m:.4g} mm blends "
            f"the command into a {lim.brake_N:.4g} N brake against the mass's outward flight, the brake alone "
            f"from {1e3 * lim.end_m:.4g} mm on (`STROKE_LIMITED`); below the start the command is the "
            "designed law's, untouched (docs/modal-bridge.md, \"The stroke limiter\").")


def render_package(problem, cfg: RuntimeConfig, manifest: dict, target=None) -> dict[str, str]:
    """All files of the package, manifest.json included (its hashes cover the others);
    ``target`` (:mod:`ribbonopt.codegen.targets`, default the host) adds its Makefile,
    CMake toolchain file and replay harness, and the README what the manifest says was
    measured on it (``target.figures``)."""
    subs = {"problem_name": emit_identifier(problem.name, "the problem name"), "version": __version__, "sample_time_s": repr(cfg.sample_time_s),
            "n_sensors": cfg.n_sensors, "n_pairs": cfg.n_pairs, "n_muscles": cfg.n_muscles,
            "ring_length": cfg.ring_length, "ring_q15": 1 if cfg.ring_format == "q15" else 0,
            "n_channels": cfg.n_channels, "channel_mix": 1 if cfg.mixed else 0,
            "channel_words": (f"one per target mode ({', '.join(str(m) for m in manifest['controller']['target_modes'])})"
                              if cfg.mixed else "one per sensor"),
            "status_defines": _status_defines(),
            "sensor_names": ", ".join(emit_identifier(s.name, "a sensor name") for s in problem.sensors) or "(none)",
            "pair_names": ", ".join(emit_identifier(a.name, "an actuator name") for a in problem.actuators) or "(none)",
            "muscle_terms": "" if cfg.inertial else emit_c(muscle_terms_function(problem.muscle), "ro_muscle_terms"),
            "inertial": 1 if cfg.inertial else 0, "stroke_limiter": 1 if cfg.stroke_limiter else 0,
            "stroke_hist": cfg.stroke_lag_samples + 1,
            "param_assignments": _assignments(cfg), **_sos_subs(cfg)}
    files = {name: _template(name).substitute(subs) for name in SOURCE_FILES}
    readme = _inertial_readme(problem, cfg, manifest) if cfg.inertial else _readme(problem, cfg, manifest)
    if target is not None and target.embedded:
        subs.update(_target_subs(target))
        files["Makefile"] = _template("Makefile.target").substitute(subs)
        files[f"toolchain-{target.name}.cmake"] = _template("toolchain.cmake").substitute(subs)
        files["target.ld"] = _template("target.ld").substitute(subs)
        for name in HARNESS_FILES:
            files[name] = _resource(name)
        readme += _target_readme(target, (manifest.get("target") or {}).get("figures"))
    files["README.md"] = readme
    manifest = {**manifest, "files": {k: hashlib.sha256(v.encode()).hexdigest() for k, v in sorted(files.items())}}
    files["manifest.json"] = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    return files
