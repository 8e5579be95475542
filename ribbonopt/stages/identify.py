"""The identification stage: ``identification/`` with the report and the identified problem.

When a record does not match the model (``IdentificationResult.refused``), the report and
``identification.json`` are written, so the refusal is explained with its pairing table,
but no identified problem file: one left from an earlier run in the same folder is
removed, so nothing downstream designs on it.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["write_identification"]


def write_identification(problem, folder: Path, records=(), *, figures: bool | str = True, progress=None, **options):
    """:class:`~ribbonopt.identify.stage.IdentificationResult`; ``options`` go to
    :func:`ribbonopt.identify.stage.identify` (configuration, channel, band_hz, method, kind)."""
    from ribbonopt.identify.stage import identify
    from ribbonopt.io.atomic import (figure_file, figure_format, json_safe, render_figure, write_bytes, write_json,
                                     write_text)

    say = progress or (lambda s: None)
    res = identify(problem, list(records or ()), progress=say, **options)
    out = Path(folder) / "identification"
    text = None if res.refused else res.updated_toml_in(out)
    html = None
    fmt = figure_format(figures)
    if fmt:
        from ribbonopt.report.identification_report import identification_figures, identification_html

        say("figures and report")
        # each figure drawn once: the report embeds the bytes of the file written beside it
        drawn = {name: render_figure(fig, fmt) for name, fig in identification_figures(res).items()}
        # before any file: a report that fails leaves none
        html = identification_html(res, drawn, updated_toml=text, figure_format=fmt)
        for name, data in drawn.items():
            write_bytes(figure_file(out / name, fmt), data)
    identified = out / f"{problem.name}_identified.toml"
    if res.refused:
        identified.unlink(missing_ok=True)
    else:
        write_text(identified, text)
    if html is not None:
        write_text(out / "report.html", html)
    write_json(out / "identification.json", json_safe(res.to_json()))
    return res
