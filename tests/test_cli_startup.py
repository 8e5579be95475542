"""The command line's parser is built without the numerical stack (issue 39): `ribbonopt
--help` and every usage error answer in a fraction of a second, and the heavy libraries
load only in the command that computes with them."""

from __future__ import annotations

import json
import os
import subprocess
import sys

#: Libraries whose import alone costs 0.2–1 s on the reference machine (scipy.signal 1.0 s,
#: matplotlib 0.3 s, cvxpy 0.9 s); numpy (0.1 s) and casadi (0.02 s) are cheap enough.
HEAVY = ("scipy", "matplotlib", "cvxpy", "clarabel", "rich")


def _modules_after(code: str) -> set[str]:
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
                         capture_output=True, text=True, env=env, check=True).stdout
    return {m.split(".")[0] for m in json.loads(out.splitlines()[-1])}


def test_building_the_parser_loads_no_heavy_library():
    loaded = _modules_after("from ribbonopt.cli.main import build_parser; build_parser()")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_help_loads_no_heavy_library():
    loaded = _modules_after("import contextlib, io\nfrom ribbonopt.cli.main import main\n"
                            "with contextlib.redirect_stdout(io.StringIO()):\n"
                            "    try: main(['identify', '--help'])\n"
                            "    except SystemExit: pass")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_parsers_record_kinds_are_the_classifiers():
    """--kind's choices come from the light schema module; they must be the kinds the
    classifier knows, and 'auto'."""
    from ribbonopt.cli.main import build_parser
    from ribbonopt.identify.classify import KINDS
    from ribbonopt.problem.schema import IDENTIFICATION_KINDS

    assert IDENTIFICATION_KINDS == ("auto", *KINDS)
    ns = build_parser().parse_args(["identify", "p.toml", "--kind", "hammer"])
    assert ns.kind == "hammer"
