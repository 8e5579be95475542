"""CLI conventions (part of issue 18): -v before or after the command, --json on
actuator synth, and every option explained in its help (no bare destination names)."""

from __future__ import annotations

import json
import re

import pytest

from ribbonopt.cli.main import build_parser, main


@pytest.mark.parametrize("argv, verbose", [(["-v", "model", "p.toml"], True), (["model", "p.toml", "-v"], True),
                                           (["model", "p.toml"], False), (["tune", "p.toml", "--verbose"], True)])
def test_verbose_before_or_after_the_command(argv, verbose):
    assert build_parser().parse_args(argv).verbose is verbose


@pytest.mark.parametrize("argv, quiet", [(["-q", "model", "p.toml"], True), (["model", "p.toml", "-q"], True),
                                         (["model", "p.toml"], False), (["tune", "p.toml", "--quiet"], True)])
def test_quiet_before_or_after_the_command(argv, quiet):
    assert build_parser().parse_args(argv).quiet is quiet


def test_verbose_and_quiet_together_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as e:
        main(["-v", "model", "problems/tub_setup_a.toml", "-q"])
    assert e.value.code == 2 and "-v and -q" in capsys.readouterr().err


def test_progress_goes_to_stderr_and_quiet_switches_it_off(fitted_problem, tmp_path, capsys, monkeypatch):
    """A tuning result exists; simulate draws its progress on stderr (stdout: results only),
    and -q draws none."""
    import rich.console

    from ribbonopt.cli import common
    from ribbonopt.control.loop.structure import ControllerParams
    from tuning_files import tuning_json

    made = []
    real = common.progress_console

    def spy():
        c = real()
        made.append(c)
        return c

    monkeypatch.setattr(common, "progress_console", spy)
    import ribbonopt.cli.simulate_cmd as sc

    monkeypatch.setattr(sc, "progress_console", spy)
    t = tmp_path / "t.json"
    t.write_text(json.dumps(tuning_json(fitted_problem,
                                        ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3))))
    argv = ["simulate", fitted_problem.source_file,  # the model alone: no vertex simulated
            "--load", "free", "--duration", "1", "--controller", str(t),
            "--results", str(tmp_path), "--no-figures"]
    assert main(argv) == 0
    assert made and all(isinstance(c, rich.console.Console) and c.stderr for c in made)
    out = capsys.readouterr().out
    assert "simulation" in out and "compiling" not in out  # the spinner's text is not in the results
    assert main([*argv, "-q"]) == 0


def test_actuator_synth_json(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["actuator", "synth", "--seed", "3", "--out", str(out), "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    rows = [ln for ln in out.read_text().splitlines() if ln and not ln.startswith("#")][1:]  # below the header
    assert js["out"] == str(out) and js["seed"] == 3 and js["points"] == len(rows) > 20
    assert js["pressures_bar"] == sorted(set(js["pressures_bar"]))


def test_every_option_has_a_help_text():
    from ribbonopt.cli.reference import cli_reference

    text = cli_reference()
    bare = re.findall(r"^\| `--([a-z-]+)[^`]*` \| ([a-z_]+)\. \|$", text, re.M)
    assert not [(opt, h) for opt, h in bare if h == opt.replace("-", "_")], bare


def test_one_flag_name_for_the_tuning_file_and_for_the_records_the_old_kept():
    from ribbonopt.cli.main import build_parser

    p = build_parser()
    for cmd in (["simulate", "x.toml", "--load", "walk"], ["sweep", "x.toml", "--over", "a=1"]):
        for flag in ("--tuning", "--controller"):
            assert p.parse_args([*cmd, flag, "t.json"]).controller == "t.json"
    assert p.parse_args(["export", "x.toml", "--tuning", "t.json"]).tuning == "t.json"
    for flag in ("--record", "--decay"):
        a = p.parse_args(["study", "x.toml", flag, "a.csv", "b.csv", "--no-figures"])
        assert a.decay == ["a.csv", "b.csv"] and a.no_figures
        assert p.parse_args(["identify", "x.toml", flag, "a.csv"]).decay == ["a.csv"]


def test_a_pipe_gets_one_line_per_stage_and_json_none(capsys):
    """Through a pipe no progress bar is drawn: tune says each stage on its own line instead."""
    from argparse import Namespace

    from ribbonopt.cli.common import stage_line

    stage_line(Namespace(json=False, quiet=False), "tune", 2, 9, "adversarial round 1")
    stage_line(Namespace(json=True, quiet=False), "tune", 3, 9, "held-out check")  # stdout is the JSON's
    stage_line(Namespace(json=False, quiet=True), "tune", 4, 9, "figures")
    assert capsys.readouterr().err == "tune: stage 2 of 9: adversarial round 1\n"


def test_sweep_tables_speak_in_the_units_the_rest_uses():
    """The console table: ζ in per cent with its symbol, units in brackets, no snake_case;
    the swept problem key stays as typed (the CSV and JSON keep the raw keys and fractions)."""
    from ribbonopt.cli.sweep_cmd import display_value, readable_header

    assert readable_header("worst_case_zeta1") == "worst-case ζ₁ (%)" and readable_header("zeta1") == "ζ₁ (%)"
    assert display_value("worst_case_zeta1", 0.0483) == pytest.approx(4.83)
    assert readable_header("f1_hz") == "f1 (Hz)" and readable_header("midspan_sag_m") == "midspan sag (m)"
    assert readable_header("peak_controlled_m_per_s2") == "peak controlled (m/s²)"
    assert readable_header("gain_Ns_per_m") == "gain (N s/m)" and readable_header("delay_s") == "delay (s)"
    assert readable_header("reduction_peak_percent") == "reduction peak (%)"
    assert readable_header("bridge.prestress_N") == "bridge.prestress_N" and display_value("bridge.prestress_N", 3e5) == 3e5
