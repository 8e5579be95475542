"""The ``[tuning]`` table of a problem file: bounds, scenario space, declared
uncertainty, and the checks that relate them to the bridge and to each other."""

from __future__ import annotations

from ribbonopt.problem.limits import BRIDGE_LIMITS, LIMITS, default_of as _d, kinds_of as _kinds, pair as _pair
from ribbonopt.problem.reader import TableReader
from ribbonopt.problem.schema import TuningSpec

__all__ = ["read_tuning"]


def read_tuning(r: TableReader, problem_actuators, problem_sensors, bridge) -> TuningSpec:
    acts = [a.name for a in problem_actuators]
    sens = [s.name for s in problem_sensors]
    act = r.raw("actuator", None)
    if act is not None:
        r.string("actuator", choices=tuple(acts))
    sen = r.raw("sensor", None)
    if sen is not None:
        r.string("sensor", choices=tuple(sens))
    margin = r.raw("other_mode_margin_percent", None)
    targets, weights, tfloors = _targets(r)
    spec = TuningSpec(
        variant=r.string("variant", _d(TuningSpec, "variant"), choices=_kinds(TuningSpec, "variant")),
        objective=r.string("objective", _d(TuningSpec, "objective"), choices=_kinds(TuningSpec, "objective")),
        loop=r.string("loop", _d(TuningSpec, "loop"), choices=_kinds(TuningSpec, "loop")),
        actuator=act, sensor=sen,
        sample_time_s=r.number("sample_time_s", _d(TuningSpec, "sample_time_s"), positive=True, maximum=0.05),
        highpass_hz=r.number("highpass_hz", _d(TuningSpec, "highpass_hz"), positive=True, maximum=LIMITS["filter_hz"]),
        gain_bounds_Ns_per_m=_pair(r, "gain_bounds_Ns_per_m", _d(TuningSpec, "gain_bounds_Ns_per_m"), minimum=0.0, maximum=LIMITS["gain_Ns_per_m"]),
        delay_bounds_s=_pair(r, "delay_bounds_s", _d(TuningSpec, "delay_bounds_s"), minimum=0.0, maximum=2.0),
        lowpass_bounds_hz=_pair(r, "lowpass_bounds_hz", _d(TuningSpec, "lowpass_bounds_hz"), positive=True, maximum=LIMITS["filter_hz"]),
        structure=_structures(r, per_channel=targets != (1,)),
        min_other_damping=r.number("min_other_damping_percent", _d(TuningSpec, "min_other_damping", 100), minimum=0.0, maximum=100.0) / 100,
        other_mode_margin=None if margin is None else r.number("other_mode_margin_percent", minimum=0.0, maximum=100.0) / 100,
        design_acceleration_m_per_s2=r.number("design_acceleration_m_per_s2", _d(TuningSpec, "design_acceleration_m_per_s2"), positive=True, maximum=100.0),
        max_pedestrians=r.integer("max_pedestrians", _d(TuningSpec, "max_pedestrians"), minimum=0, maximum=LIMITS["pedestrians"]),
        pedestrian_mass_range_kg=_pair(r, "pedestrian_mass_range_kg", _d(TuningSpec, "pedestrian_mass_range_kg"), positive=True, maximum=LIMITS["pedestrian_kg"]),
        max_crowd_density_per_m2=r.number("max_crowd_density_per_m2", _d(TuningSpec, "max_crowd_density_per_m2"), positive=True, maximum=10.0),
        random_scenarios=r.integer("random_scenarios", _d(TuningSpec, "random_scenarios"), minimum=0, maximum=LIMITS["scenarios"]),
        heldout_scenarios=r.integer("heldout_scenarios", _d(TuningSpec, "heldout_scenarios"), minimum=0, maximum=LIMITS["scenarios"]),
        adversarial_rounds=r.integer("adversarial_rounds", _d(TuningSpec, "adversarial_rounds"), minimum=0, maximum=100),
        adversarial_samples=r.integer("adversarial_samples", _d(TuningSpec, "adversarial_samples"), minimum=1, maximum=LIMITS["scenarios"]),
        adversarial_tolerance=r.number("adversarial_tolerance_percent", _d(TuningSpec, "adversarial_tolerance", 100), positive=True, maximum=10.0) / 100,
        seed=r.integer("seed", _d(TuningSpec, "seed"), minimum=0, maximum=LIMITS["seed"]),
        # a muscle loop misjudged by more than 0.1 s, or a gain off by more than 3×, is another design
        extra_loop_delay_s=tuple(v / 1000 for v in _pair(r, "extra_loop_delay_ms", (0.0, 0.0), minimum=-100.0,
                                                         maximum=100.0)),
        actuator_gain_range=_pair(r, "actuator_gain_range", _d(TuningSpec, "actuator_gain_range"), minimum=0.3,
                                  maximum=3.0),
        prestress_range_N=_pair(r, "prestress_range_N", (0, 0), positive=True, maximum=BRIDGE_LIMITS["prestress_N"])
        if r.has("prestress_range_N") else None,
        bearing_stiffness_range_N_per_m=_pair(r, "bearing_stiffness_range_N_per_m", (0, 0), positive=True,
                                              maximum=BRIDGE_LIMITS["bearing_stiffness_N_per_m"])
        if r.has("bearing_stiffness_range_N_per_m") else None,
        # a deck heavier or lighter than modelled by more than 2×, a force loop slower or
        # faster by more than 5×, or jitter of a fifth of the loop's delay budget, is another bridge
        mass_scale_range=_pair(r, "mass_scale_range", _d(TuningSpec, "mass_scale_range"), minimum=0.5, maximum=2.0),
        force_loop_time_scale=_pair(r, "force_loop_time_scale", _d(TuningSpec, "force_loop_time_scale"),
                                    minimum=0.2, maximum=5.0),
        sample_jitter_s=r.number("sample_jitter_ms", _d(TuningSpec, "sample_jitter_s", 1000), minimum=0.0, maximum=20.0) / 1000,
        # a goal beyond the margins' scans (control/checks/margins.py: +60 ms, gain × 10) could not be checked
        min_delay_margin_s=r.number("min_delay_margin_ms", _d(TuningSpec, "min_delay_margin_s", 1000), minimum=0.0,
                                    maximum=60.0) / 1000,
        min_gain_margin=r.number("min_gain_margin", _d(TuningSpec, "min_gain_margin"), minimum=1.0, maximum=10.0),
        target_modes=targets, target_mode_weights=weights, target_mode_floors=tfloors,
        shared_delay=_flag(r, "shared_delay", _d(TuningSpec, "shared_delay")),
        pareto_points=r.integer("pareto_points", _d(TuningSpec, "pareto_points"), minimum=0, maximum=50),
    )
    if spec.multimode and spec.loop != "single":
        raise r.error("loop", f"value {spec.loop!r}: with target_modes = {list(targets)} every pair and sensor is "
                              "used, one channel per mode; leave loop out (or 'single')")
    if spec.multimode and (spec.structure == ("auto",) or len(spec.structure) not in (1, len(targets))):
        raise r.error("structure", f"value {list(spec.structure)}: with target_modes = {list(targets)} write one "
                                   f"structure for every channel or a list of {len(targets)}, one per target mode in "
                                   "their order (the multivariable tuning does not search among structures)")
    if spec.multimode and spec.plant_uncertain:
        key = next(k for k, on in (("prestress_range_N", spec.prestress_range_N is not None),
                                   ("bearing_stiffness_range_N_per_m", spec.bearing_stiffness_range_N_per_m is not None),
                                   ("mass_scale_range", spec.mass_scale_range != (1.0, 1.0)),
                                   ("force_loop_time_scale", spec.force_loop_time_scale != (1.0, 1.0)),
                                   ("sample_jitter_ms", spec.sample_jitter_s > 0)) if on)
        raise r.error(key, f"with target_modes = {list(targets)}: the multivariable tuning takes the declared loop "
                           "box (extra_loop_delay_ms, actuator_gain_range) but not yet the plant's uncertainty "
                           "(prestress_range_N, bearing_stiffness_range_N_per_m, mass_scale_range, "
                           "force_loop_time_scale, sample_jitter_ms); tune for mode 1 alone, or remove it")
    if spec.multimode and spec.margin_goal:
        raise r.error("min_delay_margin_ms" if spec.min_delay_margin_s > 0 else "min_gain_margin",
                      f"with target_modes = {list(targets)}: the multivariable tuning does not yet take a margin "
                      "goal; tune for mode 1 alone, or remove it")
    lo, hi = spec.pedestrian_mass_range_kg
    if lo > hi:
        raise r.error("pedestrian_mass_range_kg", f"value {[lo, hi]} must be [lighter, heavier]")
    dlo, dhi = spec.extra_loop_delay_s
    if not dlo <= 0 <= dhi:
        raise r.error("extra_loop_delay_ms", f"value {[1e3 * dlo, 1e3 * dhi]} must be [less ≤ 0, more ≥ 0] ms "
                                             "around the modelled loop")
    glo, ghi = spec.actuator_gain_range
    if not glo <= 1 <= ghi:
        raise r.error("actuator_gain_range", f"value {[glo, ghi]} must be [low ≤ 1, high ≥ 1] around the modelled gain")
    if bridge.kind != "plate_chain":
        for key in ("prestress_range_N", "bearing_stiffness_range_N_per_m", "mass_scale_range"):
            if r.has(key):
                raise r.error(key, f"a bridge of kind {bridge.kind!r} has no prestress, bearings or plate masses to "
                                   "vary; declare the loop's uncertainty (extra_loop_delay_ms, actuator_gain_range)")
    for key, rng, nominal, what in () if bridge.kind != "plate_chain" else (
            ("prestress_range_N", spec.prestress_range_N, bridge.prestress_N, "[bridge] prestress_N"),
            ("bearing_stiffness_range_N_per_m", spec.bearing_stiffness_range_N_per_m, bridge.bearing_stiffness_N_per_m,
             "the bearing stiffness of [bridge]"),
            ("mass_scale_range", spec.mass_scale_range, 1.0, "the modelled mass (1)"),
            ("force_loop_time_scale", spec.force_loop_time_scale, 1.0, "the fitted force loop (1)")):
        if rng is not None and not (rng[0] <= nominal * (1 + 1e-9) and nominal <= rng[1] * (1 + 1e-9)):
            raise r.error(key, f"value {list(rng)} must be [low, high] around {what} = {nominal:g}")
    if spec.sample_jitter_s >= spec.sample_time_s / 2:
        raise r.error("sample_jitter_ms", f"value {1e3 * spec.sample_jitter_s:g} ms must be below half the sample time "
                                          f"({1e3 * spec.sample_time_s / 2:g} ms): more is a missed sample, declare it "
                                          "in extra_loop_delay_ms")
    r.finish()
    return spec


def _structures(r: TableReader, per_channel: bool = False) -> tuple[str, ...]:
    """``structure``: a structure string, a list of them, or "auto" (kept as ("auto",)); with
    several target modes (``per_channel``) a list names each channel's and may repeat one.
    The strings' grammar is the tuner's (control/loop/filters.py, a layer above): it
    checks them, naming this key, before any work."""
    v = r.raw("structure", "first_order")
    items = [v] if isinstance(v, str) else v
    if not isinstance(items, list) or not items or not all(isinstance(x, str) for x in items):
        raise r.error("structure", f"expected a structure string, a non-empty list of them or 'auto', got {v!r}")
    if not per_channel and len(set(items)) != len(items):
        raise r.error("structure", f"value {items!r} names a structure twice")
    return tuple(items)


def _flag(r: TableReader, key: str, default: bool) -> bool:
    v = r.raw(key, default)
    if not isinstance(v, bool):
        raise r.error(key, f"value {v!r} must be true or false")
    return v


def _targets(r: TableReader):
    """target_modes (distinct mode numbers ≥ 1, mode 1 alone by default) and the optional
    per-mode weights and floors, one per target mode."""
    modes = r.raw("target_modes", [1])
    if (not isinstance(modes, list) or not modes or len(set(map(repr, modes))) != len(modes)
            or any(isinstance(m, bool) or not isinstance(m, int) or m < 1 for m in modes)):
        raise r.error("target_modes", f"value {modes!r} must be a list of distinct mode numbers ≥ 1, e.g. [1, 2, 3]")
    if len(modes) > 6:
        raise r.error("target_modes", f"value {modes!r}: at most 6 target modes")
    n = len(modes)
    weights = r.numbers("target_mode_weights", length=n, positive=True, maximum=100.0) \
        if r.has("target_mode_weights") else None
    floors = tuple(f / 100 for f in r.numbers("target_mode_floors_percent", length=n, minimum=0.0, maximum=50.0)) \
        if r.has("target_mode_floors_percent") else None
    return tuple(modes), weights, floors
