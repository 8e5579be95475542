from __future__ import annotations

import os
from pathlib import Path

# Every matrix in this suite is small: one BLAS thread each, for the tests that call the
# solvers directly (the stages limit themselves, ribbonopt/threads.py) and for the
# processes they start (CLI runs, sweep pools, Dask workers). With a thread per core, two
# test processes, or one beside another job, spend their time waiting for each other's
# BLAS threads (issue 35: minutes in eigvals under a shared machine).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402  (after the thread counts, which BLAS reads when it loads)
import pytest  # noqa: E402

from ribbonopt.problem.schema import ActuatorSpec, BridgeSpec, HandrailSpec, SensorSpec

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
DEFAULT_PROBLEM = PROBLEMS / "tub_setup_a.toml"


def uniform_bridge(n: int, *, length=13.04, mass=4336.0, thickness=0.10, prestress=3e5, k=7.356e6,
                   geometry="small_angle") -> BridgeSpec:
    L = length / n
    m = mass / n
    return BridgeSpec(
        plate_lengths_m=(L,) * n,
        plate_masses_kg=(m,) * n,
        plate_inertias_kgm2=(m * (L**2 + thickness**2) / 12,) * n,
        thickness_m=thickness,
        prestress_N=prestress,
        bearing_stiffness_N_per_m=k,
        geometry=geometry,
    )


def midspan_actuator(n: int, length=13.04, transmission="handrail") -> ActuatorSpec:
    # between the two posts either side of midspan (posts at plate centres)
    return ActuatorSpec("mid", length / 2 + (0.0 if n % 2 == 0 else 0.25 * length / n), transmission)


def pytest_configure(config):
    # numpy may be loaded before this file (by a plugin): limit the loaded BLAS too, for
    # the whole session; tests/test_threads.py raises it locally where it needs to
    from threadpoolctl import threadpool_limits

    config._ribbonopt_blas_limit = threadpool_limits(limits=1, user_api="blas")


@pytest.fixture(scope="session")
def default_problem():
    from ribbonopt.problem.loader import load_problem

    return load_problem(DEFAULT_PROBLEM)


@pytest.fixture(scope="session")
def default_model(default_problem):
    from ribbonopt.model.analysis import analyse_model

    return analyse_model(default_problem)


@pytest.fixture
def rng():
    return np.random.default_rng(20110524)


__all__ = ["uniform_bridge", "midspan_actuator", "HandrailSpec", "SensorSpec", "DEFAULT_PROBLEM", "PROBLEMS", "ROOT"]
