"""Delay and gain margins of a design, per scenario and per mode.

A margin is how much the loop may differ from its model before a mode reaches its floor
(or zero damping): extra loop delay (a slower valve, a longer tube, a later sample),
less loop delay, and a gain factor (the muscle's force map, the sensor's calibration).
Extra loop delay anywhere in the loop is the same loop as more delay in the controller,
so it is evaluated by moving the controller's delay by whole samples: the Lagrange
stencil then keeps its fractional weights and only the integer part moves, which is a
pure delay (exact). The poles are followed outward from the design, each shifted design
by Newton from its neighbour's poles (a jump that would exchange two modes is refused
and the poles are followed from g = 0 instead, so a mode stays the same mode); between
two samples the crossing is interpolated linearly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.control.loop.evaluate import PlantBank, evaluate, evaluate_from
from ribbonopt.control.loop.structure import LAGRANGE_ORDER, ControllerParams

__all__ = ["describe_instability_margins", "Margins", "design_margins", "describe_tolerance", "DELAY_SCAN_S", "GAIN_SCAN", "GAIN_STEP"]

#: How far the scans look: ±60 ms of loop delay (beyond what a muscle loop could be
#: misjudged by), gain × 0.3 … × 10, 3 % apart.
DELAY_SCAN_S = 0.06
GAIN_SCAN = (0.3, 10.0)
GAIN_STEP = 1.03


@dataclass(frozen=True)
class Margins:
    """Per scenario and mode (arrays (S, n_modes)); ``inf`` where the scan found no crossing
    (or the loop cannot see the mode), so the margin is at least the scan's reach."""

    scenario_names: tuple[str, ...]
    floors: np.ndarray  # (n_modes,)
    coupled: np.ndarray  # (S, n_modes): modes the loop moves
    extra_delay_to_floor_s: np.ndarray
    extra_delay_to_zero_s: np.ndarray
    less_delay_to_floor_s: np.ndarray
    less_delay_to_zero_s: np.ndarray
    gain_up_to_floor: np.ndarray  # factor > 1
    gain_up_to_zero: np.ndarray
    gain_down_to_floor: np.ndarray  # factor < 1; 0 if no reduction reaches it
    delay_scan_s: np.ndarray  # (K,) extra delays scanned (negative: less)
    zeta_over_delay: np.ndarray  # (K, S, n_modes)
    gain_scan: np.ndarray  # (G,)
    zeta_over_gain: np.ndarray  # (G, S, n_modes)
    less_delay_reach_s: float  # the design's delay allows no less than this

    def tolerated(self) -> dict:
        """The design's tolerance: the smallest margin to a floor over scenarios and modes,
        with the mode and scenario that bind."""
        out = {}
        never_down = np.where(self.gain_down_to_floor > 0, self.gain_down_to_floor, -np.inf)
        for key, arr, better in (("extra_delay_s", self.extra_delay_to_floor_s, np.argmin),
                                 ("less_delay_s", self.less_delay_to_floor_s, np.argmin),
                                 ("gain_up", self.gain_up_to_floor, np.argmin),
                                 ("gain_down", never_down, np.argmax)):
            i = int(better(arr))
            s, j = np.unravel_index(i, arr.shape)
            v = float(arr[s, j])
            out[key] = {"value": None if not np.isfinite(v) else v, "mode": int(j) + 1 if np.isfinite(v) else None,
                        "scenario": self.scenario_names[s] if np.isfinite(v) else None}
        return out

    def to_json(self) -> dict:
        """The margins as ``tuning.json``'s ``margins`` table: delays in ms, gains as factors, the worst
        per mode and every scenario's; None where the scan found no crossing."""
        ms = lambda a: [[None if not np.isfinite(v) else 1e3 * float(v) for v in row] for row in a]  # noqa: E731
        fac = lambda a: [[None if not np.isfinite(v) else float(v) for v in row] for row in a]  # noqa: E731
        tol = self.tolerated()
        n = self.floors.size
        worst = lambda a, f: [None if not np.isfinite(f(a[:, j])) else float(f(a[:, j])) for j in range(n)]  # noqa: E731
        return {
            "method": "root continuation at each whole-sample delay shift (exact pure delay) and each gain factor; "
                      "crossings interpolated linearly between neighbouring points",
            "scan": {"delay_ms": [-1e3 * self.less_delay_reach_s, 1e3 * DELAY_SCAN_S], "gain_factor": list(GAIN_SCAN)},
            "tolerated": {
                "extra_delay_ms": None if tol["extra_delay_s"]["value"] is None else 1e3 * tol["extra_delay_s"]["value"],
                "extra_delay_binding": {k: tol["extra_delay_s"][k] for k in ("mode", "scenario")},
                "less_delay_ms": None if tol["less_delay_s"]["value"] is None else 1e3 * tol["less_delay_s"]["value"],
                "less_delay_binding": {k: tol["less_delay_s"][k] for k in ("mode", "scenario")},
                "gain_up_factor": tol["gain_up"]["value"],
                "gain_up_binding": {k: tol["gain_up"][k] for k in ("mode", "scenario")},
                "gain_down_factor": tol["gain_down"]["value"],
                "gain_down_binding": {k: tol["gain_down"][k] for k in ("mode", "scenario")},
            },
            "per_mode_worst": {
                "extra_delay_to_floor_ms": [None if v is None else 1e3 * v for v in worst(self.extra_delay_to_floor_s, np.min)],
                "extra_delay_to_zero_ms": [None if v is None else 1e3 * v for v in worst(self.extra_delay_to_zero_s, np.min)],
                "less_delay_to_floor_ms": [None if v is None else 1e3 * v for v in worst(self.less_delay_to_floor_s, np.min)],
                "less_delay_to_zero_ms": [None if v is None else 1e3 * v for v in worst(self.less_delay_to_zero_s, np.min)],
                "gain_up_to_floor": worst(self.gain_up_to_floor, np.min),
                "gain_up_to_zero": worst(self.gain_up_to_zero, np.min),
                "gain_down_to_floor": [None if v is None or v <= 0 else v
                                       for v in worst(self.gain_down_to_floor, np.max)],
            },
            "per_scenario": {
                "scenarios": list(self.scenario_names),
                "extra_delay_to_floor_ms": ms(self.extra_delay_to_floor_s),
                "extra_delay_to_zero_ms": ms(self.extra_delay_to_zero_s),
                "less_delay_to_floor_ms": ms(self.less_delay_to_floor_s),
                "less_delay_to_zero_ms": ms(self.less_delay_to_zero_s),
                "gain_up_to_floor": fac(self.gain_up_to_floor),
                "gain_up_to_zero": fac(self.gain_up_to_zero),
                "gain_down_to_floor": fac(np.where(self.gain_down_to_floor > 0, self.gain_down_to_floor, np.inf)),
            },
        }


def _first_crossing(x: np.ndarray, zeta: np.ndarray, level: np.ndarray, live: np.ndarray) -> np.ndarray:
    """Along the scan x (increasing distance from the design, x[0] = the design), the first
    x where ζ falls to ``level``, interpolated; inf where it never does. zeta: (K, S, M)."""
    below = zeta < level[None, None, :]
    hit = below.any(axis=0) & live
    k = np.argmax(below, axis=0)  # first index below
    out = np.full(zeta.shape[1:], np.inf)
    s_idx, m_idx = np.nonzero(hit)
    for s, m in zip(s_idx, m_idx):
        j = k[s, m]
        if j == 0:
            out[s, m] = x[0]
            continue
        z0, z1 = zeta[j - 1, s, m], zeta[j, s, m]
        t = (z0 - level[m]) / (z0 - z1) if z0 != z1 else 1.0
        out[s, m] = x[j - 1] + t * (x[j] - x[j - 1])
    return out


def _walk(bank: PlantBank, designs: list[ControllerParams]) -> np.ndarray:
    """ζ (len(designs), S, M) along a path of designs starting at the tuned one."""
    ev = evaluate(bank, designs[0])
    out = [ev.zeta]
    for prev, d in zip(designs[:-1], designs[1:]):
        ev = evaluate_from(bank, d, ev.z, params_prev=prev)
        out.append(np.where(ev.converged, ev.zeta, -np.inf))  # a lost root counts as crossed
    return np.array(out)


def design_margins(bank: PlantBank, params: ControllerParams, floors: np.ndarray,
                   scenario_names: tuple[str, ...]) -> Margins:
    """The margins of ``params`` on every scenario of ``bank`` against the mode ``floors``."""
    Ts = params.sample_time_s
    g0, tau = params.gains_Ns_per_m[0], params.delay_s
    n_up = int(round(DELAY_SCAN_S / Ts))
    # less delay: as far as the stencil keeps its weights (its first node stays ≥ 0)
    n_dn = max(0, min(n_up, int(np.floor(tau / Ts)) - (LAGRANGE_ORDER - 1) // 2))
    with np.errstate(all="ignore"):
        up_z = _walk(bank, [params.with_(delay_s=tau + k * Ts) for k in range(n_up + 1)])
        dn_z = _walk(bank, [params.with_(delay_s=tau - k * Ts) for k in range(n_dn + 1)])
        n_gu = int(np.ceil(np.log(GAIN_SCAN[1]) / np.log(GAIN_STEP)))
        n_gd = int(np.ceil(-np.log(GAIN_SCAN[0]) / np.log(GAIN_STEP)))
        up_g = np.geomspace(1.0, GAIN_SCAN[1], n_gu + 1)
        dn_g = np.geomspace(1.0, GAIN_SCAN[0], n_gd + 1)
        gu_z = _walk(bank, [params.with_(gains_Ns_per_m=(g0 * f,)) for f in up_g])
        gd_z = _walk(bank, [params.with_(gains_Ns_per_m=(g0 * f,)) for f in dn_g])
    live = bank.coupled
    zero = np.zeros_like(floors)
    up_x, dn_x = np.arange(n_up + 1) * Ts, np.arange(n_dn + 1) * Ts
    gain_down = np.exp(-_first_crossing(-np.log(dn_g), gd_z, floors, live))  # exp(-inf) = 0: never
    return Margins(
        scenario_names=tuple(scenario_names), floors=np.asarray(floors, float), coupled=live,
        extra_delay_to_floor_s=_first_crossing(up_x, up_z, floors, live),
        extra_delay_to_zero_s=_first_crossing(up_x, up_z, zero, live),
        less_delay_to_floor_s=_first_crossing(dn_x, dn_z, floors, live),
        less_delay_to_zero_s=_first_crossing(dn_x, dn_z, zero, live),
        gain_up_to_floor=np.exp(_first_crossing(np.log(up_g), gu_z, floors, live)),
        gain_up_to_zero=np.exp(_first_crossing(np.log(up_g), gu_z, zero, live)),
        gain_down_to_floor=gain_down,
        delay_scan_s=np.concatenate([-dn_x[:0:-1], up_x]), zeta_over_delay=np.concatenate([dn_z[:0:-1], up_z]),
        gain_scan=np.concatenate([dn_g[:0:-1], up_g]), zeta_over_gain=np.concatenate([gd_z[:0:-1], gu_z]),
        less_delay_reach_s=n_dn * Ts)


def describe_instability_margins(loop_margins: dict | None) -> str:
    """One line from ``tuning.json``'s ``loop_margins``: per loop, the gain and delay that
    put a pole on the unit circle (the margins to instability)."""
    if not loop_margins:
        return "not computed"
    out = []
    for label, lm in loop_margins.items():
        up, dn, dm = lm.get("gain_margin_up"), lm.get("gain_margin_down"), lm.get("delay_margin_ms")
        out.append(f"{label}: gain × {up:.2f}" if up is not None else f"{label}: gain × more than any")
        if dn:
            out[-1] += f" up, × {dn:.2f} down"
        if dm is not None:
            out[-1] += f", delay +{dm:.1f} ms"
    return "; ".join(out)


def describe_tolerance(doc: dict | None) -> str:
    """One line from ``tuning.json``'s ``margins`` (the margins to the floor): what the
    design bears with every mode above its floor, and what binds."""
    if not doc:
        return "not computed"
    t = doc["tolerated"]

    def part(key, bind, fmt, beyond):
        v = t[key]
        if v is None:
            return beyond
        b = t[bind]
        return f"{fmt.format(v)} (mode {b['mode']}, {b['scenario']})"

    reach = doc["scan"]["delay_ms"]
    return ("every mode stays above its floor with "
            + part("extra_delay_ms", "extra_delay_binding", "+{:.1f} ms", f"more than +{reach[1]:g} ms") + " and "
            + part("less_delay_ms", "less_delay_binding", "−{:.1f} ms", f"more than {reach[0]:g} ms")
            + " of loop delay, and gain × " + part("gain_up_factor", "gain_up_binding", "{:.2f}", "more than 10")
            + " up, × " + part("gain_down_factor", "gain_down_binding", "{:.2f}", f"{GAIN_SCAN[0]:g} or less") + " down")
