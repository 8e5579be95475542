"""The model stage: ``model.json`` and ``mode_shapes.png``."""

from __future__ import annotations

from pathlib import Path

__all__ = ["write_model", "MODEL_FILES"]

MODEL_FILES = ("model.json", "mode_shapes.png")


def write_model(problem, folder: Path, scenario: str | None = None, *, figures: bool | str = True):
    """:class:`~ribbonopt.model.analysis.ModelResult` of ``scenario``, written to ``folder``;
    ``figures``: False, True (png) or a format of :data:`~ribbonopt.io.atomic.FIGURE_FORMATS`."""
    from ribbonopt.io.atomic import figure_format, save_figure, write_json
    from ribbonopt.model.analysis import analyse_model

    res = analyse_model(problem, scenario)
    data = res.to_json()
    fmt = figure_format(figures)
    if fmt:
        from ribbonopt.report.model_figures import mode_shape_figure

        save_figure(Path(folder) / "mode_shapes.png", mode_shape_figure(res), fmt=fmt)
    write_json(Path(folder) / "model.json", data)
    return res
