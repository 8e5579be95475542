"""The identification stage: stiffness from frequencies, modes and damping from
measurement records, and the problem updated with what pairs with the model.

``identify(problem, record_files)`` reads nothing but the records it is given, prints
nothing, and returns an :class:`IdentificationResult`; the CLI writes it. Modes are found
in each record first (:mod:`ribbonopt.identify.survey`), then paired with the model's
(:mod:`ribbonopt.identify.pairing`); only paired modes reach the problem file.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.identify.frequencies import FrequencyFit, fit_frequencies
from ribbonopt.identify.pairing import Pairing, pair_modes
from ribbonopt.identify.records import Record, read_records
from ribbonopt.identify.survey import MeasuredMode, RecordAnalysis, analyse_record
from ribbonopt.io.toml_write import dumps
from ribbonopt.model.analysis import analyse_model, build_chain
from ribbonopt.model.chain import nominal_parameters
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["IdentificationResult", "identify", "combine_modes", "updated_problem", "UnpairedMode"]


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
            "records": [dict(a.record.provenance(), analysis=a.to_json(),
                             pairing=[{"measured": p.measured + 1, "model_mode": p.model_mode,
                                       "frequency_error": None if not math.isfinite(p.frequency_error) else p.frequency_error,
                                       "mac": None if not math.isfinite(p.mac) else p.mac, "reason": p.reason}
                                      for p in pr])
                        for a, pr in zip(self.analyses, self.pairings)],
            "modal_damping": {str(k): v for k, v in self.modal_damping.items()},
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


#: A fitted parameter whose 95 % interval reaches further than this fraction of its value
#: either way was not identified by the data: it is not declared as plant uncertainty
#: (a controller for a bridge known that poorly is no design), and the header says so.
MAX_DECLARED_HALF_WIDTH = 0.5


def _declared_intervals(fit: FrequencyFit) -> tuple[dict, list[str]]:
    """(``[tuning]`` keys that declare the fitted parameters' 95 % intervals as the plant
    uncertainty the controller must bear (control/plant_variants.py), the parameters left
    out because their interval is wider than :data:`MAX_DECLARED_HALF_WIDTH`)."""
    out, wide = {}, []
    for name, v, (lo, hi) in zip(fit.parameters, fit.values, fit.ci95):
        v, lo, hi = float(v), float(lo), float(hi)
        if name not in ("prestress_N", "bearing_stiffness_N_per_m", "mass_scale"):
            continue
        if not (math.isfinite(lo) and math.isfinite(hi)) or v <= 0 or \
                max(v - lo, hi - v) > MAX_DECLARED_HALF_WIDTH * v:
            wide.append(f"{name} [{lo:.4g}, {hi:.4g}]")
            continue
        lo, hi = min(lo, v), max(hi, v)
        if name == "prestress_N":
            out["prestress_range_N"] = [lo, hi]
        elif name == "bearing_stiffness_N_per_m":
            out["bearing_stiffness_range_N_per_m"] = [lo, hi]
        elif name == "mass_scale":  # the masses are written scaled: the factor is relative to them
            out["mass_scale_range"] = [lo / v, hi / v]
    return out, wide


def updated_problem(problem: Problem, fit: FrequencyFit | None, modal: dict) -> tuple[dict, str]:
    """(parsed TOML, header) of the problem with the fitted stiffness and the modal damping."""
    raw = copy.deepcopy(problem.raw)
    br = raw.setdefault("bridge", {})
    notes = []
    if fit is not None:
        vals = dict(zip(fit.parameters, fit.values))
        if "prestress_N" in vals:
            br["prestress_N"] = float(vals["prestress_N"])
        if "bearing_stiffness_N_per_m" in vals:
            br.pop("ribbon_EA_N", None)
            br["bearing_stiffness_N_per_m"] = float(vals["bearing_stiffness_N_per_m"])
        if "railing_stiffness_Nm_per_rad" in vals:
            br["railing_stiffness_Nm_per_rad"] = float(vals["railing_stiffness_Nm_per_rad"])
        if "mass_scale" in vals:
            s = float(vals["mass_scale"])
            for key in ("total_mass_kg", "plate_masses_kg", "plate_inertias_kgm2"):
                if key in br:
                    br[key] = [v * s for v in br[key]] if isinstance(br[key], list) else br[key] * s
        notes.append(f"stiffness fitted to '{fit.configuration}' ({', '.join(fit.parameters)})")
        declared, wide = _declared_intervals(fit)
        if declared:
            raw.setdefault("tuning", {}).update(declared)
            notes.append("their 95 % intervals declared as the tuning's plant uncertainty ("
                         + ", ".join(declared) + ")")
        if wide:
            notes.append("not identified well enough to declare (95 % interval wider than "
                         f"±{100 * MAX_DECLARED_HALF_WIDTH:g} %): " + ", ".join(wide))
    if modal:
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


def _channel_positions(problem: Problem, rec: Record) -> list[float] | None:
    known = dict(problem.identification.channel_positions_m)
    known.update({sn.name: sn.position_m for sn in problem.sensors if sn.name not in known})
    pos = [known.get(c) for c in rec.channels]
    return None if any(p is None for p in pos) else pos


def identify(problem: Problem, record_files=(), *, configuration: str | None = None, channel: str | None = None,
             band_hz=None, method: str | None = None, units=None, resample: bool | None = None,
             progress=None) -> IdentificationResult:
    """Fit stiffness to the problem's measured frequencies and find, estimate and pair
    the modes of every record.

    Parameters
    ----------
    problem : Problem
    record_files : sequence of path
        Measurement records (CSV, LabVIEW .lvm/.tdms, UFF 58), hammer, release or ambient.
    configuration : str, optional
        Which measured frequencies to fit (default ``[identification] configuration``).
    channel : str, optional
        Analyse only this channel of each record; of any quantity (a strain, force or
        displacement channel is analysed by SSI under ``method="auto"``).
    band_hz : (float, float), optional
        Band (Hz) the modes are looked for in (default ``[identification] band_hz``).
    method : {"auto", "decay", "ssi"}, optional
    units : sequence of str, optional
        Every column's unit, time first, for text records without a header line.
    resample : bool, optional
        Interpolate jittered time stamps onto a uniform grid (default ``[identification] resample``).
    progress : callable(str), optional
    """
    say = progress or (lambda s: None)
    spec = problem.identification
    band = tuple(band_hz or spec.band_hz)
    how = method or spec.method
    warnings: list[str] = []
    chain = build_chain(problem)
    u0 = np.array([a.pretension_N for a in problem.actuators], float)
    m0 = np.zeros(3 * chain.layout.n_plates)
    p0 = nominal_parameters(problem.bridge)
    conf = configuration or spec.configuration or problem.compare_with
    fit = None
    if conf is not None:
        try:
            meas = problem.measurement(conf)
        except KeyError:
            allowed = ", ".join(m.configuration for m in problem.frequency_measurements) or "(none)"
            raise ProblemError(f"configuration {conf!r} has no measured frequencies; allowed: {allowed}",
                               file=problem.source_file, key="identification.configuration") from None
        say(f"fitting {', '.join(spec.fit)} to '{conf}'")
        fit = fit_frequencies(chain, p0, u0, m0, meas.values_hz, configuration=conf, fit=spec.fit,
                              measured_types=spec.mode_types, modes=spec.modes)
        warnings += [f"frequency fit: {w}" for w in fit.warnings]
    elif not record_files:
        raise ProblemError("nothing to identify: no measured frequencies in the problem and no records",
                           file=problem.source_file, key="measurements")
    p_fit = fit.p_full if fit is not None else p0
    res = analyse_model(problem, PedestrianScenario("empty"), chain=chain, p=p_fit)
    model_hz = np.asarray(res.modes.frequencies_hz, float)
    analyses, pairings, paired_items, unpaired, missing = [], [], [], [], []
    for path in record_files:
        say(f"reading {path}")
        for rec in read_records(path, mains_hz=spec.mains_hz, channels=[channel] if channel else None, units=units,
                                resample=spec.resample if resample is None else resample):
            if channel is not None and channel not in rec.channels:
                raise ProblemError(f"no channel {channel!r}; channels: {', '.join(rec.channels)}", file=rec.source,
                                   key="channel")
            warnings += [f"{rec.source}: {n}" for n in rec.notes]
            say(f"finding the modes of {rec.source}")
            # a strain (force, displacement …) channel shows the modes, not free-decay accelerations: SSI
            how_rec = "ssi" if how == "auto" and channel and rec.quantity(channel) != "acceleration" else how
            an = analyse_record(rec, band_hz=band, method=how_rec, mains_hz=spec.mains_hz,
                                channels=[channel] if channel else None)
            analyses.append(an)
            warnings += [f"{rec.source}: {n}" for n in an.notes]
            pos = _channel_positions(problem, rec)
            names = [channel] if channel else list(rec.channels)
            shapes = None
            if pos is not None and len(names) >= 2:
                rows = res.chain.layout.interpolation_matrix([pos[rec.channels.index(c)] for c in names])
                shapes = rows @ res.modes.shapes
            mf = [m.frequency_hz for m in an.modes]
            ms = np.column_stack([m.shape for m in an.modes]) if an.modes else None
            pr = tuple(pair_modes(mf, model_hz, measured_shapes=ms, model_shapes=shapes,
                                  tolerance=spec.pairing_tolerance, tolerance_with_shape=spec.pairing_tolerance_with_shape,
                                  min_mac=spec.min_mac))
            pairings.append(pr)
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
                else:
                    paired_items.append((p.model_mode, m))
            if not an.modes:
                missing.append(f"{rec.source}: no mode found in {band[0]:g}–{band[1]:g} Hz ({an.kind} record)")
    modal = combine_modes(paired_items)
    if record_files and analyses and not paired_items and not missing:
        missing.append("no mode found in the records pairs with a model mode (see the unpaired modes): nothing "
                       "was identified from the records")
    for k in spec.damping_modes or ():
        if record_files and k not in modal:
            missing.append(f"model mode {k} ([identification] damping_modes) got no damping estimate from the records")
    for mode, v in modal.items():
        if v["estimates"] > 1 and v["spread"] > 0.3 * v["zeta"]:
            warnings.append(f"mode {mode}: the estimates of ζ spread by {100 * v['spread']:.3g} % of critical across "
                            "records (more than 30 % of the mean)")
    return IdentificationResult(problem, fit, tuple(analyses), tuple(pairings), modal, tuple(unpaired), model_hz,
                                res.modes.types, tuple(warnings), tuple(missing), *updated_problem(problem, fit, modal))
