"""What the tuner says of a margin goal ([tuning] min_delay_margin_ms, min_gain_margin):
the goal in words or as the problem's keys, what a design bears, and why a tuned design
failed the goal's checks; and the rows at the goal the start scan looks at."""

from __future__ import annotations

import numpy as np

from ribbonopt.control.checks.margins import design_margins
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.tuner.floors import mode_floors
from ribbonopt.problem.schema import TuningSpec

__all__ = ["goal_rows", "goal_text", "margins_text", "unmet_goal_message"]


def goal_rows(P: DesignSet) -> list[int]:
    """The empty deck's rows at the margin goal itself (its largest delay and gain shifts):
    the start scan sees what the goal asks."""
    pl = P.plants
    fo = np.nonzero(pl.bank.floor_only_rows)[0]
    if not fo.size:
        return []
    c = pl.corner_of[fo]
    return sorted({int(fo[np.argmax(c[:, 0])]), int(fo[np.argmax(c[:, 1])])})


def goal_text(sp: TuningSpec, frac: float = 1.0, keys: bool = False) -> str:
    """The margin goal (``frac`` of it) in words, or with ``keys`` as the problem's keys."""
    d, g = 1e3 * frac * sp.min_delay_margin_s, sp.min_gain_margin ** frac
    parts = [(f"tuning.min_delay_margin_ms = {d:g}" if keys else f"+{d:.3g} ms more loop delay") if d > 0 else None,
             (f"tuning.min_gain_margin = {g:g}" if keys else f"gain × {g:.3g}") if g > 1 else None]
    return (", " if keys else " and ").join(p for p in parts if p)


def margins_text(P: DesignSet, design: ControllerParams) -> str:
    """What a design bears on the set's nominal rows, with the modes that bind."""
    nom = P.plants.subset(P.plants.nominal_rows)
    m = design_margins(nom.bank, design, mode_floors(P.spec, P.plants.open_loop_zeta),
                       tuple(x.name for x in nom.scenarios)).tolerated()
    d, g = m["extra_delay_s"], m["gain_up"]
    dt = (f"+{1e3 * d['value']:.1f} ms (mode {d['mode']} binds, {d['scenario']!r})" if d["value"] is not None
          else "more than the scan's +60 ms")
    gt = (f"gain × {g['value']:.2f} (mode {g['mode']} binds, {g['scenario']!r})" if g["value"] is not None
          else "gain × more than 10")
    return f"{dt} and {gt}"


def unmet_goal_message(spec: TuningSpec, doc: dict) -> str:
    """The message when the tuned design fails the goal's independent checks."""
    r, lap = doc["reported"], doc["lapack_check"]
    parts = []
    if r["extra_delay_ms"] is not None:
        b = r["extra_delay_binding"]
        parts.append(f"+{r['extra_delay_ms']:.1f} ms (mode {b['mode']} binds, {b['scenario']!r})")
    if r["gain_up_factor"] is not None:
        b = r["gain_up_binding"]
        parts.append(f"gain × {r['gain_up_factor']:.2f} (mode {b['mode']} binds, {b['scenario']!r})")
    ho = doc.get("heldout_check") or {}
    return (f"margin goal not met: the design tuned for {goal_text(spec)} ({goal_text(spec, keys=True)}) bears "
            + " and ".join(parts or ["the whole scans"]) + f" on the design scenarios; LAPACK at the goal: least "
            f"{lap['least_margin_pp']:+.4f} pp ({lap['least_row']})"
            + (f"; held-out: least {ho['least_margin_pp']:+.4f} pp ({ho['least_row']})" if ho else ""))
