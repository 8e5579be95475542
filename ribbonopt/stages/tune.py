"""The tune stage: ``tuning.json`` (the tuned controller, :mod:`ribbonopt.control.controller`)
and its figures."""

from __future__ import annotations

from pathlib import Path

__all__ = ["write_tuning", "tuning_plan", "tuning_weights", "TUNING_FIGURES", "MARGINS_FIGURE", "LOOP_FIGURE"]

TUNING_FIGURES = ("tuning_plane.png", "root_locus.png", "damping_per_mode.png")
MARGINS_FIGURE = "margins.png"  # with the certificates only
LOOP_FIGURE = "loop_margins.png"  # with the certificates only


def tuning_plan(problem, *, figures: bool | str = True, certify: bool = True) -> tuple[str, ...]:
    """The stages :func:`write_tuning` announces through ``progress``, in order."""
    from ribbonopt.control.progress import stage_plan

    if problem.tuning.multimode:
        from ribbonopt.control.multimode.tuning import stage_plan_multimode

        return ("force loop of the muscles",) + stage_plan_multimode(problem.tuning, certify=certify) + \
            (("figures",) if figures else ())

    return (("force loop of the muscles",) + stage_plan(problem.tuning, certify=certify) + ("continuous-time check",)
            + (("figures",) if figures else ()))


def tuning_weights(problem, plan: tuple[str, ...]) -> tuple[float, ...]:
    """The expected share of each stage of :func:`tuning_plan` (for a time estimate)."""
    from ribbonopt.control.progress import stage_weights

    return stage_weights(plan, problem)


def write_tuning(problem, folder: Path, *, figures: bool | str = True, certify: bool = True, progress=None):
    """(:class:`~ribbonopt.control.tuning.TuningResult`, the document written to tuning.json);
    ``figures``: False, True (png) or a format of :data:`~ribbonopt.io.atomic.FIGURE_FORMATS`."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.continuous_check import continuous_mode1
    from ribbonopt.control.controller import TUNING_FILE, tuning_document
    from ribbonopt.control.tuning import tune
    from ribbonopt.io.atomic import figure_format, save_figure, write_json

    say = progress or (lambda s: None)
    fmt = figure_format(figures)
    say("force loop of the muscles")
    loop = equivalent_loop(problem).equivalent
    if problem.tuning.multimode:
        return _write_multimode(problem, Path(folder), loop, fmt=fmt, certify=certify, say=say)
    res = tune(problem, loop, progress=say, certify=certify)
    say("continuous-time check")
    cc = continuous_mode1(res.plants.sampled[0].cont, res.params)
    figs = {}
    if fmt:
        from ribbonopt.report.tuning_figures import (damping_figure, loop_figure, margins_figure, plane_figure,
                                                     root_locus_figure)

        say("figures")
        figs = dict(zip(TUNING_FIGURES, (plane_figure(res), root_locus_figure(res), damping_figure(res))))
        if res.margins is not None:
            figs[MARGINS_FIGURE] = margins_figure(res)
        if res.loop_margins:
            figs[LOOP_FIGURE] = loop_figure(res)
    js = tuning_document(problem, res, cc)
    for name, fig in figs.items():
        save_figure(Path(folder) / name, fig, fmt=fmt)
    write_json(Path(folder) / TUNING_FILE, js)
    return res, js


PARETO_FIGURE, PARETO_TABLE, MULTIMODE_DAMPING_FIGURE = "pareto.png", "pareto.md", "damping_per_mode.png"


def _write_multimode(problem, folder: Path, loop, *, fmt: str | None, certify: bool, say):
    """Several target modes (control/multimode): tuning.json with loop.kind = multimode,
    the Pareto front as a figure and a table, and the damping of every mode."""
    from ribbonopt.control.multimode.document import multimode_document
    from ribbonopt.control.multimode.tuning import tune_multimode
    from ribbonopt.control.controller import TUNING_FILE
    from ribbonopt.io.atomic import save_figure, write_json, write_text

    res = tune_multimode(problem, loop, progress=say, pareto=True, heldout=True, full_check=certify)
    js = multimode_document(problem, res, loop)
    if fmt:
        from ribbonopt.report.multimode_figures import multimode_damping_figure, pareto_figure

        say("figures")
        save_figure(folder / MULTIMODE_DAMPING_FIGURE, multimode_damping_figure(res), fmt=fmt)
        if res.pareto is not None:
            save_figure(folder / PARETO_FIGURE, pareto_figure(js), fmt=fmt)
    if res.pareto is not None:
        from ribbonopt.report.multimode_figures import pareto_table

        write_text(folder / PARETO_TABLE, pareto_table(js))
    write_json(folder / TUNING_FILE, js)
    return res, js
