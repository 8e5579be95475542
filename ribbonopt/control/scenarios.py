"""Pedestrian scenarios for robust tuning: a seeded design set and random held-out ones.

A scenario is a group of n pedestrians (0 … n_max), each of mass in [m_lo, m_hi],
spread evenly over a stretch [centre − width/2, centre + width/2] of the deck (width 0:
all standing at one point). The design set covers the corners: empty deck, full deck
spread, groups on each quarter and at midspan, at the lightest and heaviest masses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.problem.schema import PedestrianScenario

__all__ = ["ScenarioSpace", "design_scenarios", "random_scenarios", "group_scenario", "antinode_scenario"]


@dataclass(frozen=True)
class ScenarioSpace:
    deck_length_m: float
    max_count: int = 15
    mass_range_kg: tuple[float, float] = (70.0, 80.0)

    def clip(self, centre: float, width: float) -> tuple[float, float]:
        L = self.deck_length_m
        width = float(np.clip(width, 0.0, L))
        centre = float(np.clip(centre, width / 2, L - width / 2))
        return centre, width


def group_scenario(space: ScenarioSpace, n: int, mass_kg: float, centre_m: float, width_m: float,
                   name: str | None = None) -> PedestrianScenario:
    c, w = space.clip(centre_m, width_m)
    if n == 0:
        return PedestrianScenario(name or "empty")
    xs = np.full(n, c) if w == 0 or n == 1 else np.linspace(c - w / 2, c + w / 2, n)
    xs = np.clip(xs, 1e-6, space.deck_length_m - 1e-6)
    return PedestrianScenario(name or f"{n}x{mass_kg:.0f}kg@{c:.2f}m±{w / 2:.2f}",
                              tuple([float(mass_kg)] * n), tuple(map(float, xs)))


def design_scenarios(space: ScenarioSpace, extra: tuple[PedestrianScenario, ...] = (), seed: int = 1,
                     n_random: int = 20) -> list[PedestrianScenario]:
    L, nmax = space.deck_length_m, space.max_count
    lo, hi = space.mass_range_kg
    out = [PedestrianScenario("empty")]
    counts = sorted({1, max(1, nmax // 3), max(1, (2 * nmax) // 3), nmax})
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
    rng = np.random.default_rng(seed)
    lo, hi = space.mass_range_kg
    out = []
    for i in range(n):
        k = int(rng.integers(0, space.max_count + 1))
        masses = rng.uniform(lo, hi, k)
        xs = np.sort(rng.uniform(0.05, space.deck_length_m - 0.05, k))
        out.append(PedestrianScenario(f"random{seed}_{i}", tuple(map(float, masses)), tuple(map(float, xs))))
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
    L, n = space.deck_length_m, space.max_count
    gap = L / (2 * max(n, 1)) if spacing_m is None else spacing_m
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
