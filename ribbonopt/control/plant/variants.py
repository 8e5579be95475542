"""Plants other than the modelled one: the bridge and the force loop as they may really be.

A :class:`PlantVariant` moves what identification and the actuator fit know only to an
interval: the prestress and the bearing stiffness (absolute, N and N/m), the mass of the
deck (a factor), the force loop's time constants (a factor: a slower or faster valve and
muscle, bandwidth divided by it) and the loop's timing (a sub-sample offset of the
actuation instant, the frozen extremes of sample-time jitter). Unlike an extra whole
sample of delay or a gain factor (:mod:`ribbonopt.control.plant.uncertainty`), none of these is
exact on the residue plant, so a variant's plant is built afresh: the model at the
variant's parameters, sampled with the variant's loop (the delay by the modified
z-transform, exact at any fraction of a sample).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.errors import ProblemError
from ribbonopt.model.chain import nominal_parameters

__all__ = ["PlantVariant", "NOMINAL", "plant_variants", "random_variants", "variant_from_record",
           "VARIANT_FIELDS", "declared_ranges"]


@dataclass(frozen=True)
class PlantVariant:
    """None, 1 and 0 mean "as modelled"."""

    prestress_N: float | None = None
    bearing_stiffness_N_per_m: float | None = None
    mass_scale: float = 1.0  # the deck's masses and inertias times this
    force_loop_time_scale: float = 1.0  # a, b times this, c times its square: bandwidth / this
    loop_delay_offset_s: float = 0.0  # the actuation instant this much later (negative: earlier)

    @property
    def nominal(self) -> bool:
        """Whether this is the modelled plant (every field as modelled)."""
        return self == NOMINAL

    def parameters(self, bridge) -> np.ndarray:
        """The model's parameter vector ``p`` at this variant (None: a bridge kind without one)."""
        if bridge.kind != "plate_chain":
            return None
        p = nominal_parameters(bridge).copy()
        if self.prestress_N is not None:
            p[0] = self.prestress_N
        if self.bearing_stiffness_N_per_m is not None:
            p[1] = self.bearing_stiffness_N_per_m
        p[2] *= self.mass_scale
        return p

    def loop(self, loop: LoopModel) -> LoopModel:
        """The force loop ``loop`` at this variant: a, b times the time scale, c times its square,
        and the timing offset added to its delay (not below 0 s)."""
        lam = self.force_loop_time_scale
        return LoopModel(loop.a_s * lam, loop.b_s * lam, loop.c_s2 * lam * lam,
                         max(0.0, loop.delay_s + self.loop_delay_offset_s))

    def label(self) -> str:
        """What differs from the model, for a reader (e.g. 'prestress 95 kN, mass ×1.05'); '' for
        the nominal plant."""
        parts = []
        if self.prestress_N is not None:
            parts.append(f"prestress {self.prestress_N / 1e3:.4g} kN")
        if self.bearing_stiffness_N_per_m is not None:
            parts.append(f"bearings {self.bearing_stiffness_N_per_m / 1e6:.4g} MN/m")
        if self.mass_scale != 1:
            parts.append(f"mass ×{self.mass_scale:.4g}")
        if self.force_loop_time_scale != 1:
            parts.append(f"force-loop time ×{self.force_loop_time_scale:.4g}")
        if self.loop_delay_offset_s:
            parts.append(f"timing {1e3 * self.loop_delay_offset_s:+.3g} ms")
        return ", ".join(parts)

    def to_json(self) -> dict:
        """Only what differs from the model (the nominal variant writes nothing)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v != getattr(NOMINAL, k)}


NOMINAL = PlantVariant()

#: The fields a design row may carry, with what a tuning file may hold for each.
VARIANT_FIELDS = {"prestress_N": (1.0, 1e9), "bearing_stiffness_N_per_m": (1.0, 1e13), "mass_scale": (0.1, 10.0),
                  "force_loop_time_scale": (0.1, 10.0), "loop_delay_offset_s": (-0.1, 0.1)}


def declared_ranges(spec, bridge) -> dict:
    """Per declared dimension (a :class:`PlantVariant` field), (low, high); dimensions not
    declared are left out."""
    out = {}
    if bridge.kind == "plate_chain":  # other kinds have no such parameters (refused by the loader)
        if spec.prestress_range_N is not None and spec.prestress_range_N != (bridge.prestress_N,) * 2:
            out["prestress_N"] = spec.prestress_range_N
        k = bridge.bearing_stiffness_N_per_m
        if spec.bearing_stiffness_range_N_per_m is not None and spec.bearing_stiffness_range_N_per_m != (k, k):
            out["bearing_stiffness_N_per_m"] = spec.bearing_stiffness_range_N_per_m
    if spec.mass_scale_range != (1.0, 1.0):
        out["mass_scale"] = spec.mass_scale_range
    if spec.force_loop_time_scale != (1.0, 1.0):
        out["force_loop_time_scale"] = spec.force_loop_time_scale
    if spec.sample_jitter_s > 0:
        out["loop_delay_offset_s"] = (-spec.sample_jitter_s, spec.sample_jitter_s)
    return out


def plant_variants(spec, bridge) -> list[PlantVariant]:
    """The vertices of the declared box of plants (2^d for d declared dimensions; none
    when nothing is declared). A dimension's end that equals the model is not repeated."""
    r = declared_ranges(spec, bridge)
    if not r:
        return []
    keys = list(r)
    ends = [sorted(set(r[k])) for k in keys]
    out = []
    for combo in itertools.product(*ends):
        v = PlantVariant(**dict(zip(keys, map(float, combo))))
        if not _same_plant(v, bridge) and v not in out:
            out.append(v)
    return out


def _same_plant(v: PlantVariant, bridge) -> bool:
    return ((v.prestress_N is None or v.prestress_N == getattr(bridge, "prestress_N", None))
            and (v.bearing_stiffness_N_per_m is None
                 or v.bearing_stiffness_N_per_m == getattr(bridge, "bearing_stiffness_N_per_m", None))
            and v.mass_scale == 1 and v.force_loop_time_scale == 1 and v.loop_delay_offset_s == 0)


def random_variants(spec, bridge, count: int, seed: int) -> list[PlantVariant]:
    """``count`` seeded draws, uniform in every declared dimension (the nominal plant
    ``count`` times when nothing is declared)."""
    r = declared_ranges(spec, bridge)
    rng = np.random.default_rng(seed)
    draws = {k: rng.uniform(lo, hi, count) for k, (lo, hi) in r.items()}
    return [PlantVariant(**{k: float(v[i]) for k, v in draws.items()}) for i in range(count)]


def variant_from_record(d: dict, source: str, key: str) -> PlantVariant:
    """A design row's variant as a tuning file writes it; each field finite and within
    :data:`VARIANT_FIELDS`, or a ProblemError naming it."""
    kw = {}
    for name, (lo, hi) in VARIANT_FIELDS.items():
        if name not in d:
            continue
        v = d[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            raise ProblemError(f"{name} {v!r} must be a number in {lo:g} … {hi:g}", file=source, key=f"{key}.{name}")
        kw[name] = float(v)
    return PlantVariant(**kw)
