"""The exported design end to end (issue 17, part 1): from the package export writes,
its runtime configuration read back from manifest.json gives the tuning's damping in
every mode, on the empty deck and the worst scenario, within 0.5 %; a controlled
nonlinear free decay, read off by the identification code, gives the tuning's ζ₁ within
1 %. A one-sample delay error and a 2 % gain error in the package fail the check."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.cli.main import main
from ribbonopt.codegen.manifest import read_manifest
from ribbonopt.codegen.runtime_loop import runtime_mode_damping
from ribbonopt.control.plant.sampled import continuous_plant, sample_plant
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario

PARAMS = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
#: what the test holds the package to: the tuner and the package are the same discrete loop
TOLERANCE = 0.005


@pytest.fixture(scope="module")
def exported(default_problem, tmp_path_factory):
    from tuning_files import tuning_json

    from conftest import force_loop

    d = tmp_path_factory.mktemp("exported")
    # the force-loop model the tuner uses: the muscles' own loop, reduced
    tuning = tuning_json(default_problem, PARAMS, loop_model=force_loop(default_problem))
    (d / "t.json").write_text(json.dumps(tuning))
    assert main(["export", str(default_problem.source_file), "--tuning", str(d / "t.json"), "--out", str(d / "pkg"),
                 "--no-compile-check"]) == 0
    return tuning, read_manifest(d / "pkg")  # the package read back, through its one reader


def _plants(problem, tuning):
    fl = tuning["force_loop_model"]
    loop = LoopModel(fl["a_s"], fl["b_s"], fl["c_s2"], fl["delay_s"])
    w = tuning["worst_scenario"]
    scenarios = {"empty": PedestrianScenario("empty"),
                 w["name"]: PedestrianScenario(w["name"], tuple(w["masses_kg"]), tuple(w["positions_m"]))}
    return {k: sample_plant(continuous_plant(analyse_model(problem, sc), loop), 1e-3) for k, sc in scenarios.items()}


def _worst_deviation(problem, tuning, cfg) -> float:
    recorded = dict(zip(tuning["scenarios"], tuning["zeta_per_scenario"]))
    worst = 0.0
    for name, plant in _plants(problem, tuning).items():
        z, mac = runtime_mode_damping(plant, cfg)
        assert mac.min() > 0.9  # every mode found by its shape
        worst = max(worst, float(np.max(np.abs(z - np.array(recorded[name])) / np.array(recorded[name]))))
    return worst


def test_the_package_has_the_designed_damping_in_every_mode(default_problem, exported):
    tuning, manifest = exported
    cfg = manifest.runtime()
    assert _worst_deviation(default_problem, tuning, cfg) < TOLERANCE


@pytest.mark.parametrize("defect", ["delay one sample late", "gain 2 % high"])
def test_a_defect_in_the_package_fails_the_check(default_problem, exported, defect):
    tuning, manifest = exported
    cfg = manifest.runtime()
    if defect.startswith("delay"):
        bad = replace(cfg, delay_n0=cfg.delay_n0 + 1)
    else:
        bad = replace(cfg, gain_Ns_per_m=tuple(tuple(1.02 * v for v in row) for row in cfg.gain_Ns_per_m))
    assert _worst_deviation(default_problem, tuning, bad) > TOLERANCE


def test_a_controlled_nonlinear_decay_read_off_by_identification(default_problem, exported):
    """The nonlinear closed loop (the twin of the exported controller, muscles and all),
    released from a 5 mm mode-1 deflection; the decay analysis of identify reads ζ₁."""
    from ribbonopt.control.controller import controller_for
    from ribbonopt.identify.records import clean_record
    from ribbonopt.identify.survey import analyse_record
    from ribbonopt.simulate.case import Simulator
    from ribbonopt.simulate.loads import LoadCase

    tuning, _ = exported
    choice = controller_for(default_problem, tuning, "t.json")
    sim = Simulator(default_problem, choice, noise_rms_m_per_s2=0.0)
    out = sim.simulate(LoadCase("free", 20.0, initial_mode=1, initial_amplitude_m=0.005), controlled_only=True)
    run = out.run("controlled")
    lo, hi = out.slices["acc"]
    rec = clean_record("controlled decay", run.series.t_s, run.series.y[:, lo:hi], ["acc_midspan"], ["m/s^2"])
    an = analyse_record(rec, band_hz=(0.5, 5.0), method="decay")
    m1 = min(an.modes, key=lambda m: abs(m.frequency_hz - 1.33))
    empty = tuning["zeta_per_scenario"][tuning["scenarios"].index("empty")][0]
    assert m1.zeta == pytest.approx(empty, rel=0.01)
