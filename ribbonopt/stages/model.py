"""The model stage: ``model.json`` and ``mode_shapes.png``."""

from __future__ import annotations

from pathlib import Path

__all__ = ["write_model", "MODEL_FILES"]

MODEL_FILES = ("model.json", "mode_shapes.png")


def write_model(problem, folder: Path, scenario: str | None = None, *, figures: bool = True):
    """:class:`~ribbonopt.model.analysis.ModelResult` of ``scenario``, written to ``folder``."""
    from ribbonopt.io.atomic import save_figure, write_json
    from ribbonopt.model.analysis import analyse_model

    res = analyse_model(problem, scenario)
    data = res.to_json()
    if figures:
        from ribbonopt.report.model_figures import mode_shape_figure

        save_figure(Path(folder) / "mode_shapes.png", mode_shape_figure(res))
    write_json(Path(folder) / "model.json", data)
    return res
