"""The library draws its figures without switching the user's matplotlib backend (a
notebook keeps its own); the command line chooses Agg for itself."""

from __future__ import annotations


def test_drawing_a_figure_keeps_the_backend(default_model):
    import matplotlib

    from ribbonopt.report.model_figures import mode_shape_figure

    before = matplotlib.get_backend()
    matplotlib.use("pdf")  # a backend nobody would pick by accident
    try:
        fig = mode_shape_figure(default_model)
        assert matplotlib.get_backend() == "pdf"
        assert fig.axes
    finally:
        matplotlib.use(before)
