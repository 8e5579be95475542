"""The controller as it will be written, closed around the plant (codegen/runtime_loop.py),
against the tuner's own evaluation: two independent paths to the same closed-loop poles.

The tuner follows each pole by Newton continuation on the residue form of the loop built
from the controller's parameters; the runtime loop takes the filter coefficients, delay
taps and gain matrix of ``runtime_config`` (what ribbonopt_ctrl.c and the twin run), builds
the state space with every sensor and pair, and takes eigenvalues. They agree to rounding,
so a defect between the parameters and the runtime numbers shows here.
"""

from __future__ import annotations

import numpy as np
import pytest

from ribbonopt.actuator.pneumatics import LoopModel
from ribbonopt.codegen.config import runtime_config
from ribbonopt.control.controller import Controller
from ribbonopt.codegen.runtime_loop import runtime_controller_ss, runtime_loop_poles
from ribbonopt.control.plant.bank import build_plants
from ribbonopt.control.loop.directions import single_loop
from ribbonopt.control.loop.evaluate import evaluate
from ribbonopt.control.plant.sampled import continuous_plant, sample_plant
from ribbonopt.control.loop.structure import ControllerParams
from ribbonopt.model.analysis import analyse_model
from ribbonopt.problem.schema import PedestrianScenario

LOOP = LoopModel(0.008, 0.008, 2.4e-5, 0.0023)  # a fractional-sample force-loop delay on purpose
SCENARIOS = [PedestrianScenario("empty"), PedestrianScenario("group", (80.0,) * 5, (5.0, 5.8, 6.5, 7.2, 8.0))]
DESIGNS = {
    "acceleration": ControllerParams((6800.0,), 0.1573, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3),
    "velocity": ControllerParams((6000.0,), 0.1204, 0.2, 8.0, "velocity", 1.33, (-1.0,), 1e-3),
    # unstable: mode 1 damped, a higher mode driven unstable on the loaded deck
    "velocity, too much": ControllerParams((6000.0,), 0.1104, 0.2, 4.0, "velocity", 1.33, (-1.0,), 1e-3),
}


def _both(problem, params):
    tuner = evaluate(build_plants(problem, SCENARIOS, LOOP, 1e-3, directions=single_loop(1, 1, 0, 0)).bank,
                     params).zeta
    cfg = runtime_config(problem, Controller.single_loop(params, problem, source="test"))
    runtime = [runtime_loop_poles(sample_plant(continuous_plant(analyse_model(problem, sc), LOOP), 1e-3), cfg)
               for sc in SCENARIOS]
    return tuner, runtime


@pytest.mark.parametrize("variant", sorted(DESIGNS))
def test_runtime_numbers_give_the_tuners_damping(default_problem, variant):
    tuner, runtime = _both(default_problem, DESIGNS[variant])
    for z, r in zip(tuner, runtime):
        assert z[0] > 0.02  # a real design, not the open loop (0.22 %)
        # both are the same discrete loop; only rounding in two eigen-solvers differs
        assert r.zeta1 == pytest.approx(z[0], rel=1e-6)
        assert r.mode1_mac > 0.9
        # stability by all eigenvalues agrees with every tracked structural mode's damping
        assert (r.spectral_radius < 1) == (z.min() > 0)
    assert all(r.spectral_radius < 1 for r in runtime) == ("too much" not in variant)


def test_a_one_sample_shift_of_the_delay_taps_is_seen(default_problem, monkeypatch):
    """The planted defect of issue 17: taps one sample late in the runtime numbers."""
    import ribbonopt.codegen.config as config

    taps = config.lagrange_taps
    monkeypatch.setattr(config, "lagrange_taps", lambda d, *a: (taps(d, *a)[0] + 1, taps(d, *a)[1]))
    tuner, runtime = _both(default_problem, DESIGNS["acceleration"])
    # one more millisecond of loop delay moves ζ₁ by a few tenths of a per cent, relative
    assert all(abs(r.zeta1 - z[0]) > 1e-3 * z[0] for z, r in zip(tuner, runtime))


def test_the_rank_reduction_is_exact():
    """−K F(y) with K = U Σ Vᵀ is built on rank(K) channels; the full per-sensor form has
    the same transfer function."""
    from ribbonopt.codegen.config import RuntimeConfig

    rng = np.random.default_rng(3)

    fields = {f: 0 for f in RuntimeConfig.__dataclass_fields__}
    b, w = rng.standard_normal(3), rng.standard_normal(3)
    cfg = RuntimeConfig(**{**fields, "sample_time_s": 1e-3, "n_sensors": 3, "n_pairs": 3, "filter_sos": (),
                           "filter_b": (0.1, 0.0, -0.1, 0.0), "filter_a": (1.0, -1.9, 0.905, 0.0), "delay_n0": 4,
                           "delay_weights": (0.1, 0.7, 0.3, -0.1), "gain_Ns_per_m": tuple(map(tuple, np.outer(b, w)))})
    A, B, C, D = runtime_controller_ss(cfg)
    assert A.shape[0] == 3 + 4 + 3  # one channel: filter and a 7-sample line
    # impulse response of every input–output pair against the direct recursion of the twin
    n = 30
    for s in range(3):
        x = np.zeros(A.shape[0])
        h_ss = []
        for k in range(n):
            u = np.zeros(3)
            u[s] = 1.0 if k == 0 else 0.0
            h_ss.append(C @ x + D @ u)
            x = A @ x + B @ u
        y, z = [], [0.0, 0.0, 0.0]
        fb, fa = cfg.filter_b, cfg.filter_a
        for k in range(n):
            xin = 1.0 if k == 0 else 0.0
            out = fb[0] * xin + z[0]
            z = [fb[1] * xin - fa[1] * out + z[1], fb[2] * xin - fa[2] * out + z[2], fb[3] * xin - fa[3] * out]
            y.append(out)
        y = np.array(y)
        vd = np.array([sum(wj * (y[k - 4 - j] if k - 4 - j >= 0 else 0.0) for j, wj in enumerate(cfg.delay_weights))
                       for k in range(n)])
        want = -np.outer(vd, np.outer(b, w)[:, s])
        assert np.allclose(np.array(h_ss), want, atol=1e-12)
