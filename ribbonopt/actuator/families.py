"""The force-map families, registered once: what the problem loader, the CLI and the fit
read to know which families exist, their coefficients and how many a fit estimates."""

from __future__ import annotations

from dataclasses import dataclass

from ribbonopt.actuator.forcemap import PhysicsMap, SarosiMap
from ribbonopt.registry import KindRecipe, recipe

__all__ = ["ForceMapFamily", "FAMILIES", "family"]


@dataclass(frozen=True)
class ForceMapFamily:
    name: str
    map_class: type  # built from the coefficients in ``coefficient_keys`` order
    coefficient_keys: tuple[str, ...]  # keys of [muscle.coefficients]
    positive_coefficients: bool  # every coefficient must be > 0
    fitted_parameters: int  # free parameters of 'ribbonopt actuator fit'


FAMILIES = {
    "sarosi": ForceMapFamily("sarosi", SarosiMap, ("a", "b", "c", "d", "e", "f"), False, 6),
    "physics": ForceMapFamily("physics", PhysicsMap, ("A_m2", "B_m2", "k"), True, 3),
}


def family(name: str) -> ForceMapFamily:
    return FAMILIES[name]


recipe(KindRecipe(
    "force-map family", "actuator/families.py: FAMILIES",
    "ForceMapFamily: map class, coefficient keys, sign rule, fitted parameters",
    ("actuator/forcemap.py", "actuator/families.py", "actuator/fitting.py"), ("docs/actuator.md",),
    "the map (force and its derivatives), its registry entry, and its constrained least-squares form",
    "the loader ([muscle] family, [muscle.coefficients]) and actuator fit --model; the C code and the "
    "twin use the map through its CasADi form"))
