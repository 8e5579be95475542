"""A structure string made into the tuner's start and bounds, and what a structure costs in C.

:func:`structure_base` places each stage (a mode's open-loop frequency, or the stage's
own) and gives the ControllerParams fields every start carries and the bounds of the
further filter values (a fixed value has equal bounds). :func:`c_cost` counts the
filter's work per sample and its memory in the generated C code.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import numpy as np

from ribbonopt.control.loop.filters import AUTO_STRUCTURES, FILTER_KINDS, FilterStage, StructureError, parse_structure
from ribbonopt.control.loop.structure import ControllerParams, filter_sections
from ribbonopt.errors import DesignGoalError, ProblemError
from ribbonopt.threads import Forked

__all__ = ["StructureBase", "StructureRank", "structure_base", "c_cost", "candidate_structures", "search_structures",
           "search_row", "finalists_of"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StructureBase:
    """The fields of a structure's designs and the bounds of their further filter values."""

    text: str
    fields: dict
    filter_bounds: tuple[tuple[float, float], ...]

    def apply(self, p: ControllerParams) -> ControllerParams:
        """``p`` with this structure's fields (its stages and their fixed values) set."""
        return p.with_(**self.fields)


def structure_base(text: str, mode_frequencies_hz) -> StructureBase:
    """The structure ``text`` at the model's open-loop ``mode_frequencies_hz`` (mode 1
    first); an unknown kind, parameter or mode raises StructureError."""
    spec = parse_structure(text)
    f = np.asarray(mode_frequencies_hz, float)
    bounds: list[tuple[float, float]] = []

    def values(st):
        fk = FILTER_KINDS[st.kind]
        fixed = dict(st.fixed)
        out = []
        for ps in fk.params[1:]:
            v = fixed.get(ps.name, ps.default)
            out.append(v)
            bounds.append((v, v) if ps.name in fixed else ps.bounds_at(v))
        return out

    lp_args = tuple(values(spec.lowpass))
    stages = []
    for st in spec.stages:
        if st.mode is not None:
            if st.mode > len(f):
                raise StructureError(f"stage {st.kind}@{st.mode} of {text!r}: the model has {len(f)} modes")
            f0 = float(f[st.mode - 1])
        else:
            f0 = float(st.frequency_hz)
        lo, hi = FILTER_KINDS[st.kind].params[0].bounds_at(f0)
        bounds.append((lo, hi))
        stages.append(FilterStage(st.kind, (f0, *values(st))))
    fields = {"lowpass_kind": spec.lowpass.kind, "lowpass_args": lp_args, "stages": tuple(stages)}
    return StructureBase(spec.text, fields, tuple(bounds))  # filter_values order


def candidate_structures(problem) -> tuple[str, ...]:
    """``[tuning] structure`` checked: "auto" becomes the candidates of AUTO_STRUCTURES;
    a bad string is a ProblemError naming the file and key."""
    items = problem.tuning.structure
    if items == ("auto",):
        items = AUTO_STRUCTURES
    for x in items:
        try:
            parse_structure(x)
        except StructureError as exc:
            raise ProblemError(f"{exc} (kinds: {', '.join(FILTER_KINDS)}; docs/control.md)",
                               file=problem.source_file, key="tuning.structure") from None
    return tuple(items)


def c_cost(p: ControllerParams, real_bytes: int = 4) -> dict:
    """The filter's cost per channel in the generated C code: multiplications and
    additions per sample (direct form II transposed, per section) and the bytes of its
    coefficients and state in ``real_bytes`` reals."""
    mults = adds = coeffs = states = 0
    for i, (b, a) in enumerate(filter_sections(p)):
        n = 3 if i == 0 else 2  # the head runs at order 3 always (zero padded), biquads at 2
        mults += 2 * n + 1
        adds += 2 * n
        coeffs += 2 * (n + 1)
        states += n
    return {"sections": len(filter_sections(p)), "multiplications": mults, "additions": adds,
            "operations": mults + adds, "bytes": real_bytes * (coeffs + states)}


def search_row(text: str, result, seconds: float) -> dict:
    """One row of the structure table (tuning.json ``structure_search``, the design report)."""
    p = result.params
    tol = result.margins.tolerated() if result.margins is not None else {}
    val = lambda k: None if k not in tol else tol[k]["value"]  # noqa: E731
    return {"structure": text, "feasible": True, "worst_case_zeta1": result.worst_case_zeta1,
            "nominal_zeta1": result.nominal_zeta1, "worst_scenario": result.worst_scenario.name,
            "gain_Ns_per_m": p.gains_Ns_per_m[0], "delay_s": p.delay_s, "variant": p.variant,
            "lowpass_hz": p.lowpass_hz, "filter_values": list(p.filter_values),
            "checks_hold": bool(result.heldout_ok),
            "heldout_worst_zeta1": None if result.heldout is None else float(result.heldout.zeta[:, 0].min()),
            "extra_delay_margin_ms": None if val("extra_delay_s") is None else 1e3 * val("extra_delay_s"),
            "less_delay_margin_ms": None if val("less_delay_s") is None else 1e3 * val("less_delay_s"),
            "gain_up_margin": val("gain_up"), "gain_down_margin": val("gain_down"),
            "c_cost": c_cost(p), "time_s": seconds}


@dataclass(frozen=True)
class StructureRank:
    """A structure's quick design (the tuner's ``rank_structures``): its worst objective
    and ζ₁ on the initial design set, or why it has no useful design (``reason``)."""

    structure: str
    objective: float | None
    worst_case_zeta1: float | None
    params: ControllerParams | None
    reason: str | None
    seconds: float


def finalists_of(ranks: dict, tolerance: float, most: int) -> tuple[str, ...]:
    """The structures of ``ranks`` worth tuning in full: the best ranked and those whose
    objective is within ``tolerance`` (a fraction of the best's) of it, at most ``most``,
    best first (a tie kept in the candidates' order)."""
    ok = [r for r in ranks.values() if r.reason is None]
    if not ok:
        return ()
    ordered = sorted(ok, key=lambda r: -r.objective)
    top = ordered[0].objective
    return tuple(r.structure for r in ordered[:most] if r.objective >= top - tolerance * abs(top))


def _ranked_row(r: StructureRank) -> dict:
    """The table's row of a structure ranked but not tuned in full (its quick design's figures)."""
    if r.reason is not None:
        return {"structure": r.structure, "feasible": False, "reason": r.reason, "c_cost": None, "time_s": r.seconds,
                "tuned_in_full": False}
    p = r.params
    return {"structure": r.structure, "feasible": True, "tuned_in_full": False, "worst_case_zeta1": None,
            "ranking_objective": r.objective, "ranking_worst_case_zeta1": r.worst_case_zeta1,
            "gain_Ns_per_m": p.gains_Ns_per_m[0], "delay_s": p.delay_s, "variant": p.variant,
            "lowpass_hz": p.lowpass_hz, "filter_values": list(p.filter_values), "c_cost": c_cost(p),
            "time_s": r.seconds}


def _tuned_one(tune_one, problem, tell):
    """(result, None, seconds) of ``tune_one(problem, tell)``, or (None, the reason, seconds)
    when the structure has no useful design."""
    t0 = time.perf_counter()
    try:
        return tune_one(problem, tell), None, time.perf_counter() - t0
    except DesignGoalError as exc:
        return None, str(exc), time.perf_counter() - t0


def search_structures(problem, candidates, tune_one, say=None, ranks=None, tolerance: float = 0.0,
                      finalists: int = 1, aside: bool = False):
    """Tune ``problem`` with each structure of ``candidates`` by ``tune_one(problem, say)``
    (the same scenarios and declared uncertainty: only ``[tuning] structure`` differs) and
    return (the best result, the table). With ``ranks`` (``{text: StructureRank}``) only
    the :func:`finalists_of` them are tuned, the others are rows of their ranking. The best
    is the largest worst-case ζ₁ among the designs whose checks hold (any design if none
    does); a structure without a useful design is a row saying why. ``aside``: the
    structures after the first are tuned in forked children beside it
    (:class:`~ribbonopt.threads.Forked`), their ``say`` None: each tuning is independent of
    the others, so its result is the one it has alone."""
    tuned = candidates if ranks is None else finalists_of(ranks, tolerance, finalists)
    if ranks is not None and not tuned:
        raise DesignGoalError("no structure of " + ", ".join(candidates) + " has a useful design: "
                              + "; ".join(f"{r.structure}: {r.reason}" for r in ranks.values()))
    rows, results, jobs = {}, [], {}
    ones = {text: dataclasses.replace(problem, tuning=dataclasses.replace(problem.tuning, structure=(text,)))
            for text in tuned}
    if aside:
        jobs = {text: Forked(_tuned_one, tune_one, ones[text], None) for text in tuned[1:]}
    try:
        for i, text in enumerate(tuned):
            tell = None if say is None else (lambda d, i=i, text=text: say(f"structure {i + 1} of {len(tuned)} "
                                                                          f"({text}): {d}"))
            r, reason, seconds = jobs[text].result() if text in jobs else _tuned_one(tune_one, ones[text], tell)
            if r is None:
                rows[text] = {"structure": text, "feasible": False, "reason": reason, "c_cost": None,
                              "time_s": seconds}
                log.info("structure %s: no useful design (%s)", text, reason)
                continue
            rows[text] = search_row(text, r, seconds)
            results.append((text, r))
            log.info("structure %s: worst-case zeta1 %.4f", text, r.worst_case_zeta1)
    finally:
        for job in jobs.values():
            job.cancel()  # an error or Ctrl-C in the first: the others are not wanted
    if ranks is not None:
        for text in candidates:
            rk = ranks[text]
            if text in rows:
                rows[text].update(tuned_in_full=True, ranking_objective=rk.objective,
                                  ranking_worst_case_zeta1=rk.worst_case_zeta1, time_s=rows[text]["time_s"] + rk.seconds)
            else:
                rows[text] = _ranked_row(rk)
    if not results:
        raise DesignGoalError("no structure of " + ", ".join(tuned) + " has a useful design: "
                              + "; ".join(f"{rows[t]['structure']}: {rows[t]['reason']}" for t in tuned))
    ok = [(t, r) for t, r in results if r.heldout_ok] or results
    best_text, best = max(ok, key=lambda tr: tr[1].worst_case_zeta1)
    table = tuple(rows[t] for t in candidates)
    for row in table:
        row["chosen"] = row["structure"] == best_text
    return best, table
