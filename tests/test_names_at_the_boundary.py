"""Names that would reach generated C, a Makefile or a path are refused where they enter
(issue 14, part 1), and the generator refuses them again where they leave."""

from __future__ import annotations

import pytest

from ribbonopt.io.names import emit_identifier

HOSTILE = ["acc */ + 1 /*", "acc\n#include <stdio.h>", "x$(shell touch /tmp/pwned)", "../../etc", "a b", "",
           "ä", "1abc", "a" * 64, "acc\x00", "/abs"]


def _edit(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize("where, old", [("sensor", 'name = "acc_midspan"'), ("actuator", 'name = "midspan"'),
                                        ("problem", 'name = "tub_setup_a"'), ("scenario", 'name = "empty"')])
@pytest.mark.parametrize("bad", HOSTILE)
def test_hostile_names_are_refused_with_exit_2(tmp_path, capsys, where, old, bad):
    import tomllib

    from ribbonopt.cli.main import main

    src = open("problems/tub_setup_a.toml").read()
    if where in ("problem", "scenario") and bad in ("1abc", "a" * 64):
        pytest.skip("a plain folder name may start with a digit and be 64 long")
    new = old.split("=")[0] + "= " + _toml_str(bad)
    f = tmp_path / "p.toml"
    text = _edit(src, old, new)
    if where == "sensor":
        text = text.replace('sensor = "acc_midspan"', "sensor = " + _toml_str(bad))
    if where == "actuator":
        text = text.replace('actuator = "midspan"', "actuator = " + _toml_str(bad))
    f.write_text(text)
    tomllib.loads(text)  # the file itself is valid TOML: the refusal is the loader's
    rc = main(["model", str(f), "--results", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and "\x00" not in err and "\n#include" not in err
    assert not (tmp_path / "out").exists()


def _toml_str(s: str) -> str:
    import json

    return json.dumps(s)  # JSON's escapes (\uXXXX) are TOML's


@pytest.mark.parametrize("bad", HOSTILE)
def test_the_generator_refuses_them_too(bad):
    if bad in ("1abc", "a" * 64):
        assert emit_identifier(bad, "x") == bad  # a plain name, harmless in a comment
        return
    with pytest.raises(ValueError, match="refusing to write"):
        emit_identifier(bad, "a sensor name")
