"""``--figure-format png|svg|pdf`` on every command that draws figures: the files are of
the format asked for (an SVG parses as XML with an <svg> root, a PDF starts as one), and
the reports built from them hold together (embedded SVG; PDF linked, every link resolving)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from importlib import resources

import pytest

from report_check import check_report
from ribbonopt.cli.main import main

from conftest import DEFAULT_PROBLEM

#: every command that writes figures (the tuner's and the study's runs take minutes: their
#: flag is checked on the parser, their drawing by the same stage functions as here)
FIGURE_COMMANDS = (["model"], ["identify"], ["actuator", "fit"], ["actuator", "response"], ["tune"], ["simulate"],
                   ["study"], ["sweep"])


def _svg_ok(path) -> None:
    root = ET.parse(path).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg", (path, root.tag)


def _drawn(folder, fmt):
    return sorted(p for p in folder.rglob(f"*.{fmt}"))


@pytest.mark.parametrize("command", FIGURE_COMMANDS, ids=" ".join)
def test_every_figure_command_takes_the_format(command, capsys):
    from ribbonopt.cli.main import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args([*command, "--help"])
    out = capsys.readouterr().out
    assert "--figure-format {png,svg,pdf}" in out


def test_a_format_outside_the_three_is_refused_in_one_line(tmp_path, capsys):
    rc = _rc(["model", str(DEFAULT_PROBLEM), "--results", str(tmp_path), "--figure-format", "jpg"])
    err = capsys.readouterr().err
    assert rc == 2 and "invalid choice: 'jpg'" in err and "Traceback" not in err


def _rc(argv):
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's refusal
        return exc.code


@pytest.mark.parametrize("fmt", ["svg", "pdf"])
def test_the_stages_draw_in_the_format_and_the_report_holds_together(tmp_path, capsys, fitted_problem, fmt):
    """model, the force loop and a short simulation in ``fmt``, then the design report on
    them: every figure of the format and none in PNG; SVG embedded, PDF linked."""
    from ribbonopt.control.loop.structure import ControllerParams
    from ribbonopt.report.design_report import design_report

    from tuning_files import tuning_json

    t = tmp_path / "t.json"
    params = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
    t.write_text(json.dumps(tuning_json(fitted_problem, params)))
    common = ["--results", str(tmp_path), "--figure-format", fmt, "--json"]
    assert main(["model", str(fitted_problem.source_file), *common]) == 0
    assert main(["actuator", "response", str(fitted_problem.source_file), *common]) == 0
    rc = main(["simulate", str(fitted_problem.source_file), "--load", "walk", "--duration", "3", "--no-noise", "--tuning", str(t),
               *common])
    assert rc in (0, 1), capsys.readouterr().err  # 1: the goal is not met, everything written
    capsys.readouterr()
    folder = tmp_path / "tub_setup_a"
    drawn = _drawn(folder, fmt)
    names = {p.relative_to(folder).as_posix() for p in drawn}
    assert {f"mode_shapes.{fmt}", f"actuator/force_loop_frf.{fmt}", f"actuator/force_loop_steps.{fmt}",
            f"simulation/walk/acceleration.{fmt}", f"simulation/walk/spectrum.{fmt}",
            f"simulation/walk/actuator.{fmt}"} <= names
    assert _drawn(folder, "png") == []
    for p in drawn:
        if fmt == "svg":
            _svg_ok(p)
        else:
            assert p.read_bytes()[:5] == b"%PDF-", p
    # the report on these results: one summary for the one case (simulate writes summary.json for several)
    from ribbonopt.io.atomic import write_json

    case = json.loads((folder / "simulation" / "walk" / "simulation.json").read_text())
    write_json(folder / "simulation" / "summary.json", {"problem": "tub_setup_a", "cases": [{**case, "case": "walk"}]})
    html = design_report(fitted_problem, folder, figure_format=fmt)
    (folder / "report.html").write_text(html)
    assert check_report(html, folder) == []
    if fmt == "svg":
        # the mode shapes, the force loop's response, the walk's acceleration
        assert html.count("data:image/svg+xml;base64,") == 3 and "data:image/png" not in html
    else:
        assert "data:image" not in html and 'href="simulation/walk/acceleration.pdf"' in html


def test_a_design_report_in_pdf_links_across_to_the_design_folder(tmp_path, default_problem):
    """A study's report lives in results/<problem>/, its design's figures in results/<problem>_study/:
    the link is relative to the report, and the check resolves it from there."""
    from ribbonopt.report.design_report import design_report
    from ribbonopt.stages.model import write_model

    home, design = tmp_path / "p", tmp_path / "p_study"
    write_model(default_problem, design, figures="pdf")
    html = design_report(default_problem, design, study_folder=home, figure_format="pdf")
    assert 'href="../p_study/mode_shapes.pdf"' in html
    home.mkdir()
    assert check_report(html, home) == []


def test_the_identification_report_embeds_svg_and_links_pdf(tmp_path, capsys):
    for fmt in ("svg", "pdf"):
        out = tmp_path / fmt
        rc = main(["identify", str(DEFAULT_PROBLEM), "--results", str(out), "--figure-format", fmt, "--json"])
        assert rc == 0, capsys.readouterr().err
        capsys.readouterr()
        folder = out / "tub_setup_a" / "identification"
        html = (folder / "report.html").read_text()
        assert check_report(html, folder) == []
        drawn = _drawn(folder, fmt)
        assert drawn and _drawn(folder, "png") == []
        if fmt == "svg":
            for p in drawn:
                _svg_ok(p)
            assert html.count("data:image/svg+xml;base64,") == len(drawn)
        else:
            assert all(p.read_bytes()[:5] == b"%PDF-" for p in drawn)
            assert html.count(".pdf\"") == len(drawn)


def test_a_vector_figure_drawn_twice_is_the_same_file(tmp_path, default_problem):
    """No creation date in the file: a rerun that changes nothing rewrites the same bytes."""
    from ribbonopt.stages.model import write_model

    for fmt in ("svg", "pdf"):
        write_model(default_problem, tmp_path / "a", figures=fmt)
        write_model(default_problem, tmp_path / "b", figures=fmt)
        a, b = (tmp_path / d / f"mode_shapes.{fmt}" for d in "ab")
        assert a.read_bytes() == b.read_bytes(), fmt
