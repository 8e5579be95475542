"""`ribbonopt simulate` on a modal bridge with an inertial actuator (issue 40; docs/modal-bridge.md).

The design codes' loads on the retained modes, the proof mass's stroke and force limits
acting, each case's actuator check in the verdict. Physics by independent paths: the
exact zero-order-hold step against RK4 (fourth-order convergence), the crowd's
generalised forces against the steady-state comfort module's, the walker's moving mass
against the loaded bridge's frequency.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.loader import load_problem
from ribbonopt.problem.schema import PedestrianScenario

ROOT = Path(__file__).resolve().parents[1]
GENERIC = ROOT / "problems" / "generic_steel_footbridge.toml"

#: the tuner's design for the generic footbridge (tests/test_modal_bridge.py holds it too)
DESIGN = dict(gain_Ns_per_m=3450.0, delay_s=0.2979, variant="velocity", highpass_hz=0.2, lowpass_hz=30.0, sign=-1)


def _params() -> ControllerParams:
    d = DESIGN
    return ControllerParams((d["gain_Ns_per_m"],), d["delay_s"], d["highpass_hz"], d["lowpass_hz"], d["variant"],
                            2.0, (float(d["sign"]),), 1e-3)


def with_controller(tmp_path: Path, limiter: bool = True) -> Path:
    """The generic footbridge with the design as its ``[controller]`` (no tuning run)."""
    text = GENERIC.read_text().replace("#:schema ../docs", f"#:schema {ROOT}/docs")
    if not limiter:
        text = text.replace('kind = "inertial"', 'kind = "inertial"\nstroke_limiter = false', 1)
    body = "\n".join(f"{k} = {json.dumps(v)}" for k, v in DESIGN.items())
    path = tmp_path / "generic_steel_footbridge.toml"
    path.write_text(text + f"\n[controller]\n{body}\n")
    return path


def test_the_exact_step_and_rk4_are_one_solution():
    """Inside the stroke the step is the exact ZOH transition; RK4 (the end stops' path)
    converges to it at fourth order as its substeps shrink."""
    from ribbonopt.simulate.modal import simulate_modal

    pr = load_problem(GENERIC)
    kw = dict(eta0_m=[2e-3, 1e-3, 0.0])
    exact = simulate_modal(pr, _params(), 1.5, **kw)
    errs = [np.abs(simulate_modal(pr, _params(), 1.5, force_N=lambda t: 0.0, substeps=s, **kw).modal_m
                   - exact.modal_m).max() / np.abs(exact.modal_m).max() for s in (2, 4)]
    assert errs[1] < 1e-6
    assert errs[0] / errs[1] > 2 ** 4 / 2  # fourth order (halving the step: ÷16), within a factor 2


def test_the_crowd_s_forces_are_the_comfort_module_s():
    """HiVoSS's crowd on the modes: the time simulation's load (simulate/modal_loads.py)
    and the steady-state comfort answer's (simulate/modal_comfort.py) give one load per m²."""
    from ribbonopt.simulate.loads import load_cases
    from ribbonopt.simulate.modal_comfort import crowd_load_vector, hivoss_comfort
    from ribbonopt.simulate.modal_loads import modal_load

    pr = load_problem(GENERIC)
    (case,) = load_cases(pr, ("crowd",), duration_s=2.0, traffic_class="TC1")
    ld = modal_load(case, pr, 1e-3)
    row = hivoss_comfort(pr, None, ("TC1",))[0]
    assert ld.pacing_hz == pytest.approx(row["load_frequency_hz"], rel=1e-12)
    np.testing.assert_allclose(ld.force_N[0], row["load_amplitude_N_per_m2"] * crowd_load_vector(pr), rtol=1e-12)
    assert sum(ld.standing.masses_kg) == pytest.approx(75.0 * row["persons"])


def test_a_walker_s_mass_moves_with_them():
    """A walker on the spot at midspan lowers mode 1 as the same mass standing there does;
    walking along, the mass is off the deck before and after (NaN), on it in between."""
    from ribbonopt.simulate.loads import LoadCase
    from ribbonopt.simulate.modal_loads import modal_load

    pr = load_problem(GENERIC)
    walk = modal_load(LoadCase("walk", 30.0), pr, 1e-3)
    mass, x = walk.moving
    on = np.isfinite(x)
    assert mass == pytest.approx(75.0) and on[0] and not on[-1]
    assert np.all(np.diff(x[on]) > 0) and x[on][-1] <= 30.0
    assert walk.description["time_on_deck_s"] == pytest.approx(on.sum() * 1e-3)
    spot = modal_load(LoadCase("walk", 2.0, speed_m_per_s=0.0), pr, 1e-3)
    assert spot.moving is None and spot.standing.positions_m == (15.0,)
    def f(sc):
        return analyse_model(pr, sc).modes.frequencies_hz[0]

    # mode 1 alone with 75 kg at its unit peak: sqrt(M1 / (M1 + m)); mode 3's coupling is second order
    assert f(spot.standing) / f(PedestrianScenario("empty")) == pytest.approx(np.sqrt(15000 / 15075), rel=1e-4)


def test_simulate_reports_a_case_beyond_the_stroke_with_its_peak_and_time(tmp_path, capsys):
    """The CLI on the modal bridge: a free decay of 20 mm drives the proof mass into its end
    stops; the run says so (peak stroke, time on the stops), the verdict fails it (exit 1)
    naming the stroke (without the stroke limiter; with it the same decay stays inside).
    2 mm stays inside and passes."""
    from ribbonopt.cli.main import main

    path = with_controller(tmp_path, limiter=False)
    res = tmp_path / "res"
    rc = main(["simulate", str(path), "--load", "free", "--amplitude", "0.02", "--duration", "4", "--no-figures",
               "--results", str(res), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 1
    js = json.loads((res / "generic_steel_footbridge" / "simulation" / "free" / "simulation.json").read_text())
    c = js["runs"]["controlled"]
    assert c["actuator_kind"] == "inertial" and c["stroke_limit_m"] == 0.075
    assert c["peak_stroke_m"] > 0.075 and 0.0 < c["stroke_saturated_s"] < 4.0
    assert c["peak_coil_force_N"] <= c["force_limit_N"] * (1 + 1e-9)  # the clip acts before the coil
    why = out["verdict"]["failures"]["free"]
    assert any("stroke" in w and "end stops" in w for w in why)
    assert out["verdict"]["cases"][0]["actuator"]["within_stroke"] is False

    limited = tmp_path / "limited"
    limited.mkdir()
    rc = main(["simulate", str(with_controller(limited)), "--load", "free", "--amplitude", "0.02", "--duration",
               "4", "--no-figures", "--results", str(limited / "res"), "--json"])
    out = json.loads(capsys.readouterr().out)
    c = out["runs"]["controlled"]
    assert c["peak_stroke_m"] < 0.075 and c["stroke_saturated_s"] == 0.0 and c["stroke_limited_s"] > 0.0
    assert out["verdict"]["cases"][0]["actuator"]["within_stroke"] is True

    rc = main(["simulate", str(path), "--load", "free", "--amplitude", "0.002", "--duration", "4", "--no-figures",
               "--results", str(tmp_path / "small"), "--json"])
    out = json.loads(capsys.readouterr().out)
    c = out["runs"]["controlled"]
    assert rc == 0 and c["peak_stroke_m"] < 0.075 and c["stroke_saturated_s"] == 0.0
    # the loop damps: the controlled decay's last second below the uncontrolled one's
    d = np.load(tmp_path / "small" / "generic_steel_footbridge" / "simulation" / "free" / "timeseries.npz")
    last = slice(-1000, None)
    assert np.abs(d["controlled_midspan"][last]).max() < 0.7 * np.abs(d["uncontrolled_midspan"][last]).max()


@pytest.mark.slow
def test_simulate_all_writes_the_code_s_cases_with_figures(tmp_path, capsys):
    """`--load all` under HiVoSS: free, walk and crowd, each with the figures and the
    actuator's own check; the summary's schema holds the inertial keys."""
    from ribbonopt.cli.main import main
    from ribbonopt.simulate.artefact import read_simulation_summary

    path = with_controller(tmp_path)
    rc = main(["simulate", str(path), "--load", "all", "--duration", "2", "--results", str(tmp_path / "r"),
               "--no-noise", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == (0 if out["verdict"]["passes"] else 1)
    folder = tmp_path / "r" / "generic_steel_footbridge"
    summary = read_simulation_summary(folder)
    assert set(summary.cases) == {"free", "walk_hivoss", "crowd_TC3"}
    for case in summary.cases:
        assert (folder / "simulation" / case / "actuator.png").stat().st_size > 0
        assert summary.cases[case]["runs"]["controlled"]["actuator_kind"] == "inertial"


def test_the_api_and_the_sweep_take_the_modal_simulator():
    """`ro.simulate` (and `sweep --stage simulate`, through the same factory) on a modal
    bridge: the proof mass's metrics, and the run equals simulate_modal's own."""
    import ribbonopt.api as ro
    from ribbonopt.control.controller import Controller
    from ribbonopt.simulate.modal import simulate_modal
    from ribbonopt.simulate.simulators import simulator_for
    from ribbonopt.simulate.modal_case import ModalSimulator

    pr = load_problem(GENERIC)
    res = ro.simulate(pr, Controller.single_loop(_params(), pr), "free", duration_s=1.5, noise_rms_m_per_s2=0.0,
                      initial_amplitude_m=0.002)
    c = res.run("controlled").metrics
    assert c["actuator_kind"] == "inertial" and 0 < c["peak_stroke_m"] < 0.075
    direct = simulate_modal(pr, _params(), 1.5, eta0_m=[0.002, 0.0, 0.0])
    assert c["peak_stroke_m"] == pytest.approx(direct.peak_stroke_m, rel=1e-12)
    assert isinstance(simulator_for(pr, None), ModalSimulator)
