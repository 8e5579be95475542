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
