"""What the stiffness fit leaves of each parameter: its posterior, whether the data
identify it, the value written into the identified problem, and the uncertainty declared
there for the tuning.

A parameter is *identified* when its posterior 95 % interval neither reaches zero nor
reaches further than ±50 % of its value (:mod:`~ribbonopt.identify.determined`). One
that is not keeps its prior value (the problem's) in the written file, and the others
are refitted with it held there, so the written bridge is the best fit the data allow
given what they cannot tell. The declared uncertainty of an identified parameter is its
posterior interval from the joint fit (which carries the other parameters' uncertainty,
the conditional refit would not), joined with any range the problem already declares:
the data say what the bridge is today, not what temperature or traffic will make of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ribbonopt.identify.determined import why_undetermined

__all__ = ["FittedParameter", "judge_parameters", "declared_uncertainty", "join_ranges",
           "RANGE_KEYS"]

#: fitted parameter → the [tuning] key that declares its uncertainty (docs/control.md)
RANGE_KEYS = {"prestress_N": "prestress_range_N", "bearing_stiffness_N_per_m": "bearing_stiffness_range_N_per_m",
              "mass_scale": "mass_scale_range"}

@dataclass(frozen=True)
class FittedParameter:
    name: str
    prior: float  # the problem's value
    prior_sd: float  # NaN: no prior
    posterior: float
    ci95: tuple[float, float]
    why_not_identified: str  # empty when identified
    written: float  # the value in the identified problem file

    @property
    def identified(self) -> bool:
        return not self.why_not_identified

    @property
    def narrowing(self) -> float:
        """Posterior half-width over the prior's (1: the data added nothing); NaN without a prior."""
        if not math.isfinite(self.prior_sd) or self.prior_sd <= 0:
            return math.nan
        return (self.ci95[1] - self.ci95[0]) / (2 * 1.959963984540054 * self.prior_sd)

    def to_json(self) -> dict:
        f = lambda v: v if math.isfinite(v) else None  # noqa: E731
        return {"name": self.name, "prior": self.prior, "prior_sd": f(self.prior_sd), "posterior": self.posterior,
                "ci95": [f(v) for v in self.ci95], "identified": self.identified,
                "why_not_identified": self.why_not_identified, "written": self.written}


def judge_parameters(fit) -> tuple[FittedParameter, ...]:
    """Per fitted parameter of a :class:`~ribbonopt.identify.frequencies.FrequencyFit`;
    ``written`` is the posterior where identified and the prior elsewhere (the stage
    replaces it with the conditional refit's value)."""
    sd = fit.prior_sd if fit.prior_sd is not None else np.full(len(fit.parameters), np.nan)
    out = []
    for name, v0, s, v, ci in zip(fit.parameters, fit.start, sd, fit.values, fit.ci95):
        why = why_undetermined(v, ci)
        out.append(FittedParameter(name, float(v0), float(s), float(v), (float(ci[0]), float(ci[1])), why,
                                   float(v0) if why else float(v)))
    return tuple(out)


def declared_uncertainty(params, existing=None) -> dict:
    """``[tuning]`` range keys for the identified parameters: the posterior interval,
    widened to hold the written value and joined with ``existing`` (the problem's
    :class:`~ribbonopt.problem.schema.TuningSpec`, or a ``[tuning]`` table) where it
    declares the same key."""
    out = {}
    for p in params:
        key = RANGE_KEYS.get(p.name)
        if key is None or not p.identified:
            continue
        lo, hi = min(p.ci95[0], p.written), max(p.ci95[1], p.written)
        had = existing.get(key) if isinstance(existing, dict) else getattr(existing, key, None)
        if had is not None and not (key == "mass_scale_range" and tuple(had) == (1.0, 1.0)):
            lo, hi = min(lo, had[0]), max(hi, had[1])
        if p.name == "mass_scale":  # the masses are written scaled: the factor is relative to them
            lo, hi = lo / p.written, hi / p.written
        out[key] = [float(lo), float(hi)]
    return out


def join_ranges(declared: dict, tuning: dict) -> dict:
    """``tuning`` (a ``[tuning]`` table) with the ``declared`` posterior ranges joined in:
    each range key becomes the hull of both. Used where the study designs on an
    identified bridge with today's ``[tuning]``."""
    out = dict(tuning)
    for key, (lo, hi) in declared.items():
        if key == "mass_scale_range":  # relative to the identified masses: the problem's own cannot be joined
            out[key] = [lo, hi]
            continue
        had = out.get(key)
        out[key] = [min(lo, had[0]), max(hi, had[1])] if had else [lo, hi]
    return out
