"""The stroke limiter of inertial actuators (issue 40; docs/modal-bridge.md, "The stroke
limiter"): a model-based observer of the proof mass and a brake blended in above a start
fraction of the stroke, in the C package, the twins and the modal simulation.

Below the start the controller is the one without limiter, bit for bit; the C package
equals the twin bit for bit on inputs that drive the limiter; the observer's travel is the
simulation's true travel within the first-order hold's error; the generic footbridge's
free decay, which drove the mass into its stops, no longer does and ends no worse than
uncontrolled (TC3, 40 s, slow).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ribbonopt.codegen.config import STATUS_BITS
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.controller import Controller
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.errors import ProblemError
from ribbonopt.problem.loader import load_problem
from ribbonopt.simulate.modal import simulate_modal

from test_modal_export import GENERIC, _messy

#: the stroke-aware design `ribbonopt tune` found for the generic footbridge while it held the full
#: stroke at the design response (docs/modal-bridge.md): kept because it drives the limiter harder
#: than today's design, which holds the limiter's start there
TUNED = ControllerParams((3064.568,), 0.28474, 0.2, 15.978, "velocity", 1.33, (-1.0,), 1e-3)
LIMITED = STATUS_BITS["STROKE_LIMITED"]


@pytest.fixture(scope="module")
def problem():
    return load_problem(GENERIC)


@pytest.fixture(scope="module")
def package(problem):
    return export_controller(problem, Controller.single_loop(TUNED, problem), None)


def _bursts(n: int, stuck: int, seed: int = 11) -> np.ndarray:
    """The messy 2 Hz response with stretches of 1.5 and 3 m/s² at 2 Hz (beyond the design
    response: the mass would leave its stroke) between quiet ones."""
    acc = _messy(n, stuck, seed)
    t = np.arange(n) * 1e-3
    amp = np.where((np.arange(n) // 1500) % 3 == 1, 1.5, np.where((np.arange(n) // 1500) % 3 == 2, 3.0, 0.0))
    acc[:, 0] += amp * np.sin(2 * np.pi * 2.0 * t)
    acc[2500:2500 + stuck + 20] = acc[2500]  # the stuck stretch inside a burst
    return acc


def test_below_the_start_the_controller_is_the_one_without_limiter_bit_for_bit(package):
    cfg = package.config
    assert cfg.stroke_limiter
    with_lim, without = ControllerTwin(cfg), ControllerTwin(dataclasses.replace(cfg, stroke_limiter=False))
    # offsets settled on a quiet sensor (a settling during a response leaves an offset whose
    # filtered drift is a steady coil force, and 40 N moves the 1 Hz suspension 34 mm), then
    # 0.3 m/s² at 2 Hz, faded in over 2 s, with hum and noise: below the start's 52.5 mm
    n = 6000
    rng = np.random.default_rng(3)
    t = np.arange(n) * 1e-3
    fade = np.clip((t - cfg.settle_samples * 1e-3) / 2.0, 0.0, 1.0)
    acc = (0.3 * fade * np.sin(2 * np.pi * 2.0 * t) + 0.02 * np.sin(2 * np.pi * 50 * t)
           + 0.01 * rng.standard_normal(n))[:, None]
    acc[:cfg.settle_samples] = 0.0
    peaks = []
    for k in range(n):
        a, b = with_lim.step(k, acc[k]), without.step(k, acc[k])
        assert a.command_N == b.command_N and a.current_A == b.current_A and a.status == b.status, k
        peaks.append(a.stroke_estimate_m[0])
    assert 1e-3 < max(peaks) < cfg.stroke_start_m  # the observer ran, below the start


def test_the_c_package_equals_the_twins_bit_for_bit_where_the_limiter_acts(package):
    from ribbonopt.codegen.build import HostController, compile_shared, find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    cfg = package.config
    n = 9000
    acc = _bursts(n, cfg.stuck_samples)
    tick = np.arange(n, dtype=np.uint32)
    tick[7000:] += 1
    for use_float, real, dtype in ((False, "double", np.float64), (True, "float", np.float32)):
        host = HostController(compile_shared(package.files, use_float=use_float), cfg.n_sensors, cfg.n_muscles)
        readings = acc.astype(dtype)
        cmd, cur, status = host.run_inertial(tick, readings.astype(np.float64), 1)
        twin = ControllerTwin(cfg, real=real)
        for k in range(n):
            o = twin.step(int(tick[k]), readings[k])
            assert o.command_N[0] == cmd[k, 0] and o.current_A[0] == cur[k, 0] and o.status == status[k], (real, k)
        assert np.sum((status & LIMITED) != 0) > 500, real  # the limiter acted, often
        seen = int(np.bitwise_or.reduce(status))
        for bit in ("ACC_INVALID", "ACC_STUCK", "MISSED_STEP", "FORCE_LIMITED"):
            assert seen & STATUS_BITS[bit], (real, bit)
        assert np.all(np.abs(cmd) <= 445.0)


def test_the_observer_s_travel_is_the_simulated_proof_mass_s(problem):
    """A 150 N resonant load at midspan, no noise, inside the stroke: the observer's travel
    (from the command and the sensor's acceleration) against the simulation's. Its one
    approximation is the deck's acceleration taken linear between samples, an error of
    (ωTs)²/8 of the deck's part of the travel: 2e-5 at 2 Hz, 1.6e-3 at mode 3's 18 Hz, whose
    share of the travel is far below 10 %; so 2e-4 of the peak travel bounds it."""
    f1 = 2.0 * 0.995
    run = simulate_modal(problem, TUNED, 6.0, force_N=lambda t: 150.0 * np.sin(2 * np.pi * f1 * t))
    r, rh = run.stroke_m[:, 0], run.stroke_observed_m[:, 0]
    assert 0.01 < np.max(np.abs(r)) < 0.075
    assert np.max(np.abs(rh - r)) <= 2e-4 * np.max(np.abs(r))


def test_the_free_decay_no_longer_reaches_the_stops(problem):
    """The generic footbridge's free decay (HiVoSS's 1.58 m/s² start): without the limiter
    the mass hits its stops (82.7 mm in the study) and the deck's peak rises above its
    start; with it the mass stays inside and the peak is the start's."""
    from ribbonopt.simulate.loads import load_cases
    from ribbonopt.simulate.modal_case import ModalSimulator

    (case,) = load_cases(problem, ("free",))
    eta0 = ModalSimulator(problem, None).initial_modes(case)
    off = dataclasses.replace(problem, inertial=dataclasses.replace(problem.inertial, stroke_limiter=False))
    bare = simulate_modal(off, TUNED, 2.0, eta0_m=eta0)
    lim = simulate_modal(problem, TUNED, 2.0, eta0_m=eta0)
    start = abs(lim.midspan_acceleration_m_per_s2[0])
    assert bare.peak_stroke_m > 0.075 and bare.stroke_saturated_s > 0
    assert np.max(np.abs(bare.midspan_acceleration_m_per_s2)) > 1.5 * start
    assert lim.peak_stroke_m < 0.075 and lim.stroke_saturated_s == 0.0 and lim.stroke_limited_s > 0
    assert np.max(np.abs(lim.midspan_acceleration_m_per_s2)) <= start * (1 + 1e-9)


@pytest.mark.slow
def test_tc3_stays_off_the_stops_and_is_calmer_than_uncontrolled(problem):
    from ribbonopt.simulate.loads import load_cases
    from ribbonopt.simulate.modal_case import ModalSimulator

    (case,) = load_cases(problem, ("crowd",), traffic_class="TC3")
    sim = ModalSimulator(problem, Controller.single_loop(TUNED, problem),
                         noise_rms_m_per_s2=problem.simulation.sensor_noise_m_per_s2)
    unc, con = (r.metrics for r in sim.simulate(case).runs)
    assert con["peak_stroke_m"] < 0.075 and con["stroke_saturated_s"] == 0.0
    assert con["peak_acceleration_m_per_s2"] < unc["peak_acceleration_m_per_s2"]


@pytest.mark.parametrize("key, value, words", [
    ("stroke_limiter_start_fraction", 0.96, "must be above stroke_limiter_start_fraction"),
    ("stroke_limiter_end_fraction", 1.2, "above the allowed maximum 1"),
    ("stroke_limiter_start_fraction", 0.0, "must be > 0"),
    ("stroke_limiter_brake_fraction", 1.5, "above the allowed maximum 1"),
    ("stroke_limiter", '"yes"', "expected true or false"),
])
def test_the_limiter_s_keys_are_checked_with_file_and_key(tmp_path, key, value, words):
    text = GENERIC.read_text().replace('kind = "inertial"', f'kind = "inertial"\n{key} = {value}', 1)
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ProblemError) as e:
        load_problem(path)
    msg = str(e.value)
    assert words in msg and "p.toml" in msg and "actuator.stroke_limiter" in msg


def test_the_limiter_can_be_switched_off_and_the_package_is_then_as_before(tmp_path):
    text = GENERIC.read_text().replace('kind = "inertial"', 'kind = "inertial"\nstroke_limiter = false', 1)
    path = tmp_path / "p.toml"
    path.write_text(text)
    pr = load_problem(path)
    exp = export_controller(pr, Controller.single_loop(TUNED, pr), None)
    assert not exp.config.stroke_limiter and "RO_STROKE_LIMITER 0" in exp.files["ribbonopt_ctrl.h"]
    assert (exp.manifest["state_bytes_double"], exp.manifest["state_bytes_float"]) == (3672, 1848)
    assert not any(k.startswith("stroke_") for k in exp.manifest["runtime"])


def test_the_observer_follows_the_amplifier_s_latency(problem):
    """With a 3 ms latency the amplifier acts on the command of three samples before: the
    observer, holding that many commands, still follows the simulated travel within the
    first-order hold's 2e-4; replayed on the same commands and readings as if the command
    acted at once it is off by far more (the test can fail)."""
    from ribbonopt.codegen.stroke_limiter import StrokeLimiter, stroke_limiter_constants

    late = dataclasses.replace(problem, inertial=dataclasses.replace(problem.inertial, latency_s=0.003))
    run = simulate_modal(late, TUNED, 4.0, force_N=lambda t: 150.0 * np.sin(2 * np.pi * 1.99 * t))
    r = run.stroke_m[:, 0]
    assert 0.01 < np.max(np.abs(r)) < 0.075 * 0.7  # inside the stroke, the limiter idle: command = linear law
    consts = stroke_limiter_constants(late, 1e-3)
    assert consts.lag_samples == 3
    assert np.max(np.abs(run.stroke_observed_m[:, 0] - r)) <= 2e-4 * np.max(np.abs(r))
    at_once = StrokeLimiter(dataclasses.replace(consts, lag_samples=0))
    est = np.zeros_like(r)
    for k in range(r.size):
        at_once.advance(0, run.sensors[k], (0.0,), True)
        est[k] = at_once.x[0][1]
        at_once.applied(0, float(run.command_N[k, 0]))
        at_once.end_sample()
    assert np.max(np.abs(est - r)) > 5e-3 * np.max(np.abs(r))


def test_a_modal_run_s_metrics_are_what_the_simulation_schema_says(problem):
    """The inertial keys of simulation.json, the limiter's time among them, are in the
    schema's closed run object (the artefact tests write a plate chain's)."""
    import jsonschema

    from ribbonopt.simulate.artefact import RUN_SCHEMA
    from ribbonopt.simulate.loads import load_cases
    from ribbonopt.simulate.modal_case import ModalSimulator

    (case,) = load_cases(problem, ("free",), duration_s=0.6)
    res = ModalSimulator(problem, Controller.single_loop(TUNED, problem)).simulate(case)
    for run in res.runs:
        assert "stroke_limited_s" in run.metrics
        jsonschema.validate(run.metrics, RUN_SCHEMA)
