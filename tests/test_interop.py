"""python-control and MATLAB interop (issue 15, part 7): the exported loop, rebuilt as
control.StateSpace objects and closed with control.feedback, has the tuner's ζ₁."""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.loop.directions import single_loop
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.control.controller import Controller
from ribbonopt.problem.schema import PedestrianScenario

control = pytest.importorskip("control", reason="python-control is the optional extra 'control'")

LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.0023)
PARAMS = ControllerParams((6800.0,), 0.1573, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
SCENARIOS = [PedestrianScenario("empty"), PedestrianScenario("worst", (80.0,) * 5, (5.0, 5.8, 6.5, 7.2, 8.0))]


def test_control_feedback_of_the_exported_loop_gives_the_tuners_damping(default_problem):
    from ribbonopt.interop.python_control import control_loops

    ev = evaluate(build_plants(default_problem, SCENARIOS, LOOP, 1e-3, directions=single_loop(1, 1, 0, 0)).bank, PARAMS)
    for i, sc in enumerate(SCENARIOS):
        loops = control_loops(default_problem, Controller.single_loop(PARAMS, default_problem, source="test"), LOOP, sc)
        assert loops.closed.dt == pytest.approx(1e-3) and loops.plant.input_labels == ["dF_midspan"]
        assert loops.controller.input_labels == ["acc_midspan"]
        z = loops.closed.poles()
        j = int(np.argmin(np.abs(z - ev.z[i, 0])))  # the pole nearest the tuner's mode-1 pole
        s = np.log(z[j]) / 1e-3
        assert -s.real / abs(s) == pytest.approx(ev.zeta[i, 0], rel=1e-6)
        assert np.max(np.abs(z)) < 1  # and the whole loop is stable, as the tuner says


def test_control_margin_of_the_open_loop_gives_the_reported_margins_to_instability(default_problem):
    """python-control's negative-feedback convention: feedback(open_ss, 1) is the closed loop,
    and control.margin(open) the loop_margins that tuning.json reports, within 1 %."""
    import warnings

    from ribbonopt.control.checks.classical_margins import loop_margins

    plants = build_plants(default_problem, SCENARIOS, LOOP, 1e-3, directions=single_loop(1, 1, 0, 0))
    for i, sc in enumerate(SCENARIOS):
        loops = control_loops_of(default_problem, sc)
        z_closed = np.sort_complex(loops.closed.poles())
        z_fb = np.sort_complex(control.feedback(loops.open_ss, 1).poles())
        assert np.max(np.abs(np.abs(z_closed) - np.abs(z_fb))) < 1e-9 and np.max(np.abs(z_fb)) < 1
        lm = loop_margins(plants.sampled[i], PARAMS)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # python-control notes the FRD's spline smoothing
            gm, pm, wcg, wcp = control.margin(loops.open)
        (gm_r, gm_hz), (pm_r, pm_hz) = lm.nearest_gain_margin(), lm.nearest_phase_margin()
        assert gm == pytest.approx(gm_r, rel=0.01) and pm == pytest.approx(pm_r, rel=0.01)
        assert wcg / (2 * np.pi) == pytest.approx(gm_hz, rel=0.01) and wcp / (2 * np.pi) == pytest.approx(pm_hz, rel=0.01)
        assert gm == pytest.approx(lm.to_json()["gain_margin"], rel=0.01) and pm > 0  # a stable loop: positive
        # the frequency response data are the state-space loop's (another route: the runtime's
        # matrices), at a handful of frequencies around mode 1 and across the band
        k = np.searchsorted(loops.open.omega, [2 * np.pi * f for f in (0.9, 1.3, 1.35, 2.5, 7.0, 30.0)])
        w = loops.open.omega[k]
        ss = np.array([complex(loops.open_ss(np.exp(1j * wk * 1e-3))) for wk in w])
        frd = np.array([complex(loops.open.eval(wk)) for wk in w])
        assert np.max(np.abs(frd - ss) / np.abs(ss)) < 1e-6


def control_loops_of(problem, scenario):
    from ribbonopt.interop.python_control import control_loops

    return control_loops(problem, Controller.single_loop(PARAMS, problem, source="test"), LOOP, scenario)


def test_the_mat_file_holds_the_same_matrices(default_problem, tmp_path):
    from scipy.io import loadmat

    from ribbonopt.interop.matlab import write_mat
    from ribbonopt.interop.python_control import loop_matrices

    m = loop_matrices(default_problem, Controller.single_loop(PARAMS, default_problem, source="test"), LOOP)
    f = write_mat(tmp_path / "loops.mat", m)
    back = loadmat(f, squeeze_me=True, struct_as_record=False)
    for key, sys in m.items():
        got = back[key]
        assert np.array_equal(np.atleast_2d(got.A), sys.A) and float(got.Ts) == sys.dt
    assert list(np.atleast_1d(back["controller"].InputName)) == ["acc_midspan"]


def test_the_api_is_listed_and_reads_and_writes_without_internal_imports(tmp_path, default_problem):
    """dir(ro) lists the lazily imported API; a tuning file is read and its loops written for MATLAB."""
    import json

    from scipy.io import loadmat

    import ribbonopt as ro
    from tuning_files import tuning_json

    assert set(ro.__all__) <= set(dir(ro)) and {"read_tuning", "write_mat", "control_loops"} <= set(dir(ro))
    t = tmp_path / "tuning.json"
    t.write_text(json.dumps(tuning_json(default_problem, PARAMS, loop_model=LOOP)))
    c = ro.read_tuning(t)
    c.check_problem(default_problem)
    assert c.choice(default_problem).params.gains_Ns_per_m == PARAMS.gains_Ns_per_m
    back = loadmat(ro.write_mat(tmp_path / "loops.mat", default_problem, c), squeeze_me=True, struct_as_record=False)
    assert float(back["controller"].Ts) == 1e-3 and list(np.atleast_1d(back["controller"].InputName)) == ["acc_midspan"]


def test_ro_simulate_and_identify_stay_functions_after_their_packages_are_imported():
    """The API functions named like the subpackages ribbonopt.identify and ribbonopt.simulate
    are the functions of ribbonopt.api whatever is imported afterwards, and the packages
    stay importable by name (docs/python-api.md, "Names")."""
    import importlib
    import sys

    import ribbonopt as ro
    import ribbonopt.api as api
    import ribbonopt.identify.stage  # noqa: F401
    import ribbonopt.simulate.case  # noqa: F401
    from ribbonopt.simulate import case

    assert ro.simulate is api.simulate and ro.identify is api.identify
    assert sys.modules["ribbonopt.simulate"].case is case
    assert importlib.import_module("ribbonopt.identify.stage").identify is not api.identify
    assert {"identify", "simulate", "tune", "export"} <= set(dir(ro)) and set(ro.__all__) <= set(dir(ro))
    with pytest.raises(AttributeError):
        ro.simulate(None)  # reaches ribbonopt.api.simulate, which needs a problem
