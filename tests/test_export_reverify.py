"""Export re-verifies the tuning it is given (issue 14, part 2): every tampered file is
refused with exit 2 naming the field; an untouched one exports and its rebuilt loop
reproduces the recorded ζ₁ within 1 %."""

from __future__ import annotations

import copy
import json

import pytest

from ribbonopt.cli.main import main

pytestmark = pytest.mark.slow  # one full tune (about a minute) feeds every case


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    d = tmp_path_factory.mktemp("tuned")
    assert main(["tune", "problems/tub_setup_a.toml", "--results", str(d), "--no-figures"]) == 0
    return json.loads((d / "tub_setup_a" / "tuning.json").read_text())


def _set(js, path, value):
    js = copy.deepcopy(js)
    d = js
    keys = path.split(".")
    for k in keys[:-1]:
        d = d[k]
    d[keys[-1]] = value(d[keys[-1]]) if callable(value) else value
    return js


TAMPER = {
    "reference_hz negated": ("filter.reference_hz", lambda v: -v, "reference_hz"),
    "negative low-pass": ("filter.lowpass_hz", lambda v: -v, "filter"),
    "negative high-pass": ("filter.highpass_hz", lambda v: -v, "filter"),
    "gain 1e300": ("gain_Ns_per_m", 1e300, "gain_Ns_per_m"),
    "gain true": ("gain_Ns_per_m", True, "gain_Ns_per_m"),
    "high-pass above low-pass": ("filter.highpass_hz", 50.0, "filter"),
    "low-pass above Nyquist": ("filter.lowpass_hz", 900.0, "filter"),
    "loop as a string": ("loop", "modal", "loop"),
    "sign flipped": ("sign", lambda v: -v, "unstable"),
    # five times, the shipped design is unstable on the empty deck (its margin to
    # instability there, which `ribbonopt tune` prints, is between 3 and 4 for the design of
    # 1902 N s/m) and still within the gain bound of 15 000 N s/m; 5 % more is stable but
    # not what the tuning records
    "gain five times": ("gain_Ns_per_m", lambda v: 5 * v, "unstable"),
    "gain 5 % high": ("gain_Ns_per_m", lambda v: 1.05 * v, "re-verification"),
    "sample time": ("sample_time_s", 2e-3, "sample_time_s"),
    "one design scenario's record": ("zeta_per_scenario", lambda v: v[:5] + [[1.05 * v[5][0]] + v[5][1:]] + v[6:],
                                     "zeta_per_scenario[5]"),
    "a design pedestrian off the deck": ("design_scenarios", lambda v: v[:-1] + [{**v[-1], "positions_m": [40.0]
                                                                                   * len(v[-1]["positions_m"])}],
                                          "off the deck"),
    "worst case pasted from elsewhere": ("worst_case_zeta1", lambda v: 1.2 * v, "worst_case_zeta1"),
    "force-loop delay": ("force_loop_model.delay_s", 5.0, "force_loop_model"),
}


@pytest.mark.parametrize("case", sorted(TAMPER))
def test_a_tampered_tuning_is_refused(tuned, tmp_path, capsys, case):
    path, value, words = TAMPER[case]
    f = tmp_path / "tuning.json"
    f.write_text(json.dumps(_set(tuned, path, value)))
    rc = main(["export", "problems/tub_setup_a.toml", "--tuning", str(f), "--out", str(tmp_path / "pkg"),
               "--no-compile-check"])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "pkg").exists()


def test_an_untouched_tuning_exports_and_reproduces_its_damping(tuned, tmp_path, default_problem):
    from ribbonopt.control.controller import TunedController
    from ribbonopt.codegen.verify import reverify

    f = tmp_path / "tuning.json"
    f.write_text(json.dumps(tuned))
    assert main(["export", "problems/tub_setup_a.toml", "--tuning", str(f), "--out", str(tmp_path / "pkg"),
                 "--no-compile-check"]) == 0
    tc = TunedController.from_json(tuned, str(f))
    got = reverify(default_problem, tc.checked_design(default_problem), tc.choice(default_problem))["scenarios"]
    # every design scenario and the worst case, each rebuilt from the runtime numbers
    assert len(got) == len(tuned["design_scenarios"]) + 1
    for row, recorded in zip(got, tuned["zeta_per_scenario"]):
        assert row["zeta1"] == pytest.approx(recorded[0], rel=0.01) and row["spectral_radius"] < 1
    assert got[-1]["zeta1"] == pytest.approx(tuned["worst_case_zeta1"], rel=0.01)


def test_a_package_binds_the_tuning_content(tuned, tmp_path):
    import hashlib

    f = tmp_path / "tuning.json"
    f.write_text(json.dumps(tuned))
    assert main(["export", "problems/tub_setup_a.toml", "--tuning", str(f), "--out", str(tmp_path / "pkg"),
                 "--no-compile-check"]) == 0
    manifest = json.loads((tmp_path / "pkg" / "manifest.json").read_text())
    assert manifest["tuning_sha256"] == hashlib.sha256(f.read_bytes()).hexdigest()
