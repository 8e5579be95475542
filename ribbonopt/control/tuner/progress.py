"""Where a tuning is: the stages ``tune`` announces, in order, and each one's expected
share of the work, for a progress bar and an estimate of the time left."""

from __future__ import annotations

from ribbonopt.control.plant.variants import plant_variants
from ribbonopt.control.plant.uncertainty import uncertainty_corners
from ribbonopt.problem.schema import Problem, TuningSpec

__all__ = ["stage_plan", "StageCounter", "stage_weights", "remaining_estimate_s", "STAGE_SECONDS"]


def stage_plan(spec: TuningSpec, *, certify: bool = True, compare_nominal: bool = True) -> tuple[str, ...]:
    """The stages ``tune`` announces through ``progress``, in order, for a progress bar.

    The adversarial rounds are planned at their maximum; a tuning that needs fewer skips
    ahead (the names after the rounds are unique, so a display can jump to them)."""
    plan = ["scenarios", "scan"] + (["nominal comparison"] if compare_nominal else []) + ["optimise"]
    for r in range(1, spec.adversarial_rounds + 1):
        plan += [f"adversarial search (round {r})", "optimise"]
    if certify:  # the declared boxes' checks run beside the others and are collected last
        plan += ["certificates", "closing scan of the scenario space", "delay and gain margins"]
        plan += ["every corner of the declared uncertainty"] if spec.uncertain else []
    return tuple(plan)


#: Seconds each stage took on the default problem (set-up A with the certificates, on this
#: project's 2-core machine while it was loaded, 2026-12-16); only their ratios are used,
#: to tell how far along a tuning is. Stages that scale with a count are per item.
STAGE_SECONDS = {"force loop of the muscles": 3.5, "scenarios": 0.2, "scan": 0.6, "nominal comparison": 0.5,
                 "optimise": 1.0, "adversarial search": 1.0, "closing scan of the scenario space": 2.0,
                 "delay and gain margins": 3.6, "continuous-time check": 8.0, "figures": 5.7,
                 # set-up B with target modes [1, 2, 3] (control/multimode), the same machine
                 "held-out scenarios": 1.5, "full-eigenvalue check": 11.0, "saturation certificate": 32.0,
                 "pareto front": 20.0}
#: … per LAPACK check of a closed loop (the certificates: the design set and the held-out
#: scenarios; 24 s for about 260 of them)
SECONDS_PER_LAPACK_CHECK = 0.09


#: … per (scenario, plant vertex, loop corner) of the product check (a plant build shared
#: by the corners, and a continuation; 17 s for 864 on the documented box of plants)
SECONDS_PER_PRODUCT_ROW = 0.02
#: design scenarios of the default problem, which the checks above are counted over
_DESIGN_ROWS = 60


def stage_weights(plan: tuple[str, ...], problem: Problem) -> tuple[float, ...]:
    """The expected share of each stage of ``plan`` (seconds on the default problem)."""
    spec = problem.tuning
    out = []
    for name in plan:
        key = "adversarial search" if name.startswith("adversarial search") else name
        if name == "certificates":
            out.append(SECONDS_PER_LAPACK_CHECK * (_DESIGN_ROWS + spec.heldout_scenarios))
        elif name == "every corner of the declared uncertainty":
            corners = len(uncertainty_corners(spec))
            vertices = len(plant_variants(spec, problem.bridge))
            out.append(_DESIGN_ROWS * (SECONDS_PER_LAPACK_CHECK * corners
                                       + SECONDS_PER_PRODUCT_ROW * vertices * (corners + 1)))
        else:
            out.append(STAGE_SECONDS.get(key, 1.0))
    return tuple(out)


def remaining_estimate_s(elapsed_s: float, done_weight: float, total_weight: float) -> float | None:
    """Seconds left, from the time the stages done so far took against their expected
    share; None until a tenth of the expected work is done (too early to say)."""
    if done_weight < 0.1 * total_weight or done_weight <= 0:
        return None
    return elapsed_s * (total_weight - done_weight) / done_weight


class StageCounter:
    """Maps the stage names ``tune`` announces to (index, count) in its plan: a repeated
    name ("optimise") is the next one after the current stage, a unique one jumps. With
    ``weights`` (:func:`stage_weights`) it also knows the share of the work done."""

    def __init__(self, plan: tuple[str, ...], weights: tuple[float, ...] | None = None):
        self.plan, self.at = plan, -1
        self.weights = weights if weights is not None else (1.0,) * len(plan)
        self.skipped: set[int] = set()  # stages jumped over (rounds not needed): no work at all

    def __call__(self, stage: str) -> tuple[int, int]:
        later = [i for i in range(self.at + 1, len(self.plan)) if self.plan[i] == stage]
        if later:
            self.skipped.update(range(self.at + 1, later[0]))
            self.at = later[0]
        return self.at + 1, len(self.plan)

    @property
    def done_weight(self) -> float:
        """The expected work of the stages run before the current one."""
        return float(sum(w for i, w in enumerate(self.weights[:max(self.at, 0)]) if i not in self.skipped))

    @property
    def total_weight(self) -> float:
        """The expected work of the plan without the stages it jumped over."""
        return float(sum(w for i, w in enumerate(self.weights) if i not in self.skipped))
