"""The tune stage: ``tuning.json`` (the tuned controller, :mod:`ribbonopt.control.controller`)
and its figures."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

__all__ = ["write_tuning", "start_force_loop", "tuning_plan", "tuning_weights", "tuning_outputs", "TUNING_FIGURES", "MARGINS_FIGURE", "LOOP_FIGURE"]

TUNING_FIGURES = ("tuning_plane.png", "root_locus.png", "damping_per_mode.png")
MARGINS_FIGURE = "margins.png"  # with the certificates only
LOOP_FIGURE = "loop_margins.png"  # with the certificates only


def tuning_plan(problem, *, figures: bool | str = True, certify: bool = True) -> tuple[str, ...]:
    """The stages :func:`write_tuning` announces through ``progress``, in order."""
    from ribbonopt.control.tuner.tuning import tuning_strategy

    strategy = tuning_strategy(problem)
    return (("force loop of the muscles",) + strategy.plan(problem.tuning, certify=certify)
            + _OUTPUTS[strategy.name].after_tuning + (("figures",) if figures else ()))


def tuning_weights(problem, plan: tuple[str, ...]) -> tuple[float, ...]:
    """The expected share of each stage of :func:`tuning_plan` (for a time estimate)."""
    from ribbonopt.control.tuner.progress import stage_weights

    return stage_weights(plan, problem)


def start_force_loop(problem):
    """The muscles' force loop the tuning closes (:func:`~ribbonopt.actuator.force_control.equivalent_loop`:
    4000 steps of the nonlinear loop, 1-2 s), started in a forked child
    (:class:`~ribbonopt.threads.Forked`) for :func:`write_tuning`'s ``force_loop``: a
    command starts it before it imports the tuner, whose second of imports then runs
    beside it. None for an inertial actuator (its amplifier is the model itself)."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.threads import Forked

    return None if problem.inertial is not None else Forked(equivalent_loop, problem)


def write_tuning(problem, folder: Path, *, figures: bool | str = True, certify: bool = True, progress=None,
                 force_loop=None):
    """(the tuner's result, the document written to tuning.json): the result a
    :class:`~ribbonopt.control.tuner.tuning.TuningResult` or, with several target modes, a
    :class:`~ribbonopt.control.multimode.tuning.MultiModeResult`; ``figures``: False, True
    (png) or a format of :data:`~ribbonopt.io.atomic.FIGURE_FORMATS`; ``force_loop``: the
    job of :func:`start_force_loop`, when started."""
    from ribbonopt.actuator.force_control import equivalent_loop
    from ribbonopt.control.tuner.tuning import tune, tuning_strategy
    from ribbonopt.io.atomic import figure_format

    say = progress or (lambda s: None)
    fmt = figure_format(figures)
    output = _OUTPUTS[tuning_strategy(problem).name]
    say("force loop of the muscles" if problem.inertial is None else "the inertial actuator's amplifier")
    loop = (force_loop.result() if force_loop is not None else equivalent_loop(problem)).equivalent
    res = tune(problem, loop, progress=say, certify=certify)
    return res, output.write(problem, Path(folder), res, loop, fmt=fmt, say=say)


def _write_single(problem, folder: Path, res, loop, *, fmt: str | None, say) -> dict:
    """One channel: the continuous-time check, tuning.json and the tuning's figures."""
    from ribbonopt.control.checks.continuous import continuous_mode1
    from ribbonopt.control.controller import TUNING_FILE, tuning_document
    from ribbonopt.io.atomic import save_figure, write_json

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
        save_figure(folder / name, fig, fmt=fmt)
    write_json(folder / TUNING_FILE, js)
    return js


PARETO_FIGURE, PARETO_TABLE, MULTIMODE_DAMPING_FIGURE = "pareto.png", "pareto.md", "damping_per_mode.png"


def _write_joint(problem, folder: Path, res, loop, *, fmt: str | None, say) -> dict:
    """Several target modes (control/multimode): tuning.json with loop.kind = multimode,
    the Pareto front as a figure and a table, and the damping of every mode."""
    from ribbonopt.control.multimode.document import multimode_document
    from ribbonopt.control.controller import TUNING_FILE
    from ribbonopt.io.atomic import save_figure, write_json, write_text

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
    return js


@dataclass(frozen=True)
class _Output:
    """What the stage does with a strategy's result: the stages it adds after the tuner's
    and ``write(problem, folder, result, loop, fmt=, say=)`` → the tuning.json document."""

    after_tuning: tuple[str, ...]
    write: Callable[..., dict]
    #: the files it writes beside tuning.json (figures as their PNG name; those drawn only
    #: with some results may be missing)
    files: tuple[str, ...]


#: per :data:`~ribbonopt.control.tuner.tuning.STRATEGIES` name
_OUTPUTS = {"single": _Output(("continuous-time check",), _write_single, (*TUNING_FIGURES, MARGINS_FIGURE, LOOP_FIGURE)),
            "joint": _Output((), _write_joint, (MULTIMODE_DAMPING_FIGURE, PARETO_FIGURE, PARETO_TABLE))}


def tuning_outputs(problem) -> tuple[str, ...]:
    """The files :func:`write_tuning` may write beside tuning.json for ``problem``'s strategy."""
    from ribbonopt.control.tuner.tuning import tuning_strategy

    return _OUTPUTS[tuning_strategy(problem).name].files
