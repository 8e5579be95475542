"""Load and validate a problem file (TOML) into a frozen :class:`Problem`.

All checks live here; the stages downstream trust what they get.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from ribbonopt.actuator.force_control import ForceControlSpec
from ribbonopt.actuator.families import FAMILIES as FORCE_MAP_FAMILIES
from ribbonopt.actuator.pneumatics import MuscleSpec
from ribbonopt.codes import DESIGN_CODES, option_keys
from ribbonopt.errors import ProblemError
from ribbonopt.io.names import check_identifier, check_plain_name
from ribbonopt.io.read import read_user_text
from ribbonopt.problem.limits import LIMITS, MUSCLE_LIMITS, default_of as _d, kinds_of as _kinds
from ribbonopt.actuator.inertial import InertialActuatorSpec
from ribbonopt.problem.inertial_reader import read_inertial
from ribbonopt.problem.modal_reader import read_modal_bridge
from ribbonopt.problem.plate_chain_reader import read_plate_chain
from ribbonopt.problem.reader import TableReader
from ribbonopt.problem.tuning_reader import read_tuning as _tuning
from ribbonopt.problem.schema import (
    ActuatorSpec,
    StudySpec,
    BridgeSpec,
    ModalBridgeSpec,
    DampingSpec,
    FrequencyMeasurement,
    HandrailSpec,
    MuscleSetup,
    IDENTIFICATION_METHODS,
    IDENTIFICATION_KINDS,
    MODAL_FREQUENCIES,
    IdentificationSpec,
    ManualController,
    RuntimeSpec,
    SimulationSpec,
    TuningSpec,
    PedestrianScenario,
    Problem,
    SensorSpec,
)

__all__ = ["load_problem", "parse_problem"]


def load_problem(path: str | Path) -> Problem:
    """Read and validate ``path``; raises :class:`ProblemError` on any bad input."""
    path = Path(path)
    text = read_user_text(path, "problem file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"not valid TOML: {exc}", file=str(path)) from None
    problem = parse_problem(data, file=str(path), default_name=path.stem)
    from ribbonopt.problem.plausibility import warn_implausible

    warn_implausible(problem)  # a unit slip loads, but is named (a file a person wrote)
    return problem


def _bridge(r: TableReader) -> BridgeSpec | ModalBridgeSpec:
    """``[bridge]`` by its kind (:data:`BRIDGE_READERS`)."""
    kind = r.string("kind", "plate_chain", choices=tuple(BRIDGE_READERS))
    return BRIDGE_READERS[kind](r)


#: ``[bridge] kind`` → its reader (docs/modal-bridge.md); the plate chain is the default.
BRIDGE_READERS = {"plate_chain": read_plate_chain, "modal": read_modal_bridge}


def _muscle_pairs(r: TableReader) -> None:
    """Muscle pairs take their keys from [muscle] and [force_control]: none here."""
    r.finish()
    return None


#: ``[actuator] kind`` → its reader: the spec of the problem's actuators, None for muscle pairs.
ACTUATOR_READERS = {"muscle_pair": _muscle_pairs, "inertial": read_inertial}


def _actuator_kind(r: TableReader, bridge) -> InertialActuatorSpec | None:
    """``[actuator]``: ``muscle_pair`` ([muscle]; the plate chain's default) or ``inertial``
    (its keys here; a modal bridge's default)."""
    kind = r.string("kind", "muscle_pair" if bridge.kind == "plate_chain" else "inertial",
                    choices=tuple(ACTUATOR_READERS))
    if kind == "inertial" and bridge.kind == "plate_chain":
        raise r.error("kind", "inertial actuators act as point forces on a modal bridge ([bridge] kind = 'modal'); "
                              "the plate chain's actuators are muscle pairs along the handrail")
    return ACTUATOR_READERS[kind](r)


def _damping(r: TableReader, bridge) -> DampingSpec:
    n_modes = bridge.mode_count
    if bridge.kind == "modal":  # each mode's damping is in its table entry
        for key in ("model", "ratios_percent", "rayleigh_modes"):
            if r.has(key):
                raise r.error(key, "a modal bridge's damping is each mode's damping_percent in [[bridge.modes]]")
        spec = DampingSpec(model="modal", ratios=tuple(m.damping_ratio for m in bridge.modes),
                           rayleigh_modes=(1, 2) if n_modes > 1 else (1, 1),
                           pedestrians=r.string("pedestrians", _d(DampingSpec, "pedestrians"),
                                                choices=_kinds(DampingSpec, "pedestrians")),
                           source=r.string("source", bridge.source))
        r.finish()
        return spec
    model = r.string("model", _d(DampingSpec, "model"), choices=_kinds(DampingSpec, "model"))
    ratios = tuple(x / 100 for x in r.numbers("ratios_percent", [], minimum=0.0, maximum=100.0))
    modes = r.numbers("rayleigh_modes", _d(DampingSpec, "rayleigh_modes"), length=2)
    if any(m != int(m) or not (1 <= m <= n_modes) for m in modes) or modes[0] == modes[1]:
        raise r.error("rayleigh_modes", f"value {list(modes)} must be two different mode numbers 1..{n_modes}")
    if model == "rayleigh" and len(ratios) < max(modes):
        raise r.error("ratios_percent", f"Rayleigh damping needs ratios for modes {int(modes[0])} and {int(modes[1])}")
    spec = DampingSpec(model=model, ratios=ratios, rayleigh_modes=(int(modes[0]), int(modes[1])),
                       pedestrians=r.string("pedestrians", _d(DampingSpec, "pedestrians"),
                                            choices=_kinds(DampingSpec, "pedestrians")),
                       source=r.string("source", _d(DampingSpec, "source")))
    r.finish()
    return spec


def _handrail(r: TableReader) -> HandrailSpec:
    spec = HandrailSpec(
        height_m=r.number("height_m", _d(HandrailSpec, "height_m"), positive=True, maximum=LIMITS["handrail.height_m"]),
        post_fractions=r.numbers("post_fractions", _d(HandrailSpec, "post_fractions"), minimum=0.0, maximum=1.0),
    )
    if not spec.post_fractions or list(spec.post_fractions) != sorted(set(spec.post_fractions)):
        raise r.error("post_fractions", f"value {list(spec.post_fractions)} must be a non-empty increasing list in [0, 1]")
    r.finish()
    return spec


def _muscle(r: TableReader, rc: TableReader) -> MuscleSetup:
    from dataclasses import fields

    from ribbonopt.actuator.data import published_sarosi_dmsp20

    family = r.string("family", "sarosi", choices=tuple(FORCE_MAP_FAMILIES))
    if r.has("coefficients"):
        c = r.sub("coefficients")
        fam = FORCE_MAP_FAMILIES[family]
        fm = fam.map_class(*(c.number(k, positive=fam.positive_coefficients) for k in fam.coefficient_keys))
        c.finish()
        source = r.string("source", f"{r.file}")
    elif family == "sarosi":
        fm, source = published_sarosi_dmsp20(), r.string("source", "published Sárosi DMSP-20 coefficients")
    else:
        keys = ", ".join(FORCE_MAP_FAMILIES[family].coefficient_keys)
        raise r.error("coefficients", f"the {family} family needs coefficients {keys} (fit them with 'ribbonopt actuator fit')")
    kw = {}
    for f in fields(MuscleSpec):
        if r.has(f.name):
            lim = {"minimum": 0.0} if f.name == "braid_angle_deg" else {"positive": True}
            kw[f.name] = r.number(f.name, **lim, maximum=MUSCLE_LIMITS[f.name])
        else:
            r.raw(f.name, None)
    muscle = MuscleSpec(**kw)
    if not 0 < muscle.braid_angle_deg < 54.7:
        raise r.error("braid_angle_deg", f"value {muscle.braid_angle_deg:g} must lie in (0, 54.7)°: a braided muscle contracts only below the neutral angle")
    if muscle.supply_pressure_bar < muscle.max_pressure_bar:
        raise r.error("supply_pressure_bar", f"value {muscle.supply_pressure_bar:g} bar is below max_pressure_bar {muscle.max_pressure_bar:g} bar")
    kappa0 = r.number("operating_contraction_pct", _d(MuscleSetup, "operating_contraction_pct"), minimum=0.0, maximum=35.0)
    fmax = float(fm.force(muscle.max_pressure_bar, kappa0))
    if fmax <= 0:
        raise r.error("operating_contraction_pct", f"value {kappa0:g} % is beyond the muscle's reach at {muscle.max_pressure_bar:g} bar (no force)")
    r.finish()
    control = ForceControlSpec(
        sample_time_s=rc.number("sample_time_s", _d(ForceControlSpec, "sample_time_s"), positive=True, maximum=0.1),
        bandwidth_hz=rc.number("bandwidth_hz", _d(ForceControlSpec, "bandwidth_hz"), positive=True, maximum=LIMITS["force_control.bandwidth_hz"]),
        integral_time_s=rc.number("integral_time_s", _d(ForceControlSpec, "integral_time_s"), positive=True, maximum=100.0),
        feedforward=bool(rc.raw("feedforward", _d(ForceControlSpec, "feedforward"))),
        min_force_N=rc.number("min_force_N", _d(ForceControlSpec, "min_force_N"), minimum=0.0, maximum=LIMITS["force_N"]),
    )
    if not isinstance(rc.raw("feedforward", _d(ForceControlSpec, "feedforward")), bool):
        raise rc.error("feedforward", "expected true or false")
    rc.finish()
    return MuscleSetup(fm, muscle, control, kappa0, source)


def _runtime(r: TableReader, tuning: TuningSpec) -> RuntimeSpec:
    spec = RuntimeSpec(
        acceleration_limit_m_per_s2=r.number("acceleration_limit_m_per_s2", _d(RuntimeSpec, "acceleration_limit_m_per_s2"), positive=True, maximum=1000.0),
        stuck_samples=r.integer("stuck_samples", _d(RuntimeSpec, "stuck_samples"), minimum=2, maximum=LIMITS["samples"]),
        settle_samples=r.integer("settle_samples", _d(RuntimeSpec, "settle_samples"), minimum=1, maximum=LIMITS["samples"]),
        force_rate_limit_N_per_s=r.number("force_rate_limit_N_per_s", _d(RuntimeSpec, "force_rate_limit_N_per_s"), positive=True, maximum=1e8),
        kappa_rate_filter_hz=r.number("kappa_rate_filter_hz", _d(RuntimeSpec, "kappa_rate_filter_hz"), positive=True, maximum=LIMITS["filter_hz"]),
        max_delay_s=r.number("max_delay_s", _d(RuntimeSpec, "max_delay_s"), minimum=0.0, maximum=2.0),
        max_force_margin=r.number("max_force_margin", _d(RuntimeSpec, "max_force_margin"), minimum=1.0, maximum=10.0),
    )
    if spec.max_delay_s is not None and spec.max_delay_s < tuning.delay_bounds_s[1]:
        raise r.error("max_delay_s", f"value {spec.max_delay_s:g} s is below the tuning's delay bound "
                      f"{tuning.delay_bounds_s[1]:g} s; the delay line must hold every delay the tuner may choose")
    nyq = 0.5 / tuning.sample_time_s
    if spec.kappa_rate_filter_hz >= nyq:
        raise r.error("kappa_rate_filter_hz", f"value {spec.kappa_rate_filter_hz:g} Hz is not below the Nyquist frequency {nyq:g} Hz")
    r.finish()
    return spec


def _controller(r: TableReader, acts, sens) -> ManualController | None:
    if not r.table:
        return None
    act, sen = r.raw("actuator", None), r.raw("sensor", None)
    if act is not None:
        r.string("actuator", choices=tuple(a.name for a in acts))
    if sen is not None:
        r.string("sensor", choices=tuple(s.name for s in sens))
    spec = ManualController(
        gain_Ns_per_m=r.number("gain_Ns_per_m", minimum=0.0, maximum=LIMITS["gain_Ns_per_m"]),
        delay_s=r.number("delay_s", minimum=0.0, maximum=2.0),
        variant=r.string("variant", _d(ManualController, "variant"), choices=_kinds(ManualController, "variant")),
        highpass_hz=r.number("highpass_hz", _d(ManualController, "highpass_hz"), positive=True, maximum=LIMITS["filter_hz"]),
        lowpass_hz=r.number("lowpass_hz", _d(ManualController, "lowpass_hz"), positive=True, maximum=LIMITS["filter_hz"]),
        sign=r.number("sign", _d(ManualController, "sign")),
        structure=r.string("structure", _d(ManualController, "structure")),
        actuator=act, sensor=sen,
    )
    if spec.sign not in (-1.0, 1.0):
        raise r.error("sign", f"value {spec.sign:g} must be 1 or -1")
    if spec.highpass_hz >= spec.lowpass_hz:
        raise r.error("lowpass_hz", f"value {spec.lowpass_hz:g} Hz must exceed highpass_hz {spec.highpass_hz:g} Hz")
    r.finish()
    return spec


def _identification(r: TableReader, configs: list[str]) -> IdentificationSpec:
    from ribbonopt.geometry.parameters import PARAMETER_NAMES

    conf = r.raw("configuration", None)
    if conf is not None:
        r.string("configuration", choices=tuple(configs) or ("(no measurements given)",))
    fit = r.raw("fit", _d(IdentificationSpec, "fit"))
    if not isinstance(fit, list) or not fit or any(not isinstance(x, str) or x not in PARAMETER_NAMES for x in fit):
        raise r.error("fit", f"value {fit!r} must be a non-empty list of {', '.join(PARAMETER_NAMES)}")
    modes = r.raw("modes", None)
    if modes is not None and (not isinstance(modes, list) or not modes
                              or any(isinstance(m, bool) or not isinstance(m, int) or m < 1 for m in modes)):
        raise r.error("modes", f"value {modes!r} must be a list of mode numbers ≥ 1")
    types = r.raw("mode_types", None)
    if types is not None and (not isinstance(types, list) or any(t not in ("symmetric", "antisymmetric") for t in types)):
        raise r.error("mode_types", f"value {types!r} must list 'symmetric' or 'antisymmetric' per measured mode")
    if r.has("max_frequency_hz"):
        raise r.error("max_frequency_hz", "replaced by band_hz = [low, high] (Hz): the band records are searched in")
    band = r.numbers("band_hz", _d(IdentificationSpec, "band_hz"), length=2, positive=True, maximum=1e5)
    if not band[0] < band[1]:
        raise r.error("band_hz", f"value {list(band)} must be [low, high] with low < high")
    cp = r.sub("channel_positions_m")
    positions = tuple((name, cp.number(name, minimum=0.0, maximum=1e4)) for name in list(cp.table))
    cp.finish()
    dmodes = r.raw("damping_modes", None)
    if dmodes is not None and (not isinstance(dmodes, list) or not dmodes
                               or any(isinstance(m, bool) or not isinstance(m, int) or m < 1 for m in dmodes)):
        raise r.error("damping_modes", f"value {dmodes!r} must be a list of mode numbers ≥ 1")
    pr = r.sub("priors")
    priors = []
    for name in PARAMETER_NAMES:  # a Gaussian about the problem's value, sd relative to it
        one = pr.sub(name)
        sd = one.number("sd_percent", round(100 * dict(_d(IdentificationSpec, "prior_sd"))[name], 9), positive=True,
                        maximum=1000.0)
        one.finish()
        priors.append((name, sd / 100))
    pr.finish()
    fsd = r.number("frequency_sd_percent", round(100 * _d(IdentificationSpec, "frequency_sd"), 9), positive=True,
                   maximum=50.0)
    resample = r.raw("resample", _d(IdentificationSpec, "resample"))
    if not isinstance(resample, bool):
        raise r.error("resample", f"value {resample!r} must be true or false")
    spec = IdentificationSpec(
        resample=resample,
        configuration=conf, fit=tuple(fit), modes=None if modes is None else tuple(modes),
        prior_sd=tuple(priors), frequency_sd=fsd / 100,
        mode_types=None if types is None else tuple(types),
        band_hz=(band[0], band[1]),
        method=r.string("method", _d(IdentificationSpec, "method"), choices=IDENTIFICATION_METHODS),
        kind=r.string("kind", _d(IdentificationSpec, "kind"), choices=IDENTIFICATION_KINDS),
        mains_hz=r.number("mains_hz", _d(IdentificationSpec, "mains_hz"), positive=True, maximum=1000.0),
        pairing_tolerance=r.number("pairing_tolerance", _d(IdentificationSpec, "pairing_tolerance"), positive=True, maximum=1.0),
        pairing_tolerance_with_shape=r.number("pairing_tolerance_with_shape", _d(IdentificationSpec, "pairing_tolerance_with_shape"), positive=True, maximum=1.0),
        min_mac=r.number("min_mac", _d(IdentificationSpec, "min_mac"), minimum=0.0, maximum=1.0),
        channel_positions_m=positions,
        damping_modes=None if dmodes is None else tuple(dmodes),
        modal_frequencies=r.string("modal_frequencies", _d(IdentificationSpec, "modal_frequencies"),
                                   choices=MODAL_FREQUENCIES),
    )
    r.finish()
    return spec


def _code_options(r: TableReader) -> dict:
    """The options every registered design code reads (ribbonopt.codes), whichever code is chosen."""
    out = {}
    for key, opt in option_keys().items():
        if opt.choices:
            out[key] = r.string(key, _d(SimulationSpec, key), choices=opt.choices)
        else:
            out[key] = r.numbers(key, list(_d(SimulationSpec, key)), length=opt.length, positive=True,
                                 maximum=opt.maximum)
    return out


def _simulation(r: TableReader) -> SimulationSpec:

    spec = SimulationSpec(
        deck_width_m=r.number("deck_width_m", _d(SimulationSpec, "deck_width_m"), positive=True, maximum=20.0),
        sensor_noise_m_per_s2=r.number("sensor_noise_m_per_s2", _d(SimulationSpec, "sensor_noise_m_per_s2"), minimum=0.0, maximum=1.0),
        pedestrian_mass_kg=r.number("pedestrian_mass_kg", _d(SimulationSpec, "pedestrian_mass_kg"), minimum=20.0, maximum=200.0),
        duration_s=r.number("duration_s", _d(SimulationSpec, "duration_s"), positive=True, maximum=3600.0),
        seed=r.integer("seed", _d(SimulationSpec, "seed"), minimum=0, maximum=LIMITS["seed"]),
        design_code=r.string("design_code", _d(SimulationSpec, "design_code"), choices=tuple(DESIGN_CODES)),
        **_code_options(r),
    )
    r.finish()
    return spec


def _study(r: TableReader, simulation: SimulationSpec) -> StudySpec:
    goal = r.raw("comfort_goal", None)
    if goal is not None:
        code = simulation.design_code
        classes = tuple(n for n, _ in DESIGN_CODES[code].goal_classes)
        if isinstance(goal, str):
            if goal not in classes:
                allowed = (f"a class of {code} ({', '.join(classes)}) or " if classes else "") + "a peak limit in m/s²"
                raise r.error("comfort_goal", f"value {goal!r} is not a goal under design_code {code!r}; allowed: "
                                              f"{allowed}")
        else:
            goal = r.number("comfort_goal", positive=True, maximum=10.0)
    spec = StudySpec(comfort_goal=goal)
    r.finish()
    return spec


def _within_deck(r: TableReader, name: str, value: float, length: float) -> float:
    if not (0.0 <= value <= length):
        raise r.error(name, f"value {value:g} m is off the deck; allowed 0 to {length:.4g} m")
    return value


def _identifier(r: TableReader, key: str) -> str:
    v = r.string(key)
    if (why := check_identifier(v)) is not None:
        raise r.error(key, why)
    return v


def _plain(r: TableReader, key: str) -> str:
    v = r.string(key)
    if (why := check_plain_name(v)) is not None:
        raise r.error(key, why)
    return v


def _names_unique(items, file: str, key: str) -> None:
    seen = set()  # one pass: list.count per name took 13.5 s for 30 000 scenarios
    for i in items:
        if i.name in seen:
            raise ProblemError(f"name {i.name!r} is used twice; names must be unique", file=file, key=key)
        seen.add(i.name)


def parse_problem(data: dict, *, file: str = "<problem>", default_name: str = "problem") -> Problem:
    """Validate a parsed TOML document (see ``docs/problem-format.md``)."""
    top = TableReader(data, file, "")
    name = top.string("name", default_name)
    if (why := check_plain_name(name)) is not None:
        raise top.error("name", why)
    bridge = _bridge(top.sub("bridge", default_empty=False))
    L = bridge.length_m
    inertial = _actuator_kind(top.sub("actuator"), bridge)
    damping = _damping(top.sub("damping"), bridge)
    handrail = _handrail(top.sub("handrail"))

    actuators = []
    for r in top.tables("actuators"):
        anchors = r.raw("anchors_m", None)
        if anchors is not None:
            anchors = r.numbers("anchors_m", length=2)
            for a in anchors:
                _within_deck(r, "anchors_m", a, L)
        act = ActuatorSpec(
            name=_identifier(r, "name"),
            position_m=_within_deck(r, "position_m", r.number("position_m"), L),
            transmission=r.string("transmission", _d(ActuatorSpec, "transmission"), choices=_kinds(ActuatorSpec, "transmission")),
            anchors_m=anchors,
            pretension_N=r.number("pretension_N", _d(ActuatorSpec, "pretension_N"), minimum=0.0, maximum=LIMITS["force_N"]),
            modal_forces_N_per_N=r.numbers("modal_forces_N_per_N", minimum=-1e3, maximum=1e3)
            if r.has("modal_forces_N_per_N") else None,
        )
        r.finish()
        actuators.append(act)
    _names_unique(actuators, file, "actuators")
    for i, a in enumerate(actuators):
        if bridge.kind == "plate_chain" and a.modal_forces_N_per_N is not None:
            raise ProblemError("modal_forces_N_per_N belongs to a modal bridge; the plate chain computes its pairs' "
                               "forces from the handrail", file=file, key=f"actuators[{i}].modal_forces_N_per_N")
        if bridge.kind != "plate_chain" and inertial is None and a.modal_forces_N_per_N is None:
            raise ProblemError("a muscle pair on a modal bridge needs modal_forces_N_per_N, its generalised force "
                               f"per newton in each of the {bridge.mode_count} modes (the handrail is not modelled; "
                               "python -m ribbonopt.model.modal_export writes them for a plate chain's pairs)",
                               file=file, key=f"actuators[{i}].modal_forces_N_per_N")
        if a.modal_forces_N_per_N is not None and len(a.modal_forces_N_per_N) != bridge.mode_count:
            raise ProblemError(f"{len(a.modal_forces_N_per_N)} values for {bridge.mode_count} modes; give one per "
                               "mode", file=file, key=f"actuators[{i}].modal_forces_N_per_N")
    if inertial is not None:
        for i, a in enumerate(actuators):
            if a.transmission != "handrail" or a.anchors_m is not None or a.pretension_N:
                raise ProblemError("an inertial actuator is a point force at position_m; transmission, anchors_m "
                                   "and pretension_N belong to muscle pairs", file=file, key=f"actuators[{i}]")

    sensors = []
    for r in top.tables("sensors"):
        s = SensorSpec(
            name=_identifier(r, "name"),
            position_m=_within_deck(r, "position_m", r.number("position_m"), L),
            kind=r.string("kind", _d(SensorSpec, "kind"), choices=_kinds(SensorSpec, "kind")),
        )
        r.finish()
        sensors.append(s)
    _names_unique(sensors, file, "sensors")

    meas = top.sub("measurements")
    freqs = []
    for r in meas.tables("frequencies"):
        vals = r.numbers("values_hz", positive=True)
        if list(vals) != sorted(vals):
            raise r.error("values_hz", f"values {list(vals)} must be in increasing order (mode 1 first)")
        if len(vals) > bridge.mode_count:
            raise r.error("values_hz", f"{len(vals)} frequencies given but the model has only {bridge.mode_count} modes")
        freqs.append(FrequencyMeasurement(
            configuration=r.string("configuration"),
            values_hz=vals,
            kind=r.string("kind", _d(FrequencyMeasurement, "kind"), choices=_kinds(FrequencyMeasurement, "kind")),
            source=r.string("source", ""),
        ))
        r.finish()
    configs = [f.configuration for f in freqs]
    compare = meas.raw("compare_with", None)
    if compare is not None:
        compare = meas.string("compare_with")
        if compare not in configs:
            raise meas.error("compare_with", f"value {compare!r} is not a configuration given here; allowed: {configs}")
    meas.finish()

    scenarios = []
    for r in top.tables("scenarios"):
        masses = r.numbers("masses_kg", _d(PedestrianScenario, "masses_kg"), positive=True, maximum=LIMITS["point_mass_kg"])
        positions = r.numbers("positions_m", _d(PedestrianScenario, "positions_m"))
        if len(masses) != len(positions):
            raise r.error("positions_m", f"{len(positions)} positions for {len(masses)} masses; give one per pedestrian")
        for x in positions:
            _within_deck(r, "positions_m", x, L)
        scenarios.append(PedestrianScenario(name=_plain(r, "name"), masses_kg=masses, positions_m=positions))
        r.finish()
    _names_unique(scenarios, file, "scenarios")

    muscle = _muscle(top.sub("muscle"), top.sub("force_control"))
    tuning = _tuning(top.sub("tuning"), actuators, sensors, bridge)
    runtime = _runtime(top.sub("runtime"), tuning)
    controller = _controller(top.sub("controller"), actuators, sensors)
    simulation = _simulation(top.sub("simulation"))
    identification = _identification(top.sub("identification"), [m.configuration for m in freqs])
    study = _study(top.sub("study"), simulation)
    problem = Problem(
        name=name,
        muscle=muscle,
        tuning=tuning,
        runtime=runtime,
        controller=controller,
        simulation=simulation,
        identification=identification,
        study=study,
        source_file=file,
        bridge=bridge,
        damping=damping,
        handrail=handrail,
        actuators=tuple(actuators),
        sensors=tuple(sensors),
        frequency_measurements=tuple(freqs),
        compare_with=compare,
        scenarios=tuple(scenarios),
        description=top.string("description", ""),
        raw=data,
        inertial=inertial,
    )
    top.finish()
    _check_geometry(problem)
    return problem


def _check_geometry(problem: Problem) -> None:
    """Build-free checks that need the chain layout (actuator between posts, etc.)."""
    if problem.bridge.kind == "plate_chain":
        _check_tendons(problem)
    if problem.inertial is None:
        _check_pairs(problem)


def _check_tendons(problem: Problem) -> None:
    from ribbonopt.geometry.layout import ChainLayout
    from ribbonopt.geometry.tendons import tendon_members

    layout = ChainLayout(problem.bridge.plate_lengths_m)
    posts = layout.post_positions_m(problem.handrail.post_fractions)
    for i, act in enumerate(problem.actuators):
        try:
            tendon_members(posts, act, layout.length_m)
        except ValueError as exc:
            raise ProblemError(str(exc), file=problem.source_file, key=f"actuators[{i}].position_m") from None


def _check_pairs(problem: Problem) -> None:
    from ribbonopt.actuator.pair import MusclePair

    m = problem.muscle
    for i, act in enumerate(problem.actuators):
        pair = MusclePair(m.force_map, m.muscle, act.pretension_N, m.operating_contraction_pct, m.control.min_force_N)
        problems = pair.check() if act.pretension_N > 0 else []
        if problems:
            raise ProblemError(problems[0], file=problem.source_file, key=f"actuators[{i}].pretension_N")
