"""Frozen descriptions of a problem, validated once by :mod:`ribbonopt.problem.loader`.

Units are in the field names. Deck positions ``*_position_m`` are measured along the
unstrained, straight reference chain from the left bearing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from ribbonopt.actuator.force_control import ForceControlSpec
from ribbonopt.actuator.forcemap import PhysicsMap, SarosiMap
from ribbonopt.actuator.inertial import InertialActuatorSpec
from ribbonopt.actuator.pneumatics import MuscleSpec
from ribbonopt.codes.base import CodeOptions
from ribbonopt.registry import KindRecipe, recipe

__all__ = [
    "BridgeSpec",
    "ModalBridgeSpec", "ModeSpec", "SHAPE_INTERPOLATIONS",
    "DampingSpec",
    "HandrailSpec",
    "ActuatorSpec",
    "SensorSpec",
    "FrequencyMeasurement",
    "PedestrianScenario",
    "MuscleSetup",
    "TuningSpec", "RuntimeSpec", "ManualController", "SimulationSpec", "IdentificationSpec", "IDENTIFICATION_METHODS", "IDENTIFICATION_KINDS",
    "Problem",
]

Geometry = Literal["small_angle", "exact"]
Transmission = Literal["handrail", "local"]
SensorKind = Literal["acceleration", "velocity", "displacement"]


@dataclass(frozen=True)
class BridgeSpec:
    """The plate chain: N rigid plates, pin-jointed, elastic horizontal bearings."""

    plate_lengths_m: tuple[float, ...]
    plate_masses_kg: tuple[float, ...]
    plate_inertias_kgm2: tuple[float, ...]
    thickness_m: float
    prestress_N: float
    bearing_stiffness_N_per_m: float
    gravity_m_per_s2: float = 9.81
    geometry: Geometry = "small_angle"
    railing_stiffness_Nm_per_rad: float = 0.0
    #: walkable width (m); with the crowd density it sets how close people can stand, and
    #: the HiVoSS deck area. Reconstructed for the TU Berlin bridge: the paper gives none.
    deck_width_m: float = 1.2
    kind: str = "plate_chain"

    @property
    def mode_count(self) -> int:
        return self.plate_count - 1

    @property
    def plate_count(self) -> int:
        return len(self.plate_lengths_m)

    @property
    def length_m(self) -> float:
        return float(sum(self.plate_lengths_m))

    @property
    def total_mass_kg(self) -> float:
        return float(sum(self.plate_masses_kg))


#: How a modal bridge's shapes are read between its stations (docs/modal-bridge.md).
SHAPE_INTERPOLATIONS = ("cubic_spline", "linear")


@dataclass(frozen=True)
class ModeSpec:
    """One retained mode of a modal bridge: its shape at the stations, as given (any
    scaling), and the modal mass φᵀ M φ of that shape."""

    frequency_hz: float
    damping_ratio: float  # fraction of critical
    modal_mass_kg: float
    shape: tuple[float, ...]  # vertical deck displacement at each station


@dataclass(frozen=True)
class ModalBridgeSpec:
    """A bridge given by its retained modes (``[bridge] kind = "modal"``, docs/modal-bridge.md).

    Stations are deck positions (m from the left end, covering 0 … length); between them a
    shape is read by ``interpolation``. Pedestrians add mass exactly in the retained modes'
    basis (ribbonopt/model/modal.py).
    """

    length_m: float
    stations_m: tuple[float, ...]
    modes: tuple[ModeSpec, ...]
    interpolation: str = "cubic_spline"
    deck_width_m: float = 2.0
    source: str = ""
    kind: str = "modal"
    #: per station, the modal stiffness added per kg standing there (N/m per kg, n × n in the
    #: shapes as given): a cable-supported deck stiffening under weight; None: mass only
    weight_stiffening_N_per_m_per_kg: tuple[tuple[tuple[float, ...], ...], ...] | None = None

    @property
    def mode_count(self) -> int:
        return len(self.modes)

    @property
    def gravity_m_per_s2(self) -> float:
        """The pedestrians' weight per kg in the codes' loads (the plate chain's default; a
        modal bridge carries no static sag to which another value would matter)."""
        return 9.81


@dataclass(frozen=True)
class DampingSpec:
    """Structural damping: modal ratios (paper eq. 5) or Rayleigh fitted to two modes."""

    model: Literal["modal", "rayleigh"] = "modal"
    ratios: tuple[float, ...] = ()  # fraction of critical, per mode; the last repeats
    #: how pedestrians change the structural damping, in the tuner and the simulator alike
    #: (docs/model.md): "keep_ratios" — the listed ratios hold for the loaded deck's modes;
    #: "mass_only" — the empty deck's damping matrix, people add mass only (conservative)
    pedestrians: Literal["keep_ratios", "mass_only"] = "keep_ratios"
    rayleigh_modes: tuple[int, int] = (1, 3)  # 1-based modes the Rayleigh fit matches
    source: str = ""


@dataclass(frozen=True)
class HandrailSpec:
    """Handrail at height h above the deck, carried by posts rigid with the plates."""

    height_m: float = 1.0
    post_fractions: tuple[float, ...] = (0.5,)  # post positions along each plate, 0..1


@dataclass(frozen=True)
class ActuatorSpec:
    """One actuator pair (a muscle on each side of the deck, their sum in the plane).

    ``transmission = "handrail"``: the tension runs along the handrail between the posts
    at ``anchors_m`` (default the whole handrail); ``"local"``: only between the two
    posts either side of ``position_m``.
    """

    name: str
    position_m: float
    transmission: Transmission = "handrail"
    anchors_m: tuple[float, float] | None = None
    pretension_N: float = 0.0
    #: on a modal bridge: the generalised force per newton of this actuator's command, one
    #: per mode as its shape is given (a handrail pair's modal participation); None: a
    #: point force at position_m
    modal_forces_N_per_N: tuple[float, ...] | None = None


@dataclass(frozen=True)
class SensorSpec:
    name: str
    position_m: float
    kind: SensorKind = "acceleration"


@dataclass(frozen=True)
class FrequencyMeasurement:
    """Measured (or reference) natural frequencies of one configuration."""

    configuration: str
    values_hz: tuple[float, ...]
    kind: Literal["measured", "reference_model"] = "measured"
    source: str = ""


@dataclass(frozen=True)
class PedestrianScenario:
    name: str
    masses_kg: tuple[float, ...] = ()
    positions_m: tuple[float, ...] = ()


@dataclass(frozen=True)
class MuscleSetup:
    """The muscles of every actuator pair: static map, air and valve, force loop."""

    force_map: SarosiMap | PhysicsMap
    muscle: MuscleSpec = field(default_factory=MuscleSpec)
    control: ForceControlSpec = field(default_factory=ForceControlSpec)
    operating_contraction_pct: float = 10.0
    source: str = ""


@dataclass(frozen=True)
class TuningSpec:
    """Robust tuning of the delayed feedback (see docs/control.md)."""

    variant: Literal["velocity", "acceleration", "auto"] = "auto"
    #: what the tuner maximises in the worst case (control/tuner/objectives.py has one entry per kind)
    objective: Literal["worst_zeta1", "worst_decay_rate"] = "worst_zeta1"
    loop: Literal["single", "modal"] = "single"  # modal: all sensors (modal filter) and all pairs
    actuator: str | None = None  # default: the first actuator
    sensor: str | None = None  # default: the first sensor
    sample_time_s: float = 1e-3
    highpass_hz: float = 0.2
    gain_bounds_Ns_per_m: tuple[float, float] = (0.0, 15000.0)
    delay_bounds_s: tuple[float, float] = (0.0, 0.4)
    lowpass_bounds_hz: tuple[float, float] = (1.0, 30.0)
    #: the filter structures to tune (control/loop/filters.py, docs/control.md): one, or
    #: several, each tuned over the same scenarios and uncertainty and the best kept
    structure: tuple[str, ...] = ("first_order",)
    min_other_damping: float = 0.001  # fraction; floor for every other mode (or its open-loop value if lower)
    other_mode_margin: float | None = None  # fraction; if set, floor = open loop − margin
    design_acceleration_m_per_s2: float = 1.0
    max_pedestrians: int = 15
    pedestrian_mass_range_kg: tuple[float, float] = (70.0, 80.0)
    #: the densest crowd the scenario space admits (persons/m²; HiVoSS TC5 by default):
    #: with [bridge] deck_width_m it sets the shortest stretch a group of n can occupy
    max_crowd_density_per_m2: float = 1.5
    random_scenarios: int = 20
    heldout_scenarios: int = 200
    adversarial_rounds: int = 6
    adversarial_samples: int = 40
    adversarial_tolerance: float = 0.0005  # fraction of critical damping
    seed: int = 1
    #: declared uncertainty of the loop (docs/control.md): extra loop delay [less, more] (s,
    #: rounded to whole samples) and the actuator's gain factor [low, high]; every floor must
    #: hold over the box × the scenario space. Default: none declared.
    extra_loop_delay_s: tuple[float, float] = (0.0, 0.0)
    actuator_gain_range: tuple[float, float] = (1.0, 1.0)
    #: declared uncertainty of the plant (control/plant/variants.py): each a [low, high]
    #: containing the model; None / (1, 1) / 0: not declared. The prestress and bearing
    #: stiffness are absolute (an identified 95 % interval), the mass and the force loop's
    #: time constants factors, the jitter the largest offset of an actuation instant (s).
    prestress_range_N: tuple[float, float] | None = None
    bearing_stiffness_range_N_per_m: tuple[float, float] | None = None
    mass_scale_range: tuple[float, float] = (1.0, 1.0)
    force_loop_time_scale: tuple[float, float] = (1.0, 1.0)
    sample_jitter_s: float = 0.0
    #: design goals on the margins (docs/control.md, "Margins as a design goal"): every mode
    #: of every nominal design scenario above its floor with this much more loop delay (s,
    #: rounded up to whole samples) and with the loop's gain times this factor; 0 / 1: none
    min_delay_margin_s: float = 0.0
    min_gain_margin: float = 1.0
    #: the modes the controller damps (1-based; docs/multimode.md): (1,) is the single
    #: mode-1 loop of today; more build one channel per mode over every pair and sensor
    target_modes: tuple[int, ...] = (1,)
    #: per target mode, w_j in the objective min_s min_j w_j ζ_j (None: all 1)
    target_mode_weights: tuple[float, ...] | None = None
    #: per target mode, a damping floor (fraction; 0: none) it must keep in every scenario
    target_mode_floors: tuple[float, ...] | None = None
    shared_delay: bool = False  # one delay for every channel
    pareto_points: int = 7  # points of the mode-1 / mode-2 front (0: none)

    @property
    def multimode(self) -> bool:
        return self.target_modes != (1,)

    @property
    def loop_uncertain(self) -> bool:
        """Extra whole samples of delay or a gain factor declared (exact on the residue plant)."""
        return self.extra_loop_delay_s != (0.0, 0.0) or self.actuator_gain_range != (1.0, 1.0)

    @property
    def plant_uncertain(self) -> bool:
        """Bridge parameters, the force loop or the timing declared (plants rebuilt)."""
        return (self.prestress_range_N is not None or self.bearing_stiffness_range_N_per_m is not None
                or self.mass_scale_range != (1.0, 1.0) or self.force_loop_time_scale != (1.0, 1.0)
                or self.sample_jitter_s > 0)

    @property
    def margin_goal(self) -> bool:
        """A delay or gain margin is a design goal."""
        return self.min_delay_margin_s > 0 or self.min_gain_margin > 1

    @property
    def uncertain(self) -> bool:
        return self.loop_uncertain or self.plant_uncertain


@dataclass(frozen=True)
class RuntimeSpec:
    """The real-time controller's safety and conditioning settings (docs/codegen.md)."""

    acceleration_limit_m_per_s2: float = 30.0  # plausibility: beyond this a reading is a fault
    stuck_samples: int = 500  # this many bit-identical readings in a row: a stuck sensor
    settle_samples: int = 200  # samples averaged for the offset after start and after a fault
    force_rate_limit_N_per_s: float = 20000.0  # per muscle, on the force reference
    kappa_rate_filter_hz: float = 100.0  # first-order low-pass on the contraction rate estimate
    max_delay_s: float | None = None  # sizes the delay line; default: the tuning's delay bound
    max_force_margin: float = 1.5  # force readings above this times F(p_max) are implausible


@dataclass(frozen=True)
class ManualController:
    """A controller given by hand in the problem file (used when no tuning result exists)."""

    gain_Ns_per_m: float
    delay_s: float
    variant: Literal["velocity", "acceleration"] = "velocity"
    highpass_hz: float = 0.2
    lowpass_hz: float = 5.0
    #: the filter structure (docs/control.md); values not fixed in it take the kinds' defaults
    structure: str = "first_order"
    sign: float = 1.0
    actuator: str | None = None
    sensor: str | None = None


@dataclass(frozen=True)
class SimulationSpec(CodeOptions):
    """Defaults of the simulation stage (docs/simulate.md); the design code and its options
    are the fields of :class:`~ribbonopt.codes.base.CodeOptions` (``[simulation]``
    design_code, hivoss_traffic_class, …), their choices in :data:`ribbonopt.codes.DESIGN_CODES`."""

    deck_width_m: float | None = None  # the HiVoSS deck area's width; default: [bridge] deck_width_m
    sensor_noise_m_per_s2: float = 0.0  # rms of white noise on the accelerometers
    pedestrian_mass_kg: float = 75.0
    duration_s: float | None = None  # default per load: crossing time + 10 s, or 30 s
    seed: int = 0

    def code_options(self) -> CodeOptions:
        """The design code and its options alone."""
        return CodeOptions(**{k: getattr(self, k) for k in CodeOptions.__dataclass_fields__})


@dataclass(frozen=True)
class StudySpec:
    """What the study (and ``simulate``) holds the controlled bridge to (docs/study.md).

    ``comfort_goal`` is a class of the design code (HiVoSS CL1–CL3 under ``bachmann_ammann``
    and ``hivoss``, a Sétra level under ``setra``) or a peak limit in m/s²; None: the code's
    own requirement ([simulation] hivoss_required_class, setra_required_comfort, the UK
    a_lim, EN 1990's 0.7 m/s²).
    """

    comfort_goal: str | float | None = None


#: How records are analysed: ``auto`` (a decay where the record holds one, SSI where it is ambient).
IDENTIFICATION_METHODS = ("auto", "decay", "ssi", "fdd")
recipe(KindRecipe(
    "identification method", "problem/schema.py: IDENTIFICATION_METHODS",
    "a method's name",
    ("identify/<name>.py", "identify/survey.py", "problem/schema.py"), ("docs/identify.md",),
    "the estimator in its own module, one branch of the survey choosing it, and its name here",
    "the CLI's --method, the problem file's method and ro.identify(method=...)",
    evidence="fdd (half-power FDD) touched exactly these three files, its test and the docs"))
#: What kind of test the records are (``[identification] kind``, ``--kind``): ``auto`` tells
#: it from each record's signal; the others are ribbonopt.identify.classify.KINDS.
IDENTIFICATION_KINDS = ("auto", "hammer", "release", "forced", "ambient")
#: a modal bridge's frequencies after identify: kept as its data, or the records' (docs/modal-bridge.md)
MODAL_FREQUENCIES = ("keep", "identified")


#: Relative standard deviation of each fitted parameter's prior about the problem's value.
#: A stress ribbon's prestress is set at erection and moves with temperature and creep;
#: a bearing's stiffness is the least known part of the chain; a deck's mass is weighed
#: or computed to about a tenth; a railing's rotational stiffness is a guess. All but
#: the mass are wide enough that the prior alone never counts as identified
#: (1.96 σ > 50 %, ribbonopt/identify/determined.py).
PRIOR_SD_DEFAULT = {"prestress_N": 0.3, "bearing_stiffness_N_per_m": 0.5, "mass_scale": 0.1,
                    "railing_stiffness_Nm_per_rad": 1.0}
#: Relative standard deviation of a measured frequency about the model's: the paper's
#: eight-plate chain misses the measured modes 1-3 by 0.8-2.6 % (Bleicher et al. 2011,
#: Table 3), far more than a frequency is measured to.
FREQUENCY_SD_DEFAULT = 0.02


@dataclass(frozen=True)
class IdentificationSpec:
    """What the identification stage fits and how it reads records (docs/identify.md)."""

    configuration: str | None = None  # measured frequencies to fit; default: compare_with
    fit: tuple[str, ...] = ("prestress_N", "bearing_stiffness_N_per_m")
    modes: tuple[int, ...] | None = None  # 1-based measured modes used in the fit; default all
    mode_types: tuple[str, ...] | None = None  # symmetric/antisymmetric per measured mode, if known
    band_hz: tuple[float, float] = (0.5, 40.0)  # records: modes are looked for in this band
    method: str = "auto"  # records: auto (decay where there is one, else SSI), decay, ssi
    kind: str = "auto"  # records: auto (told from the signal), hammer, release, forced, ambient
    mains_hz: float | None = None  # None: look for 50 and 60 Hz
    pairing_tolerance: float = 0.05  # measured ↔ model frequency, relative, on frequency alone
    pairing_tolerance_with_shape: float = 0.15  # … where the shapes agree (MAC ≥ min_mac)
    min_mac: float = 0.8
    channel_positions_m: tuple[tuple[str, float], ...] = ()  # record channel → deck position (m)
    damping_modes: tuple[int, ...] | None = None  # model modes whose damping must be estimated (else exit 1)
    #: Gaussian priors of the fit: parameter → relative standard deviation about the
    #: problem's value (``[identification.priors]``; docs/identify.md)
    prior_sd: tuple[tuple[str, float], ...] = tuple(PRIOR_SD_DEFAULT.items())
    #: relative standard deviation of a measured frequency about the model's
    frequency_sd: float = FREQUENCY_SD_DEFAULT
    resample: bool = False  # records: interpolate jittered time stamps onto a uniform grid (else taken as uniform)
    modal_frequencies: str = "keep"  # a modal bridge: keep its frequencies, or write the records' ("identified")


@dataclass(frozen=True)
class Problem:
    name: str
    source_file: str
    bridge: BridgeSpec | ModalBridgeSpec
    damping: DampingSpec
    handrail: HandrailSpec
    actuators: tuple[ActuatorSpec, ...]
    sensors: tuple[SensorSpec, ...]
    frequency_measurements: tuple[FrequencyMeasurement, ...] = ()
    compare_with: str | None = None  # configuration shown beside the model
    scenarios: tuple[PedestrianScenario, ...] = ()
    muscle: MuscleSetup | None = None
    tuning: TuningSpec = field(default_factory=TuningSpec)
    runtime: RuntimeSpec = field(default_factory=RuntimeSpec)
    controller: ManualController | None = None
    simulation: SimulationSpec = field(default_factory=SimulationSpec)
    identification: IdentificationSpec = field(default_factory=IdentificationSpec)
    study: StudySpec = field(default_factory=StudySpec)
    description: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)
    #: ``[actuator] kind = "inertial"``: every actuator is this proof-mass shaker, a point
    #: force; None: muscle pairs along the handrail (``[muscle]``)
    inertial: InertialActuatorSpec | None = None

    @property
    def actuator_kind(self) -> str:
        return "muscle_pair" if self.inertial is None else "inertial"

    def require_plate_chain(self, what: str) -> None:
        """Refuse ``what`` (a stage written for the plate chain and its muscle pairs) on another bridge kind."""
        if self.bridge.kind != "plate_chain":
            from ribbonopt.errors import ProblemError

            raise ProblemError(f"{what} is written for the plate chain and its muscle pairs; on a bridge of kind "
                               f"{self.bridge.kind!r} 'ribbonopt model', 'tune', 'simulate', 'sweep', 'export' "
                               "(inertial actuators), 'identify' and 'study' run (docs/modal-bridge.md)",
                               file=self.source_file, key="bridge.kind")

    def measurement(self, configuration: str) -> FrequencyMeasurement:
        for m in self.frequency_measurements:
            if m.configuration == configuration:
                return m
        raise KeyError(configuration)
