"""`ribbonopt identify` and `ribbonopt study` with records on a bridge given by its modes
(issue 40; ribbonopt/identify/stage.py, docs/modal-bridge.md, docs/identify.md).

Synthetic hammer records of the generic footbridge's three modes (2, 8, 18 Hz; four
accelerometers at 6, 12, 18 and 24 m, the hammer at 8 m) with 30 dB of white noise and
50 Hz hum are paired with the modal bridge by frequency and by MAC of its shapes read
between stations at the channels, and their damping is written into each retained mode's
``damping_percent``; the frequencies stay the bridge's. A record of another structure is
refused naming the model modes it lacks; the study identifies, then tunes, simulates,
exports and reports on the identified bridge.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ribbonopt.errors import ProblemError
from ribbonopt.problem.loader import load_problem

ROOT = Path(__file__).resolve().parents[1]
GENERIC = ROOT / "problems" / "generic_steel_footbridge.toml"
L = 30.0
CHANNELS = {"a1": 6.0, "a2": 12.0, "a3": 18.0, "a4": 24.0}
HAMMER_M = 8.0
ZETA = (0.006, 0.005, 0.008)  # the "measured" damping, unlike the file's 0.4 % in every mode
#: hammer records: ζ within 5 % of its value at 20 dB (docs/identify.md, "Measured accuracy");
#: these are at 30 dB with hum on top
ZETA_RTOL = 0.05
IDENTIFICATION = "[identification]\nchannel_positions_m = { " + ", ".join(f"{c} = {x}" for c, x in CHANNELS.items()) + " }\n"


def _hammer(path: Path, freqs, zetas, shapes, seed: int = 0, channels=CHANNELS) -> Path:
    """A hammer record at the channels: modes ``shapes(k, x)``, 30 dB noise, 50 Hz hum."""
    from ribbonopt.labdata.files import write_record
    from ribbonopt.labdata.modal import ModalSystem, hammer_record

    xs = list(channels.values())
    phi = np.array([[shapes(k, x) for k in range(len(freqs))] for x in xs])
    system = ModalSystem(np.array(freqs, float), np.array(zetas, float), phi,
                         np.array([[shapes(k, HAMMER_M) for k in range(len(freqs))]]), tuple(channels), None)
    h = hammer_record(system, fs=200.0, duration_s=60.0, impacts_s=(1.0,), force_N=2000.0)
    rms = np.sqrt(np.mean(h.data**2, axis=0))
    rng = np.random.default_rng(seed)
    y = h.data + 10 ** (-30 / 20) * rms * rng.standard_normal(h.data.shape)
    y = y + 0.3 * rms * np.sin(2 * np.pi * 50.0 * h.t_s)[:, None]
    return write_record(path, h.t_s, y, list(h.channels), "csv-comma", unit="m/s^2")


def _beam(k: int, x: float) -> float:
    return math.sin((k + 1) * math.pi * x / L)


def _problem(tmp_path: Path, extra: str = "") -> Path:
    text = GENERIC.read_text().replace("#:schema ../docs", f"#:schema {ROOT}/docs")
    path = tmp_path / "generic_steel_footbridge.toml"
    path.write_text(text + "\n" + IDENTIFICATION + extra)
    return path


def test_the_records_damping_is_written_into_the_modal_bridge_and_its_frequencies_kept(tmp_path):
    """The record's modes 2 % above the bridge's (within the pairing's 5 %): paired with
    MAC ≈ 1, their damping within the documented accuracy written per mode, the
    frequencies left at the bridge's with a warning; the identified problem loads."""
    from ribbonopt.stages.identify import write_identification

    freqs = (2.04, 8.16, 18.36)
    rec = _hammer(tmp_path / "hammer.csv", freqs, ZETA, _beam)
    res = write_identification(load_problem(_problem(tmp_path)), tmp_path / "out", [rec], figures=False)
    assert not res.refused and not res.missing
    pairs = res.pairings[0]
    assert [p.model_mode for p in pairs] == [1, 2, 3] and min(p.mac for p in pairs) > 0.99
    assert {1, 3} <= set(res.modal_damping)  # mode 2's interval may be too wide to write (then it says so)
    for mode, v in res.modal_damping.items():
        assert v["zeta"] == pytest.approx(ZETA[mode - 1], rel=ZETA_RTOL)
    written = tmp_path / "out" / "identification" / "generic_steel_footbridge_identified.toml"
    ident = load_problem(written)
    assert ident.bridge.kind == "modal" and ident.name == "generic_steel_footbridge_identified"
    for k, m in enumerate(ident.bridge.modes):
        expect = res.modal_damping[k + 1]["zeta"] if k + 1 in res.modal_damping else 0.004  # else the file's
        assert m.damping_ratio == pytest.approx(expect, abs=5e-8)  # written to 1e-5 percent
        assert m.frequency_hz == [2.0, 8.0, 18.0][k] and m.modal_mass_kg == 15000.0
    for mode in set(range(1, 4)) - set(res.modal_damping):
        assert any(w.startswith(f"mode {mode}: damping") and "not written" in w for w in res.warnings)
    assert any("keeps the bridge's frequencies" in w for w in res.warnings if w.startswith("mode 1:"))
    assert "damping of mode(s)" in ident.bridge.source
    doc = json.loads((tmp_path / "out" / "identification" / "identification.json").read_text())
    assert doc["refused"] is False and doc["model_frequencies_hz"] == pytest.approx([2.0, 8.0, 18.0], rel=1e-9)


def test_asked_for_the_records_frequencies_replace_the_bridge_s(tmp_path):
    """``modal_frequencies = "identified"``: the paired modes' frequencies are the record's
    (hammer: within 0.1 %, docs/identify.md), the modal masses and shapes stay."""
    from ribbonopt.stages.identify import write_identification

    freqs = (2.04, 8.16, 18.36)
    rec = _hammer(tmp_path / "hammer.csv", freqs, ZETA, _beam)
    pr = load_problem(_problem(tmp_path, 'modal_frequencies = "identified"\n'))
    res = write_identification(pr, tmp_path / "out", [rec], figures=False)
    ident = load_problem(tmp_path / "out" / "identification" / "generic_steel_footbridge_identified.toml")
    np.testing.assert_allclose([m.frequency_hz for m in ident.bridge.modes], freqs, rtol=1e-3)
    assert [m.modal_mass_kg for m in ident.bridge.modes] == [15000.0] * 3
    assert [m.shape for m in ident.bridge.modes] == [m.shape for m in pr.bridge.modes]
    assert not any("keeps the bridge's frequencies" in w for w in res.warnings)


def test_a_bridge_made_from_an_identification_is_re_identified_from_its_own_channels(tmp_path):
    """A modal bridge built from identify's result (shapes at a1–a3, 7.5/15/22.5 m, damping
    1.2 % and 0.8 % there) and a later hammer record of the same channels: the record
    pairs through the bridge's own channel positions (no [identification] positions), the
    new damping goes into the bridge's damping_percent list, and the identified file,
    written in another folder, still finds the identification it is made from."""
    from ribbonopt.stages.identify import write_identification

    three = {"a1": 7.5, "a2": 15.0, "a3": 22.5}
    modes = [{"frequency_hz": f, "zeta": z, "shape": [_beam(k, x) for x in three.values()], "method": "damped_sine_fit"}
             for k, (f, z) in enumerate(((2.0, 0.012), (8.0, 0.008)))]
    (tmp_path / "id.json").write_text(json.dumps({"problem": "x", "records": [
        {"file": "first.csv", "channels": list(three), "analysis": {"modes": modes}}]}))
    problem = tmp_path / "beam.toml"
    problem.write_text('name = "beam"\n[bridge]\nkind = "modal"\nlength_m = 30.0\nidentification = "id.json"\n'
                       'channel_positions_m = { a1 = 7.5, a2 = 15.0, a3 = 22.5 }\nmodal_mass_kg = [15000, 15000]\n'
                       '[actuator]\nkind = "inertial"\n[[actuators]]\nname = "mid"\nposition_m = 15.0\n'
                       '[[sensors]]\nname = "acc"\nposition_m = 15.0\nkind = "acceleration"\n')
    rec = _hammer(tmp_path / "second.csv", (2.0, 8.0), ZETA[:2], _beam, channels=three)
    res = write_identification(load_problem(problem), tmp_path / "out", [rec], figures=False)
    assert not res.refused and [p.model_mode for p in res.pairings[0]] == [1, 2]
    assert min(p.mac for p in res.pairings[0]) > 0.99  # paired by shape too: the positions were found
    ident = load_problem(tmp_path / "out" / "identification" / "beam_identified.toml")
    for mode, v in res.modal_damping.items():
        assert v["zeta"] == pytest.approx(ZETA[mode - 1], rel=ZETA_RTOL)
        assert ident.bridge.modes[mode - 1].damping_ratio == pytest.approx(v["zeta"], abs=5e-8)
    assert 1 in res.modal_damping
    assert [m.frequency_hz for m in ident.bridge.modes] == [2.0, 8.0]


def test_a_record_of_another_structure_is_refused_naming_what_does_not_pair(tmp_path):
    """The issue's other footbridge (a first mode near 12 Hz at 1.4 %, a second at 27 Hz):
    nothing pairs with 2, 8 or 18 Hz; the refusal names the missing model modes and the
    unpaired measured ones, and no identified problem is written (CLI exit 1)."""
    from ribbonopt.cli.main import main

    rec = _hammer(tmp_path / "other.csv", (12.1, 27.0), (0.014, 0.012), _beam)
    out = tmp_path / "res"
    stale = out / "generic_steel_footbridge" / "identification" / "generic_steel_footbridge_identified.toml"
    stale.parent.mkdir(parents=True)
    stale.write_text("left from an earlier run")
    rc = main(["identify", str(_problem(tmp_path)), "--record", str(rec), "--results", str(out), "--no-figures"])
    assert rc == 1 and not stale.exists()
    doc = json.loads((stale.parent / "identification.json").read_text())
    assert doc["refused"] is True
    why = " ".join(doc["missing"])
    assert "does not match this model" in why and "mode(s) 1 (2 Hz)" in why
    assert sorted(round(u["frequency_hz"], 1) for u in doc["unpaired_modes"]) == [12.1, 27.0]


@pytest.mark.parametrize("argv, extra, key, words", [
    (["--configuration", "x"], "", "identification.configuration", "no prestress or stiffness to fit"),
    ([], "", "records", "is identified from records"),
    (["--record"], '[bridge]\nkind = "modal"\nlength_m = 30.0\nidentification = "id.json"\n'
                   'channel_positions_m = { a1 = 6.0 }\nmodal_mass_kg = [15000]\n',
     "identification.modal_frequencies", "the modes come from [bridge] identification"),
    (["--record"], "plate chain", "identification.modal_frequencies", "only a bridge of kind 'modal'"),
])
def test_what_a_modal_bridge_cannot_identify_is_refused_with_exit_2(tmp_path, capsys, argv, extra, key, words):
    from ribbonopt.cli.main import main

    problem = _problem(tmp_path)
    if extra == "plate chain":
        problem.write_text((ROOT / "problems" / "tub_setup_a.toml").read_text().replace(
            "#:schema ../docs", f"#:schema {ROOT}/docs").replace(
            "\n[identification]\n", '\n[identification]\nmodal_frequencies = "identified"\n', 1))
        assert 'modal_frequencies = "identified"' in problem.read_text()
    elif extra:
        (tmp_path / "id.json").write_text(json.dumps({"problem": "x", "records": [{"file": "h.csv", "channels": ["a1"], "analysis": {
            "modes": [{"frequency_hz": 2.0, "zeta": 0.01, "shape": [1.0], "method": "damped_sine_fit"}]}}]}))
        text = problem.read_text().split("[bridge]")[0] + extra + "[actuator]" + problem.read_text().split("[actuator]")[1]
        problem.write_text(text.replace("[identification]\n", '[identification]\nmodal_frequencies = "identified"\n'))
    rec = [] if not argv else ["--record", str(_hammer(tmp_path / "h.csv", (2.0, 8.0, 18.0), ZETA, _beam))]
    argv = [a for a in argv if a != "--record"]
    rc = main(["identify", str(problem), *rec, *argv, "--results", str(tmp_path / "r"), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2 and f"[{key}]" in err and words in err and "Traceback" not in err
    assert not any((tmp_path / "r").rglob("*.toml"))


@pytest.mark.slow  # the whole study, 14 CPU s; the default run has identify on a modal bridge here and the study without records (test_modal_study.py)
def test_the_study_with_records_identifies_then_designs_on_the_identified_modal_bridge(tmp_path, monkeypatch):
    """identify → tune → simulate → export → report (fast representative: a small tuning
    without certificates, 2 s load cases): the design the study tunes carries the records'
    damping, so the design's open-loop mode-1 damping is the identified one."""
    from ribbonopt.stages import tune as tune_stage
    from ribbonopt.study.pipeline import run_study
    from tests.test_modal_study import QUICK_TUNING

    real = tune_stage.write_tuning
    monkeypatch.setattr(tune_stage, "write_tuning", lambda *a, **k: real(*a, **{**k, "certify": False}))
    path = _problem(tmp_path, QUICK_TUNING)
    path.write_text(path.read_text().replace('design_code = "hivoss"', 'design_code = "hivoss"\nduration_s = 2.0'))
    rec = _hammer(tmp_path / "hammer.csv", (2.0, 8.0, 18.0), ZETA, _beam)
    res = run_study(str(path), str(tmp_path / "results"), decay_files=[str(rec)], figures=False)
    assert {k: v["status"] for k, v in res.stages.items()} == {
        "model": "computed", "identify": "computed", "actuator": "skipped", "tune": "computed",
        "simulate": "computed", "export": "computed", "report": "computed"}
    design = load_problem(res.design_file)
    assert design.name == "generic_steel_footbridge_study"
    assert design.bridge.modes[0].damping_ratio == pytest.approx(ZETA[0], rel=ZETA_RTOL)
    model = json.loads((res.design_folder / "model.json").read_text())
    assert model["damping_ratios"][0] == pytest.approx(design.bridge.modes[0].damping_ratio, rel=1e-9)
    assert (res.design_folder / "controller" / "manifest.json").is_file()
    assert {c.case for c in res.verdict.cases} >= {"crowd_TC1", "crowd_TC2", "crowd_TC3"}
    raw = tomllib.loads(Path(res.design_file).read_text())
    assert "damping" not in raw or "ratios_percent" not in raw["damping"]  # a modal bridge's damping is per mode


def test_the_study_stops_at_identify_on_a_record_of_another_structure(tmp_path, capsys):
    """`ribbonopt study --record` with the other footbridge's record: exit 1 at the
    identify stage, naming the missing modes; nothing is tuned or designed."""
    from ribbonopt.cli.main import main

    rec = _hammer(tmp_path / "other.csv", (12.1, 27.0), (0.014, 0.012), _beam)
    rc = main(["study", str(_problem(tmp_path)), "--record", str(rec), "--results", str(tmp_path / "res"),
               "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 1 and "identification refused" in err and "mode(s) 1 (2 Hz)" in err and "Traceback" not in err
    assert not (tmp_path / "res" / "generic_steel_footbridge_study").exists()
    assert not list((tmp_path / "res").rglob("tuning.json"))
