"""The identification stage: stiffness from frequencies, modes and damping from
measurement records, and the problem updated with what pairs with the model.

``identify(problem, record_files)`` reads nothing but the records it is given, prints
nothing, and returns an :class:`IdentificationResult`; the CLI writes it. Modes are found
in each record first (:mod:`ribbonopt.identify.survey`), then paired with the model's
(:mod:`ribbonopt.identify.pairing`); only paired modes reach the problem file, and
only from records that match the model as a set. A record that does not match refuses
the whole identification: nothing of it is written (``IdentificationResult.refused``).
The fitted stiffness takes the problem's values as priors; what the data do not
identify keeps its prior (:mod:`ribbonopt.identify.parameters`). A modal bridge
(``[bridge] kind = "modal"``) has nothing to fit: its records' modes pair with its
retained modes and only their damping is written (docs/modal-bridge.md).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.geometry.parameters import PARAMETER_NAMES
from ribbonopt.identify.determined import why_undetermined
from ribbonopt.identify.frequencies import FrequencyFit, fit_frequencies
from ribbonopt.identify.pairing import Pairing, RecordMatch, match_record, pair_modes
from ribbonopt.identify.parameters import FittedParameter, declared_uncertainty, judge_parameters
from ribbonopt.identify.records import Record, read_records
from ribbonopt.identify.survey import MeasuredMode, RecordAnalysis, analyse_record
from ribbonopt.io.toml_write import dumps
from ribbonopt.model.analysis import analyse_model, build_chain
from ribbonopt.model.chain import nominal_parameters
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["IdentificationResult", "identify", "combine_modes", "updated_problem", "UnpairedMode", "parse_modes"]


@dataclass(frozen=True)
class UnpairedMode:
    source: str
    mode: MeasuredMode
    reason: str

    def to_json(self) -> dict:
        return {"file": self.source, "frequency_hz": self.mode.frequency_hz,
                "zeta": None if not math.isfinite(self.mode.zeta) else self.mode.zeta,
                "shape": self.mode.shape.tolist(), "reason": self.reason}


@dataclass(frozen=True)
class IdentificationResult:
    """Everything the stage found.

    ``modal_damping`` maps a model mode (1-based) to its combined estimate
    ``{"zeta", "ci95", "frequency_hz", "frequency_ci95_hz", "estimates", "spread", "methods"}``.
    ``missing`` lists what was asked for and not estimated (the CLI exits 1 then).
    ``matches`` holds the verdict on each record against the model as a set; when any
    record does not match, the identification is ``refused`` and no identified problem
    is written. ``rejected_damping`` maps a model mode to the combined estimate that was
    not written because its interval is too wide.
    """

    problem: Problem
    frequency_fit: FrequencyFit | None
    analyses: tuple[RecordAnalysis, ...]
    pairings: tuple[tuple[Pairing, ...], ...]  # per analysis, per measured mode
    modal_damping: dict
    unpaired: tuple[UnpairedMode, ...]
    model_hz: np.ndarray
    model_types: tuple[str, ...]
    warnings: tuple[str, ...]
    missing: tuple[str, ...]
    #: the problem with what was identified, as parsed TOML (named ``<name>_identified``)
    updated_raw: dict
    updated_header: str = ""
    parameters: tuple[FittedParameter, ...] = ()
    matches: tuple[RecordMatch, ...] = ()  # per analysis
    rejected_damping: dict = field(default_factory=dict)
    asked_modes: tuple[int, ...] | None = None  # model modes asked for; None: all
    #: posterior intervals of the identified parameters as [tuning] keys (declared or not)
    declared: dict = field(default_factory=dict)

    @property
    def refused(self) -> bool:
        """A record does not match the model: nothing may be written from it."""
        return any(not m.matches for m in self.matches)

    @property
    def updated_toml(self) -> str:
        """The identified problem file's text, as if written beside the original (see
        :meth:`updated_toml_in`)."""
        src = self.problem.source_file
        return self.updated_toml_in(Path(src).parent if src else Path.cwd())

    def updated_toml_in(self, folder: str | Path) -> str:
        """The identified problem file's text for ``folder``: the original file with the
        identified values put in, its comments and layout kept (tomlkit); written afresh,
        without comments, only when the original cannot be read or edited faithfully. The
        original's ``#:schema`` line stays first, its relative path re-pointed from ``folder``."""
        from ribbonopt.io.toml_edit import edited_toml, with_schema_directive

        src = self.problem.source_file
        text = edited_toml(src, self.problem.raw, self.updated_raw, self.updated_header) if src else None
        if text is None:
            text = dumps(self.updated_raw, self.updated_header + "\nComments of the original file are not carried over.")
        return with_schema_directive(text, src, folder)

    @property
    def records(self) -> tuple[Record, ...]:
        return tuple(a.record for a in self.analyses)

    def to_json(self) -> dict:
        return {
            "problem": self.problem.name,
            "frequency_fit": None if self.frequency_fit is None else self.frequency_fit.to_json(),
            "parameters": [q.to_json() for q in self.parameters],
            "declared_uncertainty": self.declared,
            "records": [dict(a.record.provenance(), analysis=a.to_json(),
                             pairing=[{"measured": p.measured + 1, "model_mode": p.model_mode,
                                       "frequency_error": None if not math.isfinite(p.frequency_error) else p.frequency_error,
                                       "mac": None if not math.isfinite(p.mac) else p.mac, "reason": p.reason}
                                      for p in pr],
                             **({"match": mt.to_json()} if mt is not None else {}))
                        for a, pr, mt in zip(self.analyses, self.pairings,
                                             self.matches or (None,) * len(self.analyses))],
            "refused": self.refused,
            "asked_modes": None if self.asked_modes is None else list(self.asked_modes),
            "modal_damping": {str(k): v for k, v in self.modal_damping.items()},
            "rejected_damping": {str(k): v for k, v in self.rejected_damping.items()},
            "unpaired_modes": [u.to_json() for u in self.unpaired],
            "model_frequencies_hz": self.model_hz.tolist(),
            "model_mode_types": list(self.model_types),
            "warnings": list(self.warnings),
            "missing": list(self.missing),
        }


def combine_modes(items: list[tuple[int, MeasuredMode]]) -> dict:
    """Per model mode: the inverse-variance mean over records of the paired estimates."""
    by_mode: dict[int, list[MeasuredMode]] = {}
    for k, m in items:
        if m.estimated:
            by_mode.setdefault(k, []).append(m)
    out = {}
    for mode, ms in sorted(by_mode.items()):
        z = np.array([m.zeta for m in ms])
        f = np.array([m.frequency_hz for m in ms])
        sz = np.array([_sd(m.zeta_ci95, m.zeta) for m in ms])
        sf = np.array([_sd(m.frequency_ci95_hz, m.frequency_hz) for m in ms])
        wz, wf = 1 / sz**2, 1 / sf**2
        zbar, s = float(np.sum(wz * z) / wz.sum()), float(1 / math.sqrt(wz.sum()))
        fbar, sfb = float(np.sum(wf * f) / wf.sum()), float(1 / math.sqrt(wf.sum()))
        if len(ms) == 1:  # keep a single record's own (possibly drift-widened, asymmetric) interval
            zci, fci = list(ms[0].zeta_ci95), list(ms[0].frequency_ci95_hz)
        else:
            zci, fci = [zbar - 1.96 * s, zbar + 1.96 * s], [fbar - 1.96 * sfb, fbar + 1.96 * sfb]
        out[mode] = {"zeta": zbar, "ci95": zci, "frequency_hz": fbar, "frequency_ci95_hz": fci, "estimates": len(ms),
                     "spread": float(np.ptp(z)) if len(ms) > 1 else 0.0,
                     "methods": sorted({m.method for m in ms})}
    return out


def _sd(ci, v) -> float:
    lo, hi = ci
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return max(abs(v), 1e-12)  # no interval: the estimate counts, with little weight
    return (hi - lo) / (2 * 1.96)


def updated_problem(problem: Problem, params, modal: dict, *, configuration: str | None = None,
                    declared: dict | None = None, declare_note: str = "",
                    frequencies_hz: dict | None = None) -> tuple[dict, str]:
    """(parsed TOML, header) of the problem with the written parameter values
    (:class:`~ribbonopt.identify.parameters.FittedParameter`), the modal damping and the
    ``declared`` ``[tuning]`` ranges (``declare_note``: why some were not declared);
    ``frequencies_hz`` (a modal bridge's mode → Hz) replaces those modes' frequencies."""
    raw = copy.deepcopy(problem.raw)
    br = raw.setdefault("bridge", {})
    notes = []
    params = tuple(params or ())
    changed = [q for q in params if q.identified]
    for q in changed:
        if q.name == "prestress_N":
            br["prestress_N"] = float(q.written)
        elif q.name == "bearing_stiffness_N_per_m":
            br.pop("ribbon_EA_N", None)
            br["bearing_stiffness_N_per_m"] = float(q.written)
        elif q.name == "railing_stiffness_Nm_per_rad":
            br["railing_stiffness_Nm_per_rad"] = float(q.written)
        elif q.name == "mass_scale":
            s = float(q.written)
            for key in ("total_mass_kg", "plate_masses_kg", "plate_inertias_kgm2"):
                if key in br:
                    br[key] = [v * s for v in br[key]] if isinstance(br[key], list) else br[key] * s
    if params:
        if changed:
            notes.append(f"stiffness fitted to '{configuration}' with the problem's values as priors ("
                         + ", ".join(q.name for q in changed) + ")")
        kept = [q for q in params if not q.identified]
        if kept:
            notes.append("not identified by the data, kept at the problem's value: " + ", ".join(
                f"{q.name} (posterior 95 % [{q.ci95[0]:.4g}, {q.ci95[1]:.4g}]: {q.why_not_identified})" for q in kept))
        if declared:
            raw.setdefault("tuning", {}).update(declared)
            notes.append("the identified parameters' 95 % intervals declared as the tuning's plant uncertainty ("
                         + ", ".join(declared) + ")")
        if declare_note:
            notes.append(declare_note)
    if problem.bridge.kind == "modal" and (modal or frequencies_hz):
        notes.append(_write_modal_damping(raw, problem, modal, frequencies_hz or {}))
    elif modal:
        dm = raw.setdefault("damping", {})
        if dm.get("model", "modal") == "modal":
            ratios = list(dm.get("ratios_percent", []))
            n = max(len(ratios), max(modal))
            ratios = ratios + [ratios[-1] if ratios else 0.5] * (n - len(ratios))
            for mode, v in modal.items():
                ratios[mode - 1] = round(100 * v["zeta"], 5)
            dm["ratios_percent"] = ratios
            methods = sorted({x for v in modal.values() for x in v.get("methods", [])})
            dm["source"] = (f"ribbonopt identify: {', '.join(methods) or 'records'} (modes "
                            + ", ".join(str(m) for m in sorted(modal)) + " paired with the model), the rest as before")
            notes.append("modal damping from measurement records")
    raw["name"] = f"{problem.name}_identified"
    header = (f"{problem.name} with identified parameters, written by 'ribbonopt identify'.\n"
              f"From {problem.source_file}: " + "; ".join(notes or ["nothing identified"]) + ".")
    return raw, header


#: [bridge] keys of a modal bridge that name a file, relative to the problem file
_MODAL_FILE_KEYS = ("shapes_csv", "uff_file", "identification")


def _write_modal_damping(raw: dict, problem: Problem, modal: dict, frequencies_hz: dict) -> str:
    """Each paired mode's identified damping into the modal ``[bridge]`` (the retained
    modes' ``damping_percent``: per ``[[bridge.modes]]`` entry, or the bridge's list where
    a universal file or an identification gives the modes); the frequencies stay the
    bridge's own unless ``frequencies_hz`` gives some (then the modal masses and shapes
    stay, so the modal stiffness follows the frequency). The files the bridge names are
    made absolute: the identified problem is written elsewhere. Returns the note for the
    file's header."""
    br = raw["bridge"]
    base = Path(problem.source_file).parent if problem.source_file else Path.cwd()
    for k in _MODAL_FILE_KEYS:
        if isinstance(br.get(k), str) and not Path(br[k]).is_absolute():
            br[k] = str((base / br[k]).resolve())
    mass = br.get("added_mass")
    if isinstance(mass, dict) and isinstance(mass.get("identification"), str) and not Path(mass["identification"]).is_absolute():
        mass["identification"] = str((base / mass["identification"]).resolve())
    percent = [100 * m.damping_ratio for m in problem.bridge.modes]
    for mode, v in modal.items():
        percent[mode - 1] = round(100 * v["zeta"], 5)
    table = isinstance(br.get("modes"), list) and not any(k in br for k in ("uff_file", "identification"))
    if table:
        for k, (entry, value) in enumerate(zip(br["modes"], percent)):
            entry["damping_percent"] = value
            if k + 1 in frequencies_hz:  # only a table's modes: a file's frequencies are refused before
                entry["frequency_hz"] = round(float(frequencies_hz[k + 1]), 6)
    else:
        br["damping_percent"] = percent
    methods = sorted({x for v in modal.values() for x in v.get("methods", [])})
    done = ", ".join(str(m) for m in sorted(modal)) or "none"
    tuned = ", ".join(str(m) for m in sorted(frequencies_hz))
    what = f"damping of mode(s) {done}" + (f", frequencies of mode(s) {tuned}" if tuned else "")
    br["source"] = (str(br.get("source", "")) + "; " if br.get("source") else "") + (
        f"{what} by ribbonopt identify ({', '.join(methods) or 'records'})")
    kept = "modal masses and shapes" if tuned else "frequencies, modal masses and shapes"
    return (f"modal damping of mode(s) {done} from measurement records (damping_percent)"
            + (f" and the records' frequencies of mode(s) {tuned} ([identification] modal_frequencies)" if tuned else "")
            + f"; the {kept} kept as the bridge gives them (no prestress or stiffness is fitted on a modal bridge)")


def parse_modes(text: str) -> tuple[int, ...]:
    """``"1,2,5"`` or ``"1-3,5"`` → (1, 2, 3, 5) (for ``--modes``); ProblemError otherwise."""
    out: list[int] = []
    try:
        for part in str(text).split(","):
            a, _, b = part.strip().partition("-")
            lo, hi = int(a), int(b) if b else int(a)
            if lo < 1 or hi < lo:
                raise ValueError
            out += range(lo, hi + 1)
    except ValueError:
        raise ProblemError(f"value {text!r} must list mode numbers ≥ 1, like 1,2,3 or 1-3", key="--modes") from None
    return tuple(sorted(set(out)))


def _asked_modes(problem: Problem, modes, key: str, n_measured: int | None, n_model: int) -> tuple[int, ...] | None:
    """The modes asked for, checked against what exists (measured modes where there is a fit)."""
    if modes is None:
        return None
    modes = tuple(int(m) for m in modes)
    top, what = (n_measured, f"measured mode (1–{n_measured})") if n_measured else (n_model, f"model mode (1–{n_model})")
    bad = [m for m in modes if not 1 <= m <= top]
    if bad or not modes:
        raise ProblemError(f"value {list(modes)}: mode {bad[0] if bad else '(none)'} is not a {what}; allowed: "
                           f"mode numbers 1 to {top}", file=problem.source_file if key != "--modes" else None, key=key)
    return modes


def _visibility(layout, shapes_at_channels: np.ndarray, all_shapes: np.ndarray) -> np.ndarray:
    """Per mode: largest |value| at the channels over the largest on the deck."""
    deck = layout.mirror_rows()[0] @ all_shapes
    return np.max(np.abs(shapes_at_channels), axis=0) / np.maximum(np.max(np.abs(deck), axis=0), 1e-300)


def _channel_positions(problem: Problem, rec: Record) -> list[float] | None:
    known = dict(problem.identification.channel_positions_m)
    known.update({sn.name: sn.position_m for sn in problem.sensors if sn.name not in known})
    if problem.bridge.kind == "modal":  # a bridge made from an identification names its channels' places
        given = (problem.raw.get("bridge") or {}).get("channel_positions_m") or {}
        known.update({c: float(x) for c, x in given.items() if c not in known and isinstance(x, (int, float))})
    pos = [known.get(c) for c in rec.channels]
    return None if any(p is None for p in pos) else pos


def _modal_configuration(problem: Problem, asked: str | None, record_files) -> None:
    """A modal bridge's frequencies are data (an FE model's, or an earlier identification's):
    nothing is fitted to measured frequencies, only records' modes are paired and their
    damping (and, asked for, their frequencies) written. Asking for a fit is refused; so
    is an identification with no records, and frequencies for modes a file gives."""
    br = problem.raw.get("bridge") or {}
    given_by = next((k for k in ("uff_file", "identification") if k in br), None)
    if problem.identification.modal_frequencies == "identified" and given_by:
        raise ProblemError(f"value 'identified': the modes come from [bridge] {given_by}, which gives their "
                           "frequencies; allowed here: 'keep' (or make the bridge from this identification, "
                           "[bridge] identification = …, which takes the records' frequencies with their shapes)",
                           file=problem.source_file, key="identification.modal_frequencies")
    if asked is not None:
        raise ProblemError(f"configuration {asked!r}: a bridge of kind 'modal' has no prestress or stiffness to "
                           "fit to measured frequencies (its frequencies are the retained modes' own); identify "
                           "its damping from records and leave [identification] configuration out",
                           file=problem.source_file, key="identification.configuration")
    if not record_files:
        raise ProblemError("nothing to identify: a bridge of kind 'modal' is identified from records (its modes' "
                           "damping); give at least one record", file=problem.source_file, key="records")
    return None


def identify(problem: Problem, record_files=(), *, configuration: str | None = None, channel: str | None = None,
             band_hz=None, method: str | None = None, modes=None, units=None, resample: bool | None = None,
             progress=None, kind: str | None = None) -> IdentificationResult:
    """Fit stiffness to the problem's measured frequencies and find, estimate and pair
    the modes of every record.

    Parameters
    ----------
    problem : Problem
    record_files : sequence of path
        Measurement records, hammer, release or ambient, each in a format of
        :data:`ribbonopt.identify.readers.FORMATS`.
    configuration : str, optional
        Which measured frequencies to fit (default ``[identification] configuration``).
    channel : str, optional
        Analyse only this channel of each record; of any quantity (a strain, force or
        displacement channel is analysed by SSI under ``method="auto"``).
    band_hz : (float, float), optional
        Band (Hz) the modes are looked for in (default ``[identification] band_hz``).
    method : {"auto", "decay", "ssi"}, optional
    modes : sequence of int, optional
        The modes to identify (``--modes``; default ``[identification] modes``, else all):
        the measured frequencies fitted, and the model modes whose damping is written.
    units : sequence of str, optional
        Every column's unit, time first, for text records without a header line.
    resample : bool, optional
        Interpolate jittered time stamps onto a uniform grid (default ``[identification] resample``).
    progress : callable(str), optional
    kind : {"auto", "hammer", "release", "forced", "ambient"}, optional
        The records' kind (``--kind``; default ``[identification] kind``, else "auto");
        "auto" tells it from each record's signal.
    """
    say = progress or (lambda s: None)
    spec = problem.identification
    band = tuple(band_hz or spec.band_hz)
    how = method or spec.method
    kind = kind or spec.kind
    warnings: list[str] = []
    chain = build_chain(problem)
    modal_bridge = problem.bridge.kind == "modal"
    conf = configuration or spec.configuration or problem.compare_with
    key = "--modes" if modes is not None else "identification.modes"
    modes = modes if modes is not None else spec.modes
    fit, params = None, ()
    if modal_bridge:
        conf = _modal_configuration(problem, configuration or spec.configuration, record_files)
    elif spec.modal_frequencies != "keep":
        raise ProblemError(f"value {spec.modal_frequencies!r}: only a bridge of kind 'modal' takes its frequencies "
                           "as data; the plate chain's follow from the fitted stiffness; allowed: 'keep'",
                           file=problem.source_file, key="identification.modal_frequencies")
    else:
        u0 = np.array([a.pretension_N for a in problem.actuators], float)
        m0 = np.zeros(3 * chain.layout.n_plates)
        p0 = nominal_parameters(problem.bridge)
    if conf is not None:
        try:
            meas = problem.measurement(conf)
        except KeyError:
            allowed = ", ".join(m.configuration for m in problem.frequency_measurements) or "(none)"
            raise ProblemError(f"configuration {conf!r} has no measured frequencies; allowed: {allowed}",
                               file=problem.source_file, key="identification.configuration") from None
        asked = _asked_modes(problem, modes, key, len(meas.values_hz), chain.n_dof)
        say(f"fitting {', '.join(spec.fit)} to '{conf}'")
        kw = dict(configuration=conf, measured_types=spec.mode_types, modes=asked, prior_sd=dict(spec.prior_sd),
                  frequency_sd=spec.frequency_sd)
        fit = fit_frequencies(chain, p0, u0, m0, meas.values_hz, fit=spec.fit, **kw)
        warnings += [f"frequency fit: {w}" for w in fit.warnings]
        params = judge_parameters(fit)
        held = [q for q in params if not q.identified]
        for q in held:
            warnings.append(f"{q.name} is not identified by the data ({q.why_not_identified}: posterior "
                            f"{q.posterior:.4g}, 95 % [{q.ci95[0]:.4g}, {q.ci95[1]:.4g}]); it keeps its prior value "
                            f"{q.prior:.4g} in the identified problem, and no uncertainty is declared for it")
        for q in params:
            if q.identified and math.isfinite(q.narrowing) and q.narrowing > 0.9:
                warnings.append(f"{q.name}: the data barely narrow its prior (posterior interval {100 * q.narrowing:.0f} % "
                                "of the prior's): its value and interval are mostly the prior's")
        free = tuple(q.name for q in params if q.identified)
        if held and free:  # the identified ones refitted with the others held at their prior
            cond = fit_frequencies(chain, p0, u0, m0, meas.values_hz, fit=free, **kw)
            written = dict(zip(cond.parameters, cond.values))
            params = tuple(q if not q.identified else replace(q, written=float(written[q.name])) for q in params)
        # the model the records are paired with is the one written
        p_fit = p0.copy()
        for q in params:
            p_fit[PARAMETER_NAMES.index(q.name)] = q.written
        # model mode numbers asked for: the partners of the measured modes asked for
        asked_model = None if asked is None else tuple(sorted(fit.paired_modes[m - 1] + 1 for m in asked))
    elif not record_files:
        raise ProblemError("nothing to identify: no measured frequencies in the problem and no records",
                           file=problem.source_file, key="measurements")
    else:
        asked_model = _asked_modes(problem, modes, key, None, chain.n_dof)
        p_fit = None if modal_bridge else p0
    res = analyse_model(problem, PedestrianScenario("empty"), chain=chain, p=p_fit)
    model_hz = np.asarray(res.modes.frequencies_hz, float)
    for k in spec.damping_modes or ():
        if asked_model is not None and k not in asked_model:
            raise ProblemError(f"value {list(spec.damping_modes)}: mode {k} is not among the modes asked for "
                               f"{list(asked_model)}; allowed: those", file=problem.source_file,
                               key="identification.damping_modes")
    analyses, pairings, matches, paired_items, unpaired, missing = [], [], [], [], [], []
    for path in record_files:
        say(f"reading {path}")
        for rec in read_records(path, mains_hz=spec.mains_hz, channels=[channel] if channel else None, units=units,
                                resample=spec.resample if resample is None else resample, max_frequency_hz=band[1]):
            if channel is not None and channel not in rec.channels:
                raise ProblemError(f"no channel {channel!r}; channels: {', '.join(rec.channels)}", file=rec.source,
                                   key="channel")
            warnings += [f"{rec.source}: {n}" for n in rec.notes]
            say(f"finding the modes of {rec.source}")
            # a strain (force, displacement …) channel shows the modes, not free-decay accelerations: SSI
            how_rec = "ssi" if how == "auto" and channel and rec.quantity(channel) != "acceleration" else how
            an = analyse_record(rec, band_hz=band, method=how_rec, mains_hz=spec.mains_hz,
                                channels=[channel] if channel else None, kind=kind)
            analyses.append(an)
            warnings += [f"{rec.source}: {n}" for n in an.notes]
            pos = _channel_positions(problem, rec)
            names = [channel] if channel else list(rec.channels)
            shapes, visibility = None, None
            if pos is not None:
                rows = res.chain.layout.interpolation_matrix([pos[rec.channels.index(c)] for c in names])
                visibility = _visibility(res.chain.layout, rows @ res.modes.shapes, res.modes.shapes)
                if len(names) >= 2:
                    shapes = rows @ res.modes.shapes
            mf = [m.frequency_hz for m in an.modes]
            ms = np.column_stack([m.shape for m in an.modes]) if an.modes else None
            pr = tuple(pair_modes(mf, model_hz, measured_shapes=ms, model_shapes=shapes,
                                  tolerance=spec.pairing_tolerance, tolerance_with_shape=spec.pairing_tolerance_with_shape,
                                  min_mac=spec.min_mac))
            pairings.append(pr)
            # the free vibration starts at the first impact (each later one starts another)
            start = min([an.analysed_from_s, *an.excitation.times_s[:1]])
            verdict = match_record(pr, model_hz, band_hz=an.band_hz, length_s=rec.duration_s - start,
                                   asked=asked_model, visibility=visibility)
            matches.append(verdict)
            if not verdict.matches:
                missing.append(f"{rec.source} does not match this model: {verdict.reason}; nothing is written from "
                               "the identification (no identified problem file)")
            for p, m in zip(pr, an.modes):
                if not m.estimated and p.model_mode is None:
                    missing.append(f"{rec.source}: a mode at {m.frequency_hz:.4g} Hz was found (stable in SSI) but not "
                                   f"estimated: {m.problem}")
                if p.model_mode is None:
                    unpaired.append(UnpairedMode(rec.source, m, p.reason))
                    warnings.append(f"{rec.source}: a mode at {m.frequency_hz:.4g} Hz"
                                    + (f" (ζ {100 * m.zeta:.3g} %)" if math.isfinite(m.zeta) else "")
                                    + f" is not in the model: {p.reason}; not written into the problem file")
                elif not m.estimated:
                    missing.append(f"{rec.source}: model mode {p.model_mode} ({m.frequency_hz:.4g} Hz) was found but "
                                   f"not estimated: {m.problem}")
                elif verdict.matches and (asked_model is None or p.model_mode in asked_model):
                    paired_items.append((p.model_mode, m))
            if not an.modes:
                missing.append(f"{rec.source}: no mode found in {band[0]:g}–{band[1]:g} Hz ({an.kind} record)")
    combined = combine_modes(paired_items)
    modal, rejected = {}, {}
    for mode, v in combined.items():
        why = why_undetermined(v["zeta"], v["ci95"])
        if why:
            rejected[mode] = dict(v, why_not_written=why)
            lo, hi = v["ci95"]
            warnings.append(f"mode {mode}: damping ζ = {100 * v['zeta']:.3g} % with 95 % interval "
                            f"[{100 * lo:.3g}, {100 * hi:.3g}] % is not written ({why})")
        else:
            modal[mode] = v
    if record_files and analyses and not paired_items and not missing:
        missing.append("no mode found in the records pairs with a model mode (see the unpaired modes): nothing "
                       "was identified from the records")
    for k in spec.damping_modes or ():
        if record_files and k not in modal:
            missing.append(f"model mode {k} ([identification] damping_modes) got no damping estimate from the records"
                           + (f" that could be written ({rejected[k]['why_not_written']})" if k in rejected else ""))
    for mode, v in modal.items():
        if v["estimates"] > 1 and v["spread"] > 0.3 * v["zeta"]:
            warnings.append(f"mode {mode}: the estimates of ζ spread by {100 * v['spread']:.3g} % of critical across "
                            "records (more than 30 % of the mean)")
    declared = declared_uncertainty(params)  # the data's own; the problem's ranges are joined when written
    declare_note = ""
    if declared and problem.tuning.multimode:
        # the multivariable tuning refuses declared plant uncertainty (problem/tuning_reader.py)
        declare_note = ("the identified parameters' 95 % intervals (" + ", ".join(f"{k} {v}" for k, v in declared.items())
                        + ") are not declared: the multivariable tuning (target_modes) does not yet take plant "
                        "uncertainty")
        warnings.append(declare_note)
    frequencies = None
    if modal_bridge and spec.modal_frequencies == "identified":
        frequencies = {k: v["frequency_hz"] for k, v in combined.items()}  # a wide ζ interval leaves f narrow
        new = [frequencies.get(k + 1, m.frequency_hz) for k, m in enumerate(problem.bridge.modes)]
        if any(b <= a for a, b in zip(new, new[1:])):
            warnings.append("the records' frequencies (" + ", ".join(f"{f:.4g}" for f in new) + " Hz with the "
                            "bridge's for modes not identified) do not increase; the bridge's frequencies are kept")
            frequencies = None
    elif modal_bridge:
        for mode, v in modal.items():
            given = problem.bridge.modes[mode - 1].frequency_hz
            if abs(v["frequency_hz"] / given - 1) > 0.01:
                warnings.append(f"mode {mode}: the records give {v['frequency_hz']:.4g} Hz against the bridge's "
                                f"{given:.4g} Hz ({100 * (v['frequency_hz'] / given - 1):+.2g} %); the identified "
                                "problem keeps the bridge's frequencies (a modal bridge's frequencies are its data; "
                                "[identification] modal_frequencies = \"identified\" writes the records')")
    raw, header = updated_problem(problem, params, modal, configuration=conf, frequencies_hz=frequencies,
                                  declared=None if declare_note else declared_uncertainty(params, problem.tuning),
                                  declare_note=declare_note)
    return IdentificationResult(problem, fit, tuple(analyses), tuple(pairings), modal, tuple(unpaired), model_hz,
                                res.modes.types, tuple(warnings), tuple(missing), raw, header, params, tuple(matches),
                                rejected, asked_model, declared)
