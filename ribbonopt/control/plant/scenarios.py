"""Pedestrian scenarios for robust tuning: the declared space, a seeded design set,
structured extremes and random held-out ones.

A scenario is a group of n pedestrians (0 … n_max), each of mass in [m_lo, m_hi],
spread evenly over a stretch [centre − width/2, centre + width/2] of the deck. The
problem declares the densest crowd (``max_crowd_density_per_m2`` on ``deck_width_m``):
neighbours stand at least 1/(ρ w) apart along the deck, so a group of n occupies at
least (n − 1)/(ρ w). The design set covers the corners: empty deck, full deck spread,
groups on each quarter and at midspan, at the lightest and heaviest masses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.problem.schema import PedestrianScenario

__all__ = ["ScenarioSpace", "scenario_space", "design_scenarios", "random_scenarios", "random_groups",
           "group_scenario", "antinode_scenario", "densest_groups", "two_groups"]


@dataclass(frozen=True)
class ScenarioSpace:
    """The declared pedestrian space on a deck of ``deck_length_m``: up to ``max_count`` people
    of mass in ``mass_range_kg`` (kg), neighbours at least ``min_spacing_m`` apart."""

    deck_length_m: float
    max_count: int = 15
    mass_range_kg: tuple[float, float] = (70.0, 80.0)
    #: the closest two people stand along the deck (m): 1/(density × deck width); 0: any
    min_spacing_m: float = 0.0

    def min_width_m(self, n: int) -> float:
        """The shortest stretch a group of n can occupy."""
        return min(max(n - 1, 0) * self.min_spacing_m, self.deck_length_m)

    def clip(self, centre: float, width: float, n: int = 1) -> tuple[float, float]:
        """(centre_m, width_m) of a stretch moved and resized to fit: at least as wide as a group of
        ``n`` needs, at most the deck, and wholly on it."""
        L = self.deck_length_m
        width = float(np.clip(width, self.min_width_m(n), L))
        centre = float(np.clip(centre, width / 2, L - width / 2))
        return centre, width

    @property
    def max_count_admissible(self) -> int:
        """How many people the deck holds at the declared density (the head-count's cap)."""
        if self.min_spacing_m <= 0:
            return self.max_count
        return min(self.max_count, int(np.floor(self.deck_length_m / self.min_spacing_m + 1e-9)) + 1)


def scenario_space(problem) -> ScenarioSpace:
    """The space a problem's ``[tuning]`` declares, on its bridge."""
    sp, b = problem.tuning, problem.bridge
    return ScenarioSpace(b.length_m, sp.max_pedestrians, sp.pedestrian_mass_range_kg,
                         1.0 / (sp.max_crowd_density_per_m2 * b.deck_width_m))


def group_scenario(space: ScenarioSpace, n: int, mass_kg: float, centre_m: float, width_m: float,
                   name: str | None = None) -> PedestrianScenario:
    """``n`` pedestrians of ``mass_kg`` spread evenly over a stretch of the deck (clipped by
    :meth:`ScenarioSpace.clip`); n = 0 is the empty deck. Named by its numbers unless ``name``."""
    c, w = space.clip(centre_m, width_m, n)
    if n == 0:
        return PedestrianScenario(name or "empty")
    xs = np.full(n, c) if w == 0 or n == 1 else np.linspace(c - w / 2, c + w / 2, n)
    xs = np.clip(xs, 1e-6, space.deck_length_m - 1e-6)
    return PedestrianScenario(name or f"{n}x{mass_kg:.0f}kg@{c:.2f}m±{w / 2:.2f}",
                              tuple([float(mass_kg)] * n), tuple(map(float, xs)))


def design_scenarios(space: ScenarioSpace, extra: tuple[PedestrianScenario, ...] = (), seed: int = 1,
                     n_random: int = 20) -> list[PedestrianScenario]:
    """The seeded design set: the empty deck; at up to four head-counts and both extreme masses,
    a group packed at midspan, one spread over the deck and one on each quarter; ``extra``;
    ``n_random`` random scenarios (``seed``); duplicates dropped."""
    L, nmax = space.deck_length_m, space.max_count_admissible
    lo, hi = space.mass_range_kg
    out = [PedestrianScenario("empty")]
    # a space that admits nobody (max_pedestrians = 0) is the empty deck alone
    counts = sorted({n for n in (1, nmax // 3, (2 * nmax) // 3, nmax) if 1 <= n <= nmax})
    for n in counts:
        for m in (lo, hi):
            out.append(group_scenario(space, n, m, L / 2, 0.0 if n == 1 else min(L, n * 0.6)))
            out.append(group_scenario(space, n, m, L / 2, L * 0.95))
            for c in (L / 4, 3 * L / 4):
                out.append(group_scenario(space, n, m, c, L / 4))
    out += list(extra)
    out += random_scenarios(space, n_random, seed)
    seen, uniq = set(), []
    for s in out:
        key = (s.masses_kg, s.positions_m)
        if key not in seen:
            seen.add(key)
            uniq.append(s)
    return uniq


def random_scenarios(space: ScenarioSpace, n: int, seed: int) -> list[PedestrianScenario]:
    """Individuals at random places: uniform over the configurations that keep the
    declared spacing (positions drawn on the deck shortened by the gaps, then spread)."""
    rng = np.random.default_rng(seed)
    lo, hi = space.mass_range_kg
    s, L = space.min_spacing_m, space.deck_length_m
    out = []
    for i in range(n):
        k = int(rng.integers(0, space.max_count_admissible + 1))
        masses = rng.uniform(lo, hi, k)
        free = max(L - 0.1 - max(k - 1, 0) * s, 0.0)
        xs = 0.05 + np.sort(rng.uniform(0.0, free, k)) + s * np.arange(k)
        out.append(PedestrianScenario(f"random{seed}_{i}", tuple(map(float, masses)), tuple(map(float, xs))))
    return out


def random_groups(space: ScenarioSpace, n: int, seed: int, name: str = "group") -> list[PedestrianScenario]:
    """Clustered groups at random: head-count, mass, centre and stretch (at least the
    densest admissible one) uniform; what the held-out check draws beside individuals."""
    rng = np.random.default_rng(seed)
    lo, hi = space.mass_range_kg
    out = []
    for i in range(n):
        k = int(rng.integers(1, max(space.max_count_admissible, 1) + 1))
        w = float(rng.uniform(space.min_width_m(k), space.deck_length_m))
        out.append(group_scenario(space, k, float(rng.uniform(lo, hi)), float(rng.uniform(0, space.deck_length_m)), w,
                                  name=f"{name}{seed}_{i}"))
    return out


def densest_groups(space: ScenarioSpace, counts, centres_m, mass_kg: float) -> list[PedestrianScenario]:
    """Each head-count packed as densely as declared, slid along the deck; a wide group's
    centres clip to the same place near the ends, and each place is kept once."""
    out, seen = [], set()
    for n in counts:
        for c in centres_m:
            sc = group_scenario(space, n, mass_kg, c, 0.0, name=f"dense_{n}x{mass_kg:.0f}kg@{c:.2f}m")
            if sc.positions_m not in seen:
                seen.add(sc.positions_m)
                out.append(sc)
    return out


def two_groups(space: ScenarioSpace, mass_kg: float) -> list[PedestrianScenario]:
    """Two dense groups of half the crowd each, centred at two places (both quarter
    points, both sixths, a quarter point and midspan). Where the two would overlap, the
    second starts one spacing after the first, and both shift to stay on the deck."""
    n = space.max_count_admissible
    if n < 2:
        return []
    L, s, a, b = space.deck_length_m, space.min_spacing_m, n // 2, n - n // 2
    out = []
    for x1, x2, tag in ((L / 4, 3 * L / 4, "quarters"), (L / 6, 5 * L / 6, "sixths"), (L / 4, L / 2, "quarter_mid")):
        p1 = np.asarray(group_scenario(space, a, mass_kg, x1, 0.0).positions_m)
        p2 = np.asarray(group_scenario(space, b, mass_kg, x2, 0.0).positions_m)
        if p2[0] < p1[-1] + s:
            p2 = p2 + (p1[-1] + s - p2[0])
        xs = np.concatenate([p1, p2])
        xs = xs - max(0.0, xs[-1] - (L - 1e-6))  # back onto the deck
        if xs[0] < 0:  # the two together are longer than the deck
            continue
        out.append(PedestrianScenario(f"two_groups_{tag}_{n}x{mass_kg:.0f}kg", tuple([float(mass_kg)] * n),
                                      tuple(map(float, xs))))
    return out


def antinode_scenario(space: ScenarioSpace, positions_m: np.ndarray, amplitude: np.ndarray, mass_kg: float,
                      spacing_m: float | None = None, name: str = "antinodes") -> PedestrianScenario:
    """The full crowd where a mode moves most, which lowers that mode's frequency most.

    ``amplitude`` is the mode's vertical deck displacement at ``positions_m`` (a fine
    grid). Pedestrians go one by one to the free place of largest amplitude², at least
    ``spacing_m`` apart (default: the deck shared out two per place). On the default
    bridge this puts modes 2–7 lower than 100 random full crowds do (mode 1 not: there
    the crowd's weight also raises the tension). Such a crowd is rare among random
    placements, so neither the design set nor a random pool need contain it, yet it can
    decide a high mode's damping (set-up B's mode 7, unstable in one held-out scenario).
    """
    L, n = space.deck_length_m, space.max_count_admissible
    gap = max(L / (2 * max(n, 1)), space.min_spacing_m) if spacing_m is None else spacing_m
    weight = np.asarray(amplitude, float) ** 2
    free = np.ones(weight.shape, bool)
    xs = []
    for _ in range(n):
        if not free.any():
            break
        i = int(np.argmax(np.where(free, weight, -np.inf)))
        xs.append(float(positions_m[i]))
        free &= np.abs(positions_m - positions_m[i]) >= gap
    xs.sort()
    return PedestrianScenario(name, tuple([float(mass_kg)] * len(xs)), tuple(xs))
