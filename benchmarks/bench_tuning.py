"""Robust tuning of the default problem as fitted (its declared uncertainty left out, as
the targets were set) against a 50 × 50 grid over (g, τ) (issues 16, 17); the shipped
default with its declared box is timed once beside it, and its structure search
(``structure = "auto"``) beside a grid over the chosen structure on the same design set,
alternating (issue 38: ≤ 15 s, the grid's best not above the search's).

Both use the same scenario set, the same evaluator (root continuation, full accuracy:
6 steps, Newton to 1e-9) and the same constraints (the design floors and the force
range): the grid with the filter fixed at the optimiser's corner, one design at a time,
as a designer scanning by hand would. One design at a time is the grid's faster path
here: evaluated 10 or 50 designs to a batch, a design costs 58–74 ms against 21 ms alone
(the batch arrays leave numpy's overhead-bound regime). The two sides run alternately,
three times each, so a change in the machine's speed (this one varies by 1.5× within
minutes) hits both alike. The tuning target is the optimisation the issue names (scan,
IPOPT, adversarial rounds); the run as ``ribbonopt tune`` does it, with certificates,
held-out check, closing scan and margins, is timed once beside it.

Then as a user runs them (issues 39 and 38): ``ribbonopt tune`` of the shipped set-up A
as a command, everything on but the figures, and its structure search as ``ribbonopt
tune --no-certify`` runs it, each alternating with the previous code (bench_issue39's
baseline tree: ``RIBBONOPT_BENCH_BASELINE=DIR``, else its commit unpacked), with their
CPU seconds and the machine's load; the command beside this run's grid too (≥ 10×).
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks.common import Row, alternate, spread
from ribbonopt.actuator.force_control import equivalent_loop
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.tuner.nlp import force_amplitude_N
from ribbonopt.control.tuner.stroke import stroke_demand
from ribbonopt.control.tuner.tuning import tune
from ribbonopt.problem.loader import load_problem


def _grid(problem, res, n: int) -> float:
    p, pl = res.params, res.plants
    live = pl.bank.other_modes
    w1 = 2 * np.pi * pl.open_loop_hz[:, 0]
    # inertial actuators: the proof mass's stroke at the design response, as the tuner holds it
    stroke = stroke_demand(problem, res.loop, res.directions, problem.tuning.design_acceleration_m_per_s2)
    best = -np.inf
    for tau in np.linspace(*problem.tuning.delay_bounds_s, n):
        for g in np.linspace(problem.tuning.gain_bounds_Ns_per_m[0] + 1.0, problem.tuning.gain_bounds_Ns_per_m[1], n):
            q = p.with_(gains_Ns_per_m=(float(g),), delay_s=float(tau))
            ev = evaluate(pl.bank, q)
            if not ev.converged.all():
                continue
            if np.where(live, ev.zeta - res.design_floors[None, :], np.inf).min() < 0:
                continue
            if np.max(force_amplitude_N(q, w1, 1.0)) > res.force_available_N:
                continue
            if stroke is not None and np.max(stroke.ratios(q, w1)) > 1.0:
                continue
            best = max(best, float(ev.zeta[:, 0].min()))
    return best


#: The shipped set-up A's declared uncertainty left out: the model as fitted, which the
#: targets below (and docs/control.md's Speed section) were set on.
NOTHING_DECLARED = dict(extra_loop_delay_s=(0.0, 0.0), actuator_gain_range=(1.0, 1.0), prestress_range_N=None,
                        bearing_stiffness_range_N_per_m=None)


def _tuning_beside_grid(problem, loop, n_grid: int, repeat: int):
    """(tuning times, grid times, the tuning's result, the grid's best worst-case ζ1), alternating."""
    out: dict = {}

    def tuning():
        out["res"] = tune(problem, loop, compare_nominal=False, certify=False)

    def grid():
        out["grid"] = _grid(problem, out["res"], n_grid)

    t_tune, t_grid = alternate(tuning, grid, repeat=repeat)
    return t_tune, t_grid, out["res"], out["grid"]


def run(smoke: bool = False) -> list[Row]:
    shipped = load_problem("problems/tub_setup_a.toml")
    problem = replace(shipped, tuning=replace(shipped.tuning, **NOTHING_DECLARED))
    loop = equivalent_loop(problem).equivalent
    n_grid, repeat = (5, 1) if smoke else (50, 3)
    out: dict = {}
    t_tune, t_grid, res, best = _tuning_beside_grid(problem, loop, n_grid, repeat)
    t_opt, t_base = float(np.median(t_tune)), float(np.median(t_grid))
    grid_what = f"{n_grid}×{n_grid} (g, τ) grid, same scenarios, evaluator and constraints ({spread(t_grid)})"
    rows = [
        Row(f"robust tuning, default problem (scan+IPOPT+adversarial), {spread(t_tune)}", t_opt, "s",
            baseline=t_base, baseline_what=grid_what, target="< 5 s and ≥ 20× faster",
            met=t_opt < 5 and t_base / t_opt >= 20),
        Row("  the first of them, in a fresh process", t_tune[0], "s", target="< 5 s", met=t_tune[0] < 5),
        Row(f"worst-case ζ1 over {len(res.scenario_names)} scenarios", 100 * res.worst_case_zeta1, "%",
            baseline=100 * best, baseline_what=f"best on the {n_grid}×{n_grid} grid", target="≥ grid − 0.05 pp",
            met=res.worst_case_zeta1 >= best - 0.0005),
    ]
    # issue 21: the same tuning with a declared box (−5 … +10 ms of loop delay, gain 0.8–1.2),
    # and with docs/control.md's box of plants (16 rebuilt vertices), alternating
    boxed = replace(problem, tuning=replace(problem.tuning, extra_loop_delay_s=(-0.005, 0.010),
                                            actuator_gain_range=(0.8, 1.2)))
    plants = replace(problem, tuning=replace(problem.tuning, prestress_range_N=(270e3, 330e3),
                                             mass_scale_range=(0.95, 1.05), force_loop_time_scale=(0.8, 1.5),
                                             sample_jitter_s=2e-4))

    def box_tuning():
        out["box"] = tune(boxed, loop, compare_nominal=False, certify=False)

    def plant_tuning():
        out["plants"] = tune(plants, loop, compare_nominal=False, certify=False)

    if smoke:
        t_box, t_pl = alternate(box_tuning, lambda: None, repeat=1)[0], None
    else:
        t_box, t_pl = alternate(box_tuning, plant_tuning, repeat=3)
    per_nominal = f"the nominal tuning of this run, {t_opt:.3g} s"
    rows.append(Row(f"  with a declared box (−5 … +10 ms, gain 0.8–1.2; worst ζ1 {100 * out['box'].worst_case_zeta1:.2f} %), "
                    f"{spread(t_box)}", float(np.median(t_box)), "s", baseline=t_opt, baseline_what=per_nominal,
                    target="< 10 s", met=float(np.median(t_box)) < 10))
    if t_pl is not None:
        rows.append(Row("  with a declared box of plants (prestress ±10 %, mass ±5 %, force loop ×0.8–1.5, "
                        f"±0.2 ms jitter; worst ζ1 {100 * out['plants'].worst_case_zeta1:.2f} %), {spread(t_pl)}",
                        float(np.median(t_pl)), "s", baseline=t_opt, baseline_what=per_nominal,
                        target="< 10 s", met=float(np.median(t_pl)) < 10))
    if not smoke:  # issue 38: the shipped default, its declared box, as `ribbonopt tune --no-certify` designs it
        t0 = time.perf_counter()
        res_shipped = tune(shipped, loop, compare_nominal=False, certify=False)
        t_shipped = time.perf_counter() - t0
        rows.append(Row(f"  the shipped default with its declared uncertainty (−5 … +20 ms, gain 0.7–1.3, prestress "
                        f"and bearings; worst ζ1 {100 * res_shipped.worst_case_zeta1:.2f} %), once", t_shipped, "s",
                        baseline=t_opt, baseline_what=per_nominal))
    if not smoke:  # issue 18: what one BLAS thread (ribbonopt/threads.py) is worth, alternating
        import os

        from threadpoolctl import threadpool_limits

        def unlimited():
            os.environ["RIBBONOPT_BLAS_THREADS"] = "0"
            try:  # and the limit benchmarks/__main__.py sets for every module lifted
                with threadpool_limits(limits=os.cpu_count(), user_api="blas"):
                    tune(problem, loop, compare_nominal=False, certify=False)
            finally:
                os.environ.pop("RIBBONOPT_BLAS_THREADS")

        one, many = alternate(lambda: tune(problem, loop, compare_nominal=False, certify=False), unlimited, repeat=3)
        rows.append(Row(f"  the tuning with one BLAS thread, the default ({spread(one)})", float(np.median(one)), "s",
                        baseline=float(np.median(many)),
                        baseline_what=f"BLAS threads unlimited, RIBBONOPT_BLAS_THREADS=0 ({spread(many)})"))
    rows += _structure_search(shipped, loop, smoke)
    rows += _generic_footbridge(n_grid, repeat)
    if not smoke:  # a minute of certificates: not what a smoke run is for
        t0 = time.perf_counter()
        full = tune(problem, loop)
        rows += [Row("  as `ribbonopt tune` runs it (certificates, held-out, closing scan, margins)",
                     time.perf_counter() - t0, "s"),
                 Row("    its worst-case ζ1 (the same design)", 100 * full.worst_case_zeta1, "%")]
        rows += _command_rows(t_base, n_grid)
    return rows


def _search_problem(tree: Path, folder: Path) -> Path:
    """``tree``'s set-up A with ``structure = "auto"`` in its [tuning] (the search of
    :func:`_structure_search` as a problem file)."""
    text = (tree / "problems/tub_setup_a.toml").read_text()
    head, sep, tail = text.partition("\n[tuning]\n")
    if not sep:
        raise RuntimeError("problems/tub_setup_a.toml has no [tuning] table to put the structure search in")
    out = folder / f"search-{abs(hash(str(tree)))}.toml"
    out.write_text(head + sep + 'structure = "auto"\n' + tail)
    return out


def _command_rows(grid_s: float, n_grid: int) -> list[Row]:
    """Issues 39 and 38 as a user runs them: ``ribbonopt tune`` of the shipped set-up A as
    a command, everything on but the figures, and its structure search as ``ribbonopt tune
    --no-certify`` runs it, each alternating with the previous code (bench_issue39's tree:
    RIBBONOPT_BENCH_BASELINE, else its commit), three and two times; the command beside
    this run's grid too (issue 39: ≥ 10× faster than it)."""
    import tempfile

    from benchmarks.bench_issue39 import ROOT, _baseline_tree, _command, _pair

    rows = []
    with tempfile.TemporaryDirectory(prefix="ribbonopt-bench-tuning-") as tmp:
        tmp = Path(tmp)
        base = _baseline_tree(tmp)
        sides = [(ROOT, "now")] + ([(base, "base")] if base else [])

        def both(argv_of, repeat):
            runs = {side: [] for _, side in sides}
            for _ in range(repeat):
                for tree, side in sides:
                    runs[side].append(_command(tree, argv_of(tree, side), check=True))
            return runs["now"], runs.get("base")

        now, before = both(lambda tree, side: ["-q", "tune", "problems/tub_setup_a.toml", "--no-figures", "--results",
                                               str(tmp / f"tune-{side}")], 3)
        row = _pair("`ribbonopt tune` set-up A as a command, everything on (--no-figures)", now, before, 4.0, 24.1,
                    "stated: 24.1 s on an idle machine (issue 39)")
        rows += [row, Row(f"    the same command against this run's {n_grid} × {n_grid} grid", row.value, "s", grid_s,
                          "the grid's median above", "≥ 10× faster", grid_s / row.value >= 10)]
        now, before = both(lambda tree, side: ["-q", "tune", str(_search_problem(tree, tmp)), "--no-certify",
                                               "--no-figures", "--results", str(tmp / f"search-{side}")], 2)
        rows.append(_pair("the structure search as `ribbonopt tune --no-certify` runs it (structure = \"auto\")", now,
                          before, SEARCH_TARGET_S, 35.2, "stated: 35.2 s at load 2.5-5 (docs/control.md)"))
    return rows


#: Issue 38's target: the shipped default's tuning with its declared uncertainty and the
#: structure search, as `ribbonopt tune --no-certify` runs it.
SEARCH_TARGET_S = 15.0
#: The smoke run's candidates (two, one of them the search's usual winner): the code path,
#: not the figure.
SMOKE_STRUCTURES = ("first_order+bandpass@1", "butterworth2+notch@5")


def _structure_search(shipped, loop, smoke: bool) -> list[Row]:
    """Issue 38: the shipped set-up A, its declared uncertainty (−5 … +20 ms, gain
    ×0.7–1.3, prestress and bearings) and ``structure = "auto"``, beside a (g, τ) grid with
    the chosen structure's filter values fixed, on the search's design set (the same
    structure and box), alternating."""
    tuning = replace(shipped.tuning, structure=("auto",))
    if smoke:  # two candidates, a small design set and one round: the code path in seconds
        tuning = replace(tuning, structure=SMOKE_STRUCTURES, random_scenarios=2, adversarial_rounds=1)
    problem = replace(shipped, tuning=tuning)
    n_grid, repeat = (3, 1) if smoke else (12, 2)
    t_tune, t_grid, res, best = _tuning_beside_grid(problem, loop, n_grid, repeat)
    t = float(np.median(t_tune))
    chosen = next(r for r in res.structure_search if r["chosen"])["structure"]
    ranked = len(res.structure_search)
    full = sum(bool(r.get("tuned_in_full")) for r in res.structure_search)
    return [
        Row(f"structure search, shipped set-up A with its declared uncertainty ({ranked} ranked, {full} tuned in "
            f"full; chosen {chosen}), {spread(t_tune)}", t, "s", baseline=float(np.median(t_grid)),
            baseline_what=f"{n_grid}×{n_grid} (g, τ) grid, {chosen}'s filter fixed, the search's "
                          f"{len(res.scenario_names)} design rows ({spread(t_grid)})",
            target=f"≤ {SEARCH_TARGET_S:g} s", met=t <= SEARCH_TARGET_S),
        Row("  its worst-case ζ1 over the design set", 100 * res.worst_case_zeta1, "%", baseline=100 * best,
            baseline_what=f"best on the {n_grid}×{n_grid} grid", target="≥ the grid's best",
            met=res.worst_case_zeta1 >= best),
    ]


def _generic_footbridge(n_grid: int, repeat: int) -> list[Row]:
    """Issue 40: a modal footbridge with an inertial actuator, the tuning beside the same
    grid over (g, τ) on its own scenarios, alternating."""
    problem = load_problem("problems/generic_steel_footbridge.toml")
    t_tune, t_grid, res, best = _tuning_beside_grid(problem, equivalent_loop(problem).equivalent, n_grid, repeat)
    t_opt = float(np.median(t_tune))
    return [
        Row(f"robust tuning, generic steel footbridge (modal, inertial actuator), {spread(t_tune)}", t_opt, "s",
            baseline=float(np.median(t_grid)),
            baseline_what=f"{n_grid}×{n_grid} (g, τ) grid, same scenarios, evaluator and constraints ({spread(t_grid)})",
            target="< 5 s", met=t_opt < 5),
        Row(f"  its worst-case ζ1 over {len(res.scenario_names)} scenarios", 100 * res.worst_case_zeta1, "%",
            baseline=100 * best, baseline_what=f"best on the {n_grid}×{n_grid} grid", target="≥ grid − 0.05 pp",
            met=res.worst_case_zeta1 >= best - 0.0005),
    ]
