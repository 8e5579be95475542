"""``[bridge]`` of the plate chain (``kind = "plate_chain"``, the default): the reader
:data:`ribbonopt.problem.loader.BRIDGE_READERS` names beside the modal bridge's."""

from __future__ import annotations

from ribbonopt.problem.limits import BRIDGE_LIMITS, MAX_PLATES, default_of as _d, kinds_of as _kinds, one_of as _one_of
from ribbonopt.problem.reader import TableReader
from ribbonopt.problem.sag import MAX_SAG_RATIO, minimum_prestress_N, parabolic_tension_N
from ribbonopt.problem.schema import BridgeSpec

__all__ = ["read_plate_chain"]


def read_plate_chain(r: TableReader) -> BridgeSpec:
    """``[bridge]`` of a plate chain (the default kind): the plates, prestress, bearings or
    ribbon stiffness, gravity, geometry; ProblemError naming the key for anything out of range."""
    _one_of(r, ("plate_lengths_m", "plate_length_m", "length_m"))
    _one_of(r, ("total_mass_kg", "plate_masses_kg"))
    lim = BRIDGE_LIMITS
    if r.has("plate_count"):
        n0 = r.raw("plate_count")
        if isinstance(n0, int) and not isinstance(n0, bool) and n0 > MAX_PLATES:
            raise r.error("plate_count", f"value {n0} is above the limit of {MAX_PLATES} plates")
    if r.has("plate_lengths_m"):
        lengths = r.numbers("plate_lengths_m", positive=True, maximum=lim["plate_lengths_m"])
        if len(lengths) > MAX_PLATES:
            raise r.error("plate_lengths_m", f"{len(lengths)} plates are above the limit of {MAX_PLATES}")
        if len(lengths) < 2:
            raise r.error("plate_lengths_m", f"{len(lengths)} plates given; a chain needs at least 2")
        count = r.raw("plate_count", None)
        if count is not None and count != len(lengths):
            raise r.error("plate_count", f"value {count!r} contradicts the {len(lengths)} plate_lengths_m given")
    else:
        n = r.integer("plate_count")
        if n < 2:
            raise r.error("plate_count", f"value {n} is too small; a chain needs at least 2 plates")
        if r.has("plate_length_m"):
            lengths = (r.number("plate_length_m", positive=True, maximum=lim["plate_length_m"]),) * n
        else:
            lengths = (r.number("length_m", positive=True, maximum=lim["length_m"]) / n,) * n
    n = len(lengths)
    total_length = sum(lengths)
    if total_length > lim["length_m"]:
        raise r.error("plate_count", f"the chain is {total_length:.4g} m long, above the limit of {lim['length_m']:g} m")
    if r.has("plate_masses_kg"):
        masses = r.number_or_list("plate_masses_kg", n, positive=True, maximum=lim["plate_masses_kg"])
    else:
        total = r.number("total_mass_kg", positive=True, maximum=lim["total_mass_kg"])
        masses = tuple(total * L / total_length for L in lengths)
    thickness = r.number("thickness_m", positive=True, maximum=lim["thickness_m"])
    if r.has("plate_inertias_kgm2"):
        inertias = r.number_or_list("plate_inertias_kgm2", n, positive=True, maximum=lim["plate_inertias_kgm2"])
    else:
        r.raw("plate_inertias_kgm2", None)
        inertias = tuple(m * (L**2 + thickness**2) / 12 for m, L in zip(masses, lengths))
    prestress = r.number("prestress_N", positive=True, maximum=lim["prestress_N"])
    has_k, has_ea = r.has("bearing_stiffness_N_per_m"), r.has("ribbon_EA_N")
    if has_k == has_ea:
        raise r.error(
            "bearing_stiffness_N_per_m",
            "give exactly one of bearing_stiffness_N_per_m or ribbon_EA_N "
            "(k = EA / (L_T / 2), the paper's eq. 3)",
        )
    if has_k:
        k = r.number("bearing_stiffness_N_per_m", positive=True, maximum=lim["bearing_stiffness_N_per_m"])
        r.raw("ribbon_EA_N", None)
    else:
        k = r.number("ribbon_EA_N", positive=True, maximum=lim["ribbon_EA_N"]) / (total_length / 2)
        r.raw("bearing_stiffness_N_per_m", None)
    gravity = r.number("gravity_m_per_s2", 9.81, positive=True, maximum=lim["gravity_m_per_s2"])
    _check_sag(r, prestress, k, sum(masses) * gravity, total_length)
    bridge = BridgeSpec(
        plate_lengths_m=tuple(lengths),
        plate_masses_kg=tuple(masses),
        plate_inertias_kgm2=tuple(inertias),
        thickness_m=thickness,
        prestress_N=prestress,
        bearing_stiffness_N_per_m=k,
        gravity_m_per_s2=gravity,
        geometry=r.string("geometry", _d(BridgeSpec, "geometry"), choices=_kinds(BridgeSpec, "geometry")),
        railing_stiffness_Nm_per_rad=r.number("railing_stiffness_Nm_per_rad", 0.0, minimum=0.0,
                                              maximum=lim["railing_stiffness_Nm_per_rad"]),
        deck_width_m=r.number("deck_width_m", _d(BridgeSpec, "deck_width_m"), positive=True, maximum=20.0),
    )
    r.finish()
    return bridge


def _check_sag(r: TableReader, prestress_N: float, k_N_per_m: float, weight_N: float, span_m: float) -> None:
    """The prestress must hold the deck within the sag the model describes (problem/sag.py)."""
    least = minimum_prestress_N(weight_N, span_m, k_N_per_m)
    if prestress_N < least:
        ratio = weight_N / (8 * parabolic_tension_N(weight_N, span_m, prestress_N, k_N_per_m))
        raise r.error("prestress_N", f"value {prestress_N:g} N lets the deck ({weight_N:.4g} N) sag by {ratio:.3g} of "
                      f"its span with bearings of {k_N_per_m:.4g} N/m; the model holds sag ratios up to "
                      f"{MAX_SAG_RATIO:g}: allowed from {least:.4g} N up to {BRIDGE_LIMITS['prestress_N']:g} N")
