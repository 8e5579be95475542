"""The identification stage: ``identification/`` with the report and the identified problem."""

from __future__ import annotations

from pathlib import Path

__all__ = ["write_identification"]


def write_identification(problem, folder: Path, records=(), *, figures: bool = True, progress=None, **options):
    """:class:`~ribbonopt.identify.stage.IdentificationResult`; ``options`` go to
    :func:`ribbonopt.identify.stage.identify` (configuration, channel, band_hz, method, kind)."""
    from ribbonopt.identify.stage import identify
    from ribbonopt.io.atomic import json_safe, save_figure, write_json, write_text

    say = progress or (lambda s: None)
    res = identify(problem, list(records or ()), progress=say, **options)
    out = Path(folder) / "identification"
    text = res.updated_toml_in(out)
    html = None
    if figures:
        from ribbonopt.report.identification_report import identification_figures, identification_html

        say("figures and report")
        figs = identification_figures(res)
        for name, fig in figs.items():
            save_figure(out / name, fig)
        html = identification_html(res, figs, updated_toml=text)
    write_text(out / f"{problem.name}_identified.toml", text)
    if html is not None:
        write_text(out / "report.html", html)
    write_json(out / "identification.json", json_safe(res.to_json()))
    return res
