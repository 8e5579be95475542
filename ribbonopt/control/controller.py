"""The tuned controller, one artefact and one type: what ``tune`` writes to
``tuning.json`` and what export, simulate, sweep, study, interop and the report read,
through :meth:`TunedController.from_json` only, its content checked here and nowhere else.

A :class:`Controller` is a list of channels; each :class:`Channel` reads its modal-filter
row over the sensors, runs its filter and delay line, and drives the pairs through its
force distribution with its sign and gain:

    δF_ref = −Σ_j b_j σ_j g_j H_j(z) z^{−d_j} (w_j · a).

The single loop (pair ← sensor) is the one channel with unit rows, the modal loop the one
channel with the tuner's weights, several target modes one channel each. A
:class:`DesignRecord` is what the tuner designed against (every design scenario with its
ζ per mode, its uncertainty corner and plant variant, the force-loop model), which export
re-verifies (:mod:`ribbonopt.codegen.verify`).

:meth:`TunedController.from_json` checks what needs no problem (types, signs, ranges, the
channels' shape); :meth:`TunedController.checked_design` what needs the problem it is
exported for (its bounds, sample time, target modes, the deck) and returns the typed record.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.controller_schema import REQUIRED_KEYS, TUNING_SCHEMA
from ribbonopt.control.multimode.structure import Channel as ModeChannel
from ribbonopt.control.multimode.structure import MultiModeController
from ribbonopt.control.plant.variants import NOMINAL, PlantVariant, variant_from_record
from ribbonopt.control.loop.filters import FILTER_KINDS, LOWPASS_KINDS, FilterStage
from ribbonopt.control.loop.structure import ControllerParams, structure_json
from ribbonopt.errors import ProblemError
from ribbonopt.io.atomic import json_safe
from ribbonopt.io.names import printable
from ribbonopt.io.read import parse_user_json, read_user_bytes
from ribbonopt.io.results_owner import owner_of
from ribbonopt.problem.hashing import problem_hash
from ribbonopt.problem.schema import PedestrianScenario

__all__ = ["Channel", "Controller", "DesignRow", "DesignRecord", "TunedController", "TUNING_SCHEMA", "TUNING_FILE",
           "read_tuned_controller", "tuning_document", "controller_for", "MAX_CHANNELS", "MAX_DESIGN_SCENARIOS",
           "MULTIMODE_KIND"]

#: Where the tune stage's artefact lives in results/<problem>/.
TUNING_FILE = "tuning.json"

#: loop.kind of a tuning with one channel per target mode (control/multimode)
MULTIMODE_KIND = "multimode"
MAX_CHANNELS = 6

#: More design scenarios than this in a tuning file are refused (the tuner writes tens).
MAX_DESIGN_SCENARIOS = 2000

@dataclass(frozen=True)
class Channel:
    """One channel: its modal-filter row (a weight per sensor), its filter, delay line,
    sign and gain (``params``, one gain and one sign), its force distribution (a weight per
    pair) and the mode it targets (1-based)."""

    params: ControllerParams
    modal_filter: tuple[float, ...]
    force_distribution: tuple[float, ...]
    mode: int = 1
    #: where the channel's numbers are in the tuning file ("" for the single and modal loop's top level)
    key_prefix: str = ""

    @property
    def signed_gain_Ns_per_m(self) -> float:
        """σ g (N s/m): the gain with the channel's sign, as it enters K = Σ_j σ_j g_j b_j w_jᵀ."""
        return self.params.signs[0] * self.params.gains_Ns_per_m[0]

    def to_json(self) -> dict:
        """The channel's numbers under the keys of an entry of a tuning file's ``controller.channels``."""
        p = self.params
        return {"mode": self.mode, "gain_Ns_per_m": p.gains_Ns_per_m[0], "delay_s": p.delay_s,
                "lowpass_hz": p.lowpass_hz, "variant": p.variant, "sign": p.signs[0], "reference_hz": p.reference_hz,
                "modal_filter": list(self.modal_filter), "force_distribution": list(self.force_distribution)}


@dataclass(frozen=True)
class Controller:
    """A controller on a problem's pairs and sensors: what the runtime, the C generator,
    the twin, the simulator, the re-verification and the interop take."""

    channels: tuple[Channel, ...]
    source: str  # where the numbers came from (a tuning.json or the problem)
    sample_time_key: str = "sample_time_s"  # the sample time's key in that file

    @staticmethod
    def single_loop(params: ControllerParams, problem, pair: int = 0, sensor: int = 0,
                    source: str = "") -> "Controller":
        """Pair ``pair`` ← sensor ``sensor`` of ``problem`` (by index): one channel with unit rows."""
        return Controller.modal(params, tuple(float(i == pair) for i in range(len(problem.actuators))),
                                tuple(float(i == sensor) for i in range(len(problem.sensors))), source)

    @staticmethod
    def modal(params: ControllerParams, input_weights, output_weights, source: str = "") -> "Controller":
        """One channel: force distribution b over the pairs, modal filter w over the sensors."""
        return Controller((Channel(params, tuple(map(float, output_weights)), tuple(map(float, input_weights))),),
                          source)

    @staticmethod
    def of_modes(mm, source: str = "") -> "Controller":
        """The multimode tuner's controller (control/multimode/structure.py), one channel per mode."""
        return Controller(tuple(Channel(mm.channel_params(j), tuple(mm.modal_filter[j]),
                                        tuple(mm.force_distribution[j]), c.mode, f"controller.channels[{j}].")
                                for j, c in enumerate(mm.channels)), source, "controller.sample_time_s")

    @property
    def sample_time_s(self) -> float:
        """The sample time (s): the first channel's (a tuning file holds one, at ``sample_time_key``)."""
        return self.channels[0].params.sample_time_s

    @property
    def params(self) -> ControllerParams:
        """The first channel's parameters (the whole controller's when it has one channel)."""
        return self.channels[0].params

    @property
    def modes(self) -> tuple[int, ...]:
        """The target mode of each channel (1-based), in channel order."""
        return tuple(c.mode for c in self.channels)

    def gain_matrix(self) -> np.ndarray:
        """K (pairs × sensors) with δF_pair = −K v̂ at the channels' static gains: Σ_j σ_j g_j b_j w_jᵀ."""
        K = sum(c.signed_gain_Ns_per_m * np.outer(c.force_distribution, c.modal_filter) for c in self.channels)
        return K + 0.0  # a unit row times a negative gain: +0 where the loop does not act, not −0

    def with_params(self, params: ControllerParams) -> "Controller":
        """The one channel with other parameters (an uncertainty corner's loop)."""
        if len(self.channels) != 1:
            raise ValueError("with_params is for a controller of one channel")
        return dataclasses.replace(self, channels=(dataclasses.replace(self.channels[0], params=params),))


@dataclass(frozen=True)
class DesignRow:
    """A design scenario as the tuning recorded it: its ζ per mode, and the loop corner
    (extra whole samples of delay, gain factor) and plant variant it was designed on."""

    scenario: PedestrianScenario
    zeta: tuple[float, ...]
    key: str  # where its ζ is in the tuning file
    corner: tuple[int, float] = (0, 1.0)
    variant: PlantVariant = NOMINAL
    #: the structural poles' natural frequencies (Hz), per mode, where the tuning records them
    #: (several target modes): the re-verification then finds each target mode's pole by place
    frequency_hz: tuple[float, ...] | None = None


@dataclass(frozen=True)
class DesignRecord:
    """What export re-verifies: the design rows (the single loop's worst case last), the
    force-loop model, and the modes whose ζ each row holds for the check."""

    rows: tuple[DesignRow, ...]
    force_loop: LoopModel
    checked_modes: tuple[int, ...]


def _finite(d, key: str, source: str, prefix: str = "") -> float:
    """A number of a tuning file, exactly typed: a boolean, string, list or null is not one."""
    v = d.get(key) if isinstance(d, dict) else None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProblemError(f"value {printable(repr(v))} must be a finite number", file=source, key=prefix + key)
    return float(v)


def _bounded(d, key, source, where, *, minimum=None, positive=False) -> float:
    v = _finite(d, key, source, where)
    if (positive and not v > 0) or (minimum is not None and v < minimum):
        raise ProblemError(f"value {v!r} must be {'> 0' if positive else f'≥ {minimum:g}'}", file=source,
                           key=where + key)
    return v


def _numbers(d, key, source, where) -> tuple[float, ...]:
    v = d.get(key)
    if not (isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                              and math.isfinite(x) for x in v)):
        raise ProblemError(f"value {printable(repr(v), 60)} must be a non-empty list of finite numbers", file=source,
                           key=where + key)
    return tuple(float(x) for x in v)


def _structure_fields(f: dict, source: str, prefix: str = "filter.") -> dict:
    """The filter's structure (control/loop/filters.py) from tuning.json's ``filter`` (or a
    multimode channel's table, its keys under ``prefix``): none given, today's; each
    stage's kind known and its values the kind's count, finite, the frequencies positive."""
    if "lowpass_kind" not in f and "stages" not in f:
        return {}
    kind = f.get("lowpass_kind", "first_order")
    if kind not in LOWPASS_KINDS:
        raise ProblemError(f"value {printable(repr(kind))} is not one of {', '.join(map(repr, LOWPASS_KINDS))}",
                           file=source, key=prefix + "lowpass_kind")

    def values(v, k, key, lead):
        n = len(FILTER_KINDS[k].params) - (0 if lead else 1)
        if not (isinstance(v, list) and len(v) == n and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
            raise ProblemError(f"value {printable(repr(v))}: a {k} takes {n} finite number(s) "
                               f"({', '.join(p.name for p in FILTER_KINDS[k].params[0 if lead else 1:])})",
                               file=source, key=key)
        if lead and v[0] <= 0:
            raise ProblemError(f"value {v[0]!r}: a stage's frequency must be > 0 Hz", file=source, key=key)
        return tuple(float(x) for x in v)

    args = values(f.get("lowpass_args", []), kind, prefix + "lowpass_args", False)
    stages = f.get("stages", [])
    if not isinstance(stages, list):
        raise ProblemError("must be a list of {kind, values} tables", file=source, key=prefix + "stages")
    out = []
    for i, st in enumerate(stages):
        key = f"{prefix}stages[{i}]"
        k = st.get("kind") if isinstance(st, dict) else None
        if k not in FILTER_KINDS or k in LOWPASS_KINDS:
            allowed = [x for x in FILTER_KINDS if x not in LOWPASS_KINDS]
            raise ProblemError(f"value {printable(repr(k))} is not one of {', '.join(map(repr, allowed))}",
                               file=source, key=key + ".kind")
        out.append(FilterStage(k, values(st.get("values"), k, key + ".values", True)))
    return {"lowpass_kind": kind, "lowpass_args": args, "stages": tuple(out)}


def _parse_channels(js: dict, source: str):
    """The channels of a multimode tuning file; ProblemError naming the field for anything
    missing, mistyped or out of range."""
    c = js.get("controller")
    if not isinstance(c, dict):
        raise ProblemError("a multimode tuning needs a 'controller' table; re-run 'ribbonopt tune'", file=source,
                           key="controller")
    hp = _bounded(c, "highpass_hz", source, "controller.", positive=True)
    Ts = _bounded(c, "sample_time_s", source, "controller.", positive=True)
    chans = c.get("channels")
    if not (isinstance(chans, list) and 1 <= len(chans) <= MAX_CHANNELS):
        raise ProblemError(f"value {printable(repr(chans), 60)} must be a list of 1 … {MAX_CHANNELS} channels",
                           file=source, key="controller.channels")
    out, W, B = [], [], []
    for i, ch in enumerate(chans):
        w = f"controller.channels[{i}]."
        if not isinstance(ch, dict):
            raise ProblemError("must be a table", file=source, key=w[:-1])
        mode = ch.get("mode")
        if isinstance(mode, bool) or not isinstance(mode, int) or mode < 1:
            raise ProblemError(f"value {printable(repr(mode))} must be a mode number ≥ 1", file=source, key=w + "mode")
        variant = ch.get("variant")
        if variant not in ("velocity", "acceleration"):
            raise ProblemError(f"value {printable(repr(variant))} is not one of 'velocity', 'acceleration'",
                               file=source, key=w + "variant")
        sign = _finite(ch, "sign", source, w)
        if sign not in (-1.0, 1.0):
            raise ProblemError(f"value {sign:g} must be 1 or -1", file=source, key=w + "sign")
        lp = _bounded(ch, "lowpass_hz", source, w, positive=True)
        if not hp < lp < 0.5 / Ts:
            raise ProblemError(f"value {lp!r} Hz must lie between highpass_hz ({hp:g}) and Nyquist ({0.5 / Ts:g} Hz)",
                               file=source, key=w + "lowpass_hz")
        out.append(ModeChannel(mode, _bounded(ch, "gain_Ns_per_m", source, w, minimum=0.0),
                               _bounded(ch, "delay_s", source, w, minimum=0.0), lp, variant, sign,
                               _bounded(ch, "reference_hz", source, w, positive=True),
                               **_structure_fields(ch, source, w)))
        W.append(_numbers(ch, "modal_filter", source, w))
        B.append(_numbers(ch, "force_distribution", source, w))
    if len({len(x) for x in W}) != 1 or len({len(x) for x in B}) != 1:
        raise ProblemError("every channel needs a modal_filter of the same length (one per sensor) and a "
                           "force_distribution of the same length (one per pair)", file=source,
                           key="controller.channels")
    if len({ch.mode for ch in out}) != len(out):
        raise ProblemError("two channels target the same mode", file=source, key="controller.channels")
    return MultiModeController(tuple(out), tuple(W), tuple(B), hp, Ts)


def _scenario(d, length_m: float, source: str, key: str) -> PedestrianScenario:
    """A design scenario of the tuning file (masses and positions of one length, every
    pedestrian on the deck of ``length_m`` and of 0 … 1000 kg); ProblemError naming ``key``."""
    ok = (isinstance(d, dict) and isinstance(d.get("masses_kg"), list) and isinstance(d.get("positions_m"), list)
          and len(d["masses_kg"]) == len(d["positions_m"])
          and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                  for x in d["masses_kg"] + d["positions_m"]))
    if not ok:
        raise ProblemError("a scenario must hold masses_kg and positions_m, lists of finite numbers of one length",
                           file=source, key=key)
    if any(not (0 <= x <= length_m) for x in d["positions_m"]) or any(not (0 <= m <= 1000) for m in d["masses_kg"]):
        raise ProblemError(f"a pedestrian is off the deck (0 … {length_m:g} m) or has a mass outside 0 … 1000 kg",
                           file=source, key=key)
    return PedestrianScenario(str(d.get("name", "worst")), tuple(map(float, d["masses_kg"])),
                              tuple(map(float, d["positions_m"])))


def _corner(d: dict, source: str, key: str) -> tuple[int, float]:
    """A design row's uncertainty corner: (extra loop delay in samples, gain factor)."""
    k, g = d.get("extra_delay_samples", 0), d.get("gain_factor", 1.0)
    if not (isinstance(k, int) and not isinstance(k, bool) and -1000 <= k <= 1000):
        raise ProblemError(f"extra_delay_samples {k!r} must be a whole number of samples within ±1000", file=source,
                           key=key)
    if not (isinstance(g, (int, float)) and not isinstance(g, bool) and 0.1 <= g <= 10):
        raise ProblemError(f"gain_factor {g!r} must be a number in 0.1 … 10", file=source, key=key)
    return int(k), float(g)


def _force_loop(tuning: dict, source: str) -> LoopModel:
    """The tuning file's force-loop model, if its numbers are finite and it is a plausible force loop."""
    fl = tuning.get("force_loop_model")
    for k in ("a_s", "b_s", "c_s2", "delay_s"):
        _finite(fl, k, source, "force_loop_model.")
    loop = LoopModel(float(fl["a_s"]), float(fl["b_s"]), float(fl["c_s2"]), float(fl["delay_s"]))
    if not (0 <= loop.delay_s <= 1 and loop.b_s > 0 and loop.c_s2 >= 0 and abs(loop.a_s) <= 10):
        raise ProblemError("force_loop_model is not a plausible force loop (delay 0 … 1 s, b_s > 0, c_s2 ≥ 0)",
                           file=source, key="force_loop_model")
    return loop


def _in_bounds(source: str, rows) -> None:
    for key, v, (lo, hi) in rows:
        if not (lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9)):
            raise ProblemError(f"value {v!r} is outside the problem's bounds [{lo:g}, {hi:g}]", file=source, key=key)


def _same_sample_time(Ts: float, sp, source: str, key: str) -> None:
    if abs(Ts - sp.sample_time_s) > 1e-12:
        raise ProblemError(f"value {Ts!r} s is not the problem's sample time {sp.sample_time_s!r} s", file=source,
                           key=key)


@dataclass(frozen=True)
class TunedController:
    """A tuning file as read: the controller (the single or modal loop's ``params``, names
    and weights, or ``multimode``'s channels), the problem's hash, and the whole document."""

    params: ControllerParams
    actuator: str | None  # None for a modal loop (it drives every pair)
    sensor: str | None  # None for a modal loop (it reads every sensor)
    input_weights: tuple[float, ...] | None
    output_weights: tuple[float, ...] | None
    problem_sha256: str
    source: str
    #: the whole file as read (the figures it reports; the design record is :meth:`checked_design`)
    document: dict = field(default_factory=dict, repr=False, compare=False)
    multimode: MultiModeController | None = None  # several target modes: the MultiModeController of its channels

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
                "problem_sha256": self.problem_sha256, **structure_json(p)}
        return hashlib.sha256(json.dumps(core, sort_keys=True).encode()).hexdigest()

    @property
    def force_loop(self) -> LoopModel:
        """The force-loop model the controller was designed with."""
        return _force_loop(self.document, self.source)

    @staticmethod
    def from_json(js, source: str) -> "TunedController":
        """The controller of a parsed ``tuning.json``; ProblemError naming the field for
        anything missing, mistyped or not a controller."""
        if not isinstance(js, dict):
            raise ProblemError("expected a JSON object", file=source)
        if isinstance(js.get("loop"), dict) and js["loop"].get("kind") == MULTIMODE_KIND:
            if not isinstance(js.get("problem_sha256"), str):
                raise ProblemError("must be the problem's SHA-256 as text", file=source, key="problem_sha256")
            mm = _parse_channels(js, source)
            return TunedController(mm.channel_params(0), None, None, None, None, js["problem_sha256"], source, js, mm)
        missing = [k for k in REQUIRED_KEYS if k not in js]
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
                                  sample_time_s=num["sample_time_s"], **_structure_fields(f, source))
        return TunedController(params, actuator, sensor, *weights, js["problem_sha256"], source, js)

    def check_problem(self, problem) -> None:
        """ProblemError unless this controller was tuned for ``problem`` (its content hash)."""
        want = problem_hash(problem)
        if self.problem_sha256 != want:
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

    def choice(self, problem) -> Controller:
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
            return Controller.of_modes(mm, self.source)
        if self.input_weights is not None:
            if len(self.input_weights) != len(acts) or len(self.output_weights) != len(sens):
                raise ProblemError(f"a modal loop needs input_weights for the {len(acts)} pairs and output_weights "
                                   f"for the {len(sens)} sensors of the problem", file=self.source, key="loop")
            return Controller.modal(self.params, self.input_weights, self.output_weights, self.source)
        if self.actuator not in acts:
            raise ProblemError(f"actuator {printable(repr(self.actuator))} is not in the problem; allowed: "
                               f"{', '.join(acts)}", file=self.source, key="actuator")
        if self.sensor not in sens:
            raise ProblemError(f"sensor {printable(repr(self.sensor))} is not in the problem; allowed: "
                               f"{', '.join(sens)}", file=self.source, key="sensor")
        return Controller.single_loop(self.params, problem, acts.index(self.actuator), sens.index(self.sensor),
                                      self.source)

    def checked_design(self, problem) -> DesignRecord:
        """The design record, its content checked against ``problem``: the sample time the
        problem's, 0 < high-pass < low-pass < Nyquist, gain, delay and low-pass inside the
        problem's ``[tuning]`` bounds, the acceleration variant's reference frequency the
        tuner's (one loop) or the target modes the problem's (several), the force loop
        plausible, every design scenario on the deck with its ζ recorded."""
        if self.multimode is not None:
            return self._checked_channels(problem)
        return self._checked_loop(problem)

    def _checked_loop(self, problem) -> DesignRecord:
        sp, tuning, source = problem.tuning, self.document, self.source
        hp, lp, ref = self.params.highpass_hz, self.params.lowpass_hz, self.params.reference_hz
        Ts = self.params.sample_time_s
        _same_sample_time(Ts, sp, source, "sample_time_s")
        nyq = 0.5 / Ts
        if not (0 < hp < lp < nyq):
            raise ProblemError(f"the filter needs 0 < highpass_hz < lowpass_hz < Nyquist ({nyq:g} Hz); "
                               f"got {hp!r} and {lp!r} Hz", file=source, key="filter")
        ref_tuner = ControllerParams.__dataclass_fields__["reference_hz"].default
        if abs(ref - ref_tuner) > 1e-9 * ref_tuner:
            raise ProblemError(f"value {ref!r} Hz is not the reference frequency the tuner designs with "
                               f"({ref_tuner:g} Hz)", file=source, key="filter.reference_hz")
        _in_bounds(source, (("gain_Ns_per_m", self.params.gains_Ns_per_m[0], sp.gain_bounds_Ns_per_m),
                            ("delay_s", self.params.delay_s, sp.delay_bounds_s),
                            ("filter.lowpass_hz", lp, sp.lowpass_bounds_hz)))
        w = tuning.get("worst_scenario")
        if not (isinstance(w, dict) and isinstance(w.get("masses_kg"), list) and isinstance(w.get("positions_m"), list)
                and len(w["masses_kg"]) == len(w["positions_m"])
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                        for x in w["masses_kg"] + w["positions_m"])):
            raise ProblemError("worst_scenario must hold masses_kg and positions_m, lists of numbers of one length",
                               file=source, key="worst_scenario")
        worst_zeta1 = _finite(tuning, "worst_case_zeta1", source)
        loop = self.force_loop
        L = problem.bridge.length_m
        names, zs = tuning.get("scenarios"), tuning.get("zeta_per_scenario")
        rows = []
        design = tuning.get("design_scenarios")
        if design is not None:
            if not (isinstance(design, list) and 0 < len(design) <= MAX_DESIGN_SCENARIOS):
                raise ProblemError(f"design_scenarios must be a list of 1 … {MAX_DESIGN_SCENARIOS} scenarios",
                                   file=source, key="design_scenarios")
            if not (isinstance(zs, list) and len(zs) == len(design)):
                raise ProblemError("zeta_per_scenario must have one row per design scenario", file=source,
                                   key="zeta_per_scenario")
            for i, d in enumerate(design):
                sc = _scenario(d, L, source, f"design_scenarios[{i}]")
                try:
                    z1 = float(zs[i][0])
                except (TypeError, ValueError, IndexError, KeyError):
                    raise ProblemError(f"row {i} is not a list of numbers", file=source,
                                       key="zeta_per_scenario") from None
                rows.append(DesignRow(sc, (z1,), f"zeta_per_scenario[{i}]", _corner(d, source, f"design_scenarios[{i}]"),
                                      variant_from_record(d, source, f"design_scenarios[{i}]")))
        elif isinstance(names, list) and "empty" in names and isinstance(zs, list):
            try:
                rows.append(DesignRow(PedestrianScenario("empty"), (float(zs[names.index("empty")][0]),),
                                      "zeta_per_scenario"))
            except (TypeError, ValueError, IndexError, KeyError):  # a row that is a table, not a list
                raise ProblemError("zeta_per_scenario does not match scenarios", file=source,
                                   key="zeta_per_scenario") from None
        rows.append(DesignRow(_scenario(w, L, source, "worst_scenario"), (worst_zeta1,), "worst_case_zeta1",
                              _corner(w, source, "worst_scenario"), variant_from_record(w, source, "worst_scenario")))
        return DesignRecord(tuple(rows), loop, (1,))

    def _checked_channels(self, problem) -> DesignRecord:
        sp, tuning, source, mm = problem.tuning, self.document, self.source, self.multimode
        _same_sample_time(mm.sample_time_s, sp, source, "controller.sample_time_s")
        if mm.modes != sp.target_modes:
            raise ProblemError(f"the channels target modes {list(mm.modes)}, the problem's [tuning] target_modes are "
                               f"{list(sp.target_modes)}", file=source, key="controller.channels")
        for j, c in enumerate(mm.channels):
            _in_bounds(source, ((f"controller.channels[{j}].{key}", v, b) for key, v, b in (
                ("gain_Ns_per_m", c.gain_Ns_per_m, sp.gain_bounds_Ns_per_m),
                ("delay_s", c.delay_s, sp.delay_bounds_s),
                ("lowpass_hz", c.lowpass_hz, sp.lowpass_bounds_hz))))
        for k in ("a_s", "b_s", "c_s2", "delay_s"):
            _finite(tuning.get("force_loop_model"), k, source, "force_loop_model.")
        design, zs = tuning.get("design_scenarios"), tuning.get("zeta_per_scenario")
        if not (isinstance(design, list) and 0 < len(design) <= MAX_DESIGN_SCENARIOS):
            raise ProblemError(f"design_scenarios must be a list of 1 … {MAX_DESIGN_SCENARIOS} scenarios", file=source,
                               key="design_scenarios")
        n_modes = max(mm.modes)
        if not (isinstance(zs, list) and len(zs) == len(design) and all(
                isinstance(r, list) and len(r) >= n_modes and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in r) for r in zs)):
            raise ProblemError(f"zeta_per_scenario must have one row of at least {n_modes} numbers per design "
                               "scenario", file=source, key="zeta_per_scenario")
        loop = self.force_loop
        L = problem.bridge.length_m
        fs = tuning.get("frequency_hz_per_scenario")
        if fs is not None and not (isinstance(fs, list) and len(fs) == len(design) and all(
                isinstance(r, list) and len(r) == len(zs[i]) and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0 for x in r)
                for i, r in enumerate(fs))):
            raise ProblemError("frequency_hz_per_scenario must have one row of positive numbers per design scenario, "
                               "as long as its zeta_per_scenario row", file=source, key="frequency_hz_per_scenario")
        rows = tuple(DesignRow(_scenario(d, L, source, f"design_scenarios[{i}]"), tuple(float(x) for x in zs[i]),
                               f"zeta_per_scenario[{i}]", _corner(d, source, f"design_scenarios[{i}]"),
                               frequency_hz=None if fs is None else tuple(float(x) for x in fs[i]))
                     for i, d in enumerate(design))
        return DesignRecord(rows, loop, tuple(mm.modes))


def read_tuned_controller(path: str | Path) -> tuple[TunedController, str]:
    """(controller, SHA-256 of the file's bytes) of a tuning file."""
    raw = read_user_bytes(path, "tuning file")
    return TunedController.from_json(parse_user_json(raw, path, "tuning file"), str(path)), \
        hashlib.sha256(raw).hexdigest()


def tuning_document(problem, result, continuous_check: dict | None = None) -> dict:
    """The tune stage's file: the controller with the problem's hash and the design record."""
    acts, sens = problem.actuators, problem.sensors
    modal = problem.tuning.loop == "modal"
    js = {"problem": problem.name, "problem_sha256": problem_hash(problem),
          "actuator": "modal" if modal else problem.tuning.actuator or acts[0].name,
          "sensor": "modal" if modal else problem.tuning.sensor or sens[0].name,
          **result.to_json()}
    if continuous_check is not None:
        js["continuous_check"] = {**continuous_check, "zeta1_discrete": result.nominal_zeta1}
    return json_safe(js)  # a score that could not be computed (e.g. −inf) is written as null


def controller_for(problem, js, source: str) -> Controller:
    """A parsed tuning file on the problem it was tuned for (hash checked)."""
    tc = TunedController.from_json(js, source)
    tc.check_problem(problem)
    return tc.choice(problem)
