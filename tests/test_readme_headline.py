"""The README's headline figures are what the headline command computes (slow)."""

from __future__ import annotations

import re

import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow


def test_the_readme_quotes_the_headline_peaks():
    import matplotlib

    matplotlib.use("Agg")  # a test process, not the library
    from ribbonopt.report.headline import headline_figure

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    quoted = re.search(r"Peak midspan acceleration ([0-9.]+) m/s² uncontrolled, ([0-9.]+) m/s² controlled", text)
    assert quoted, "the README's caption no longer states the two peaks"
    fig = headline_figure(str(ROOT / "problems" / "tub_setup_a.toml"))
    labels = " ".join(t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts())
    peaks = dict(re.findall(r"(uncontrolled|controlled): peak ([0-9.]+) m/s²", labels))
    assert (peaks["uncontrolled"], peaks["controlled"]) == quoted.groups()


def test_the_readme_design_code_table_is_what_the_command_prints():
    from ribbonopt.report.code_comparison import code_comparison_rows, markdown_table

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    table = markdown_table(code_comparison_rows(str(ROOT / "problems" / "tub_setup_a.toml")))
    assert table in text, "README's design-code table is stale: python -m ribbonopt.report.code_comparison"
