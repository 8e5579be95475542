"""An internal error is exit 3 and one line pointing to the saved traceback (issue 14, part 8)."""

from __future__ import annotations

import re

from ribbonopt.cli.main import main


def test_an_internal_error_is_one_line_and_a_log(tmp_path, capsys, monkeypatch):
    import ribbonopt.model.analysis as analysis

    def broken(*a, **k):
        raise ZeroDivisionError("planted \x1b[31m defect")

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(analysis, "analyse_model", broken)
    rc = main(["model", "problems/tub_setup_a.toml", "--results", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 3 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "\x1b" not in err
    log = re.search(r"the traceback is in (\S+\.log)", err).group(1)
    text = open(log).read()
    assert "Traceback" in text and "ZeroDivisionError" in text
