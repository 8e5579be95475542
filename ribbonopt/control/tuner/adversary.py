"""The adversarial scenario search: a screening pool and a local search for the scenario
that violates a design's guarantees most (the objective, mode-1 damping by default,
below the achieved worst case, or another mode below its floor)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ribbonopt.control.plant.bank import ScenarioPlants, build_plants
from ribbonopt.control.tuner.design_set import DesignSet
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.plant.scenarios import (ScenarioSpace, antinode_scenario, densest_groups, group_scenario,
                                               random_scenarios, scenario_space, two_groups)
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario, Problem

__all__ = ["ScreeningPool", "antinode_crowds", "screening_pool", "adversary", "structured_extremes", "EXTREME_POSITIONS",
           "pattern_search", "REFINE_POLLS"]

#: Polls of the worst group's local search (6 candidates each, built and evaluated as one
#: batch: the cost of one candidate, as array sizes go here, not of six).
REFINE_POLLS = 4

#: The densest groups are slid along the deck in this many steps (L/16 = 0.82 m on the
#: default bridge); the refinement closes the gaps between them.
EXTREME_POSITIONS = 17


@dataclass(frozen=True)
class ScreeningPool:
    """The adversary's candidates, drawn and built once: every round screens the same
    scenarios against its own design, so only the local searches build plants."""

    groups: tuple  # (count, mass, centre, width) per group candidate
    scenarios: tuple[PedestrianScenario, ...]  # the groups, then the others
    plants: ScenarioPlants


def antinode_crowds(problem: Problem, chain, space: ScenarioSpace) -> list[PedestrianScenario]:
    """Per structural mode, the heaviest full crowd at that mode's antinodes."""
    if space.max_count_admissible == 0:
        return []
    modes = analyse_model(problem, PedestrianScenario("empty"), chain=chain).modes
    xs = np.linspace(0.02, space.deck_length_m - 0.02, 521)
    amp = chain.layout.interpolation_matrix(xs) @ modes.shapes
    hi = space.mass_range_kg[1]
    return [antinode_scenario(space, xs, amp[:, j], hi, name=f"antinodes_mode{j + 1}") for j in range(amp.shape[1])]


def structured_extremes(space: ScenarioSpace, positions: int = EXTREME_POSITIONS):
    """The declared space's extremes: each of a few head-counts packed as densely as
    admitted, at the heaviest mass, slid along the deck; and two groups (quarter points,
    sixths, quarter and midspan). Returns (group parameters, group scenarios, others)."""
    n = space.max_count_admissible
    if n == 0:
        return [], [], []
    hi = space.mass_range_kg[1]
    counts = sorted({1, max(1, n // 3), max(1, (2 * n) // 3), n})
    centres = np.linspace(0, space.deck_length_m, positions)
    scs = densest_groups(space, counts, centres, hi)
    groups = [(len(sc.masses_kg), hi, 0.5 * (sc.positions_m[0] + sc.positions_m[-1]),
               sc.positions_m[-1] - sc.positions_m[0]) for sc in scs]
    return groups, scs, two_groups(space, hi)


def screening_pool(P: DesignSet, problem: Problem, chain, rng, loop) -> ScreeningPool:
    """The adversary's candidates, drawn from the declared space with ``rng`` and built once for
    the design set's loop: random groups, the structured extremes, random individuals and
    each mode's antinode crowd."""
    sp = P.spec
    space = scenario_space(problem)
    lo, hi = sp.pedestrian_mass_range_kg
    nmax = space.max_count_admissible
    groups = []
    for _ in range(sp.adversarial_samples):
        n = int(rng.integers(1, max(nmax, 1) + 1)) if nmax else 0
        groups.append((n, float(rng.uniform(lo, hi)), float(rng.uniform(0, space.deck_length_m)),
                       float(rng.uniform(0, space.deck_length_m))))
    ext_groups, ext_scs, others = structured_extremes(space)
    scs = [group_scenario(space, *c) for c in groups] + ext_scs
    groups += ext_groups
    # and individuals at random places, as the held-out check draws them
    scs += random_scenarios(space, sp.adversarial_samples, int(rng.integers(1 << 30)))
    scs += others + antinode_crowds(problem, chain, space)
    pl = build_plants(problem, scs, loop, sp.sample_time_s, chain=chain, directions=P.directions)
    return ScreeningPool(tuple(groups), tuple(scs), pl)


def adversary(P: DesignSet, problem: Problem, chain, params: ControllerParams, target: float, pool: ScreeningPool,
               loop):
    """Search the scenario space for the worst violation of the design's guarantees."""
    sp = P.spec
    space = scenario_space(problem)
    lo, hi = sp.pedestrian_mass_range_kg

    def margin_on(bank, quick=False):
        # screening many candidates needs ranks, not digits: a shorter continuation
        ev = evaluate(bank, params, steps=4, newton=3) if quick else evaluate(bank, params)
        m1 = P.objective.of(ev) - target
        mo = P.floor_margins(ev, bank)
        return np.minimum(m1, mo)

    def margin_of(scs, quick=False):
        pl = build_plants(problem, scs, loop, sp.sample_time_s, chain=chain, directions=P.directions)
        return margin_on(pl.bank, quick)

    ng = len(pool.groups)
    m = margin_on(pool.plants.bank, quick=True)
    i_l, i_g = ng + int(np.argmin(m[ng:])), int(np.argmin(m[:ng]))
    m[[i_l, i_g]] = margin_on(pool.plants.bank.subset([i_l, i_g]))  # the two that matter, in full
    refined = [(float(m[i_l]), pool.scenarios[i_l])]
    n, mass, c, w = pool.groups[i_g]

    L = space.deck_length_m

    def poll(xs):
        scs = [group_scenario(space, n, float(np.clip(x[0], lo, hi)), x[1], x[2]) for x in xs]
        return margin_of(scs, quick=True)

    x_best, m_best = pattern_search(poll, np.array([mass, c, w]), float(m[i_g]),
                                    np.array([max(0.25 * (hi - lo), 1e-9), L / 16, L / 16]), polls=REFINE_POLLS)
    # the head-count is an integer: its neighbours at the refined place and stretch
    near = [k for k in (n - 2, n - 1, n + 1, n + 2) if 1 <= k <= space.max_count_admissible]
    if near:
        cand = [group_scenario(space, k, float(np.clip(x_best[0], lo, hi)), x_best[1], x_best[2]) for k in near]
        mk = margin_of(cand, quick=True)
        if mk.min() < m_best:
            n = near[int(np.argmin(mk))]
    s = group_scenario(space, n, float(np.clip(x_best[0], lo, hi)), x_best[1], x_best[2], name=f"adversarial_{n}p")
    m_s = float(margin_of([s])[0])  # the search ranked; the verdict is computed in full
    refined.append((min(float(m[i_g]), m_s), s if m_s <= m[i_g] else pool.scenarios[i_g]))
    refined.sort(key=lambda t: t[0])
    return refined


def pattern_search(f_batch, x0: np.ndarray, f0: float, steps: np.ndarray, polls: int):
    """Minimise ``f_batch`` (candidates (k, d) → values (k,)) by compass search from x0.

    Each poll tries x ± step along every axis at once; the best improvement moves x (and
    the next poll reaches twice as far along that axis, a pattern move), no improvement
    halves every step. Batched polls, because the adversary's cost is per call: a plant
    built and a continuation run for six scenarios costs little more than for one, where
    Nelder–Mead asks for one point at a time."""
    x, fx, h = np.asarray(x0, float), float(f0), np.asarray(steps, float).copy()
    d = x.size
    for _ in range(polls):
        E = np.vstack([np.diag(h), -np.diag(h)])
        cand = x[None, :] + E
        fc = np.asarray(f_batch(cand), float)
        j = int(np.argmin(fc))
        if fc[j] < fx:
            x, fx = cand[j], float(fc[j])
            h[j % d] *= 2
        else:
            h /= 2
    return x, fx
