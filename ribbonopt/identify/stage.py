"""The identification stage: stiffness from frequencies, damping from decay records,
and the problem updated with both.

``identify(problem, decay_files)`` reads nothing but the records it is given, prints
nothing, and returns an :class:`IdentificationResult`; the CLI writes it.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.identify.damping import ChannelDamping, identify_damping
from ribbonopt.identify.frequencies import FrequencyFit, fit_frequencies
from ribbonopt.identify.records import Record, read_record
from ribbonopt.io.toml_write import dumps
from ribbonopt.model.analysis import analyse_model, build_chain
from ribbonopt.model.chain import nominal_parameters
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["IdentificationResult", "identify", "combine_damping", "updated_problem"]


@dataclass(frozen=True)
class IdentificationResult:
    problem: Problem
    frequency_fit: FrequencyFit | None
    records: tuple[Record, ...]
    damping: tuple[ChannelDamping, ...]
    modal_damping: dict  # mode → {"zeta", "ci95", "estimates"}
    model_hz: np.ndarray
    model_types: tuple[str, ...]
    warnings: tuple[str, ...]
    updated_toml: str

    def to_json(self) -> dict:
        return {
            "problem": self.problem.name,
            "frequency_fit": None if self.frequency_fit is None else self.frequency_fit.to_json(),
            "records": [r.provenance() for r in self.records],
            "damping": [d.to_json() for d in self.damping],
            "modal_damping": {str(k): v for k, v in self.modal_damping.items()},
            "model_frequencies_hz": self.model_hz.tolist(),
            "model_mode_types": list(self.model_types),
            "warnings": list(self.warnings),
        }


def combine_damping(channels: list[ChannelDamping]) -> dict:
    """Per mode: the inverse-variance mean of the damped-sine estimates over channels and
    records, with its 95 % interval."""
    by_mode: dict[int, list] = {}
    for ch in channels:
        for m in ch.modes:
            if m.fit is not None:
                by_mode.setdefault(m.mode, []).append((ch, m))
    out = {}
    for mode, items in sorted(by_mode.items()):
        z = np.array([m.fit.zeta for _, m in items])
        sd = np.array([max((m.fit.zeta_ci95[1] - m.fit.zeta_ci95[0]) / (2 * 1.96), 1e-12) for _, m in items])
        f = np.array([m.fit.frequency_hz for _, m in items])
        w = 1 / sd**2
        zbar, s = float(np.sum(w * z) / np.sum(w)), float(1 / math.sqrt(np.sum(w)))
        out[mode] = {"zeta": zbar, "ci95": [zbar - 1.96 * s, zbar + 1.96 * s], "frequency_hz": float(np.sum(w * f) / np.sum(w)),
                     "estimates": len(items),
                     "spread": float(np.ptp(z)) if len(items) > 1 else 0.0}
    return out


def updated_problem(problem: Problem, fit: FrequencyFit | None, modal: dict) -> str:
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
    if modal:
        dm = raw.setdefault("damping", {})
        if dm.get("model", "modal") == "modal":
            ratios = list(dm.get("ratios_percent", []))
            n = max(len(ratios), max(modal))
            ratios = ratios + [ratios[-1] if ratios else 0.5] * (n - len(ratios))
            for mode, v in modal.items():
                ratios[mode - 1] = round(100 * v["zeta"], 5)
            dm["ratios_percent"] = ratios
            dm["source"] = "ribbonopt identify: damped-sine fits of free-decay records (modes " + \
                ", ".join(str(m) for m in sorted(modal)) + "), the rest as before"
            notes.append("modal damping from free-decay records")
    raw["name"] = f"{problem.name}_identified"
    header = (f"{problem.name} with identified parameters, written by 'ribbonopt identify'.\n"
              f"From {problem.source_file}: " + "; ".join(notes or ["nothing identified"]) + ".\n"
              "Comments of the original file are not carried over.")
    return dumps(raw, header)


def identify(problem: Problem, decay_files=(), *, configuration: str | None = None, channel: str | None = None,
             progress=None) -> IdentificationResult:
    say = progress or (lambda s: None)
    spec = problem.identification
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
    elif not decay_files:
        raise ProblemError("nothing to identify: no measured frequencies in the problem and no --decay records",
                           file=problem.source_file, key="measurements")
    p_fit = fit.p_full if fit is not None else p0
    res = analyse_model(problem, PedestrianScenario("empty"), chain=chain, p=p_fit)
    model_hz = res.modes.frequencies_hz
    records, damping = [], []
    for path in decay_files:
        say(f"reading {path}")
        rec = read_record(path, mains_hz=spec.mains_hz)
        records.append(rec)
        warnings += [f"{rec.source}: {n}" for n in rec.notes]
        say(f"decay analysis of {path}")
        chans = identify_damping(rec, model_hz, channel=channel if channel in rec.channels or channel is None else
                                 _missing_channel(rec, channel), f_max=spec.max_frequency_hz)
        for ch in chans:
            for m in ch.modes:
                if m.problem:
                    warnings.append(f"{rec.source} {ch.channel} mode {m.mode}: {m.problem}")
        damping += chans
    modal = combine_damping(damping)
    for mode, v in modal.items():
        if v["estimates"] > 1 and v["spread"] > 0.3 * v["zeta"]:
            warnings.append(f"mode {mode}: the estimates of ζ spread by {100 * v['spread']:.3g} % of critical across "
                            "channels and records (more than 30 % of the mean)")
    return IdentificationResult(problem, fit, tuple(records), tuple(damping), modal, model_hz, res.modes.types,
                                tuple(warnings), updated_problem(problem, fit, modal))


def _missing_channel(rec: Record, channel: str):
    raise ProblemError(f"no channel {channel!r}; channels: {', '.join(rec.channels)}", file=rec.source, key="channel")

