from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from ribbonopt.problem.schema import ActuatorSpec, BridgeSpec, HandrailSpec, SensorSpec

#: The tuner's forked children (ribbonopt/threads.py) buy a user the second core; the test
#: run has a worker per core and one more, so there they buy nothing and cost the forks:
#: test_tuning_stage.py and test_tune_progress.py took 30.0 CPU s with them against 22.4
#: without, and 23.2 s wall against 21.5 (idle, 2 cores, one process). The work stays in the
#: process here (CLI subprocesses inherit it), and test_threads.py and
#: test_tuning_in_children.py fork on purpose, holding the two routes to the same bits.
os.environ.setdefault("RIBBONOPT_FORK", "0")

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
DEFAULT_PROBLEM = PROBLEMS / "tub_setup_a.toml"
#: The keys a shipped problem's [tuning] may hold for undeclared_text to drop it whole.
DECLARED_UNCERTAINTY_KEYS = {"extra_loop_delay_ms", "actuator_gain_range", "prestress_range_N",
                             "bearing_stiffness_range_N_per_m", "mass_scale_range", "force_loop_time_scale",
                             "sample_jitter_ms"}


def undeclared_text(path=DEFAULT_PROBLEM) -> str:
    """A shipped problem's text without its declared uncertainty (the keys of
    :data:`DECLARED_UNCERTAINTY_KEYS` in ``[tuning]``, with their comment lines), and
    without the ``[tuning]`` table when nothing else is left in it: the model as fitted,
    for tests that write a ``[tuning]`` of their own (TOML allows one table of a name)."""
    import re

    text = Path(path).read_text(encoding="utf-8")
    if "\n[tuning]\n" not in text:
        return text
    head, tail = text.split("\n[tuning]\n", 1)
    nxt = re.search(r"^\[", tail, re.M)
    body, rest = (tail, "") if nxt is None else (tail[:nxt.start()], tail[nxt.start():])
    kept, skipping = [], False
    for line in body.splitlines(keepends=True):
        key = re.match(r"^(\w+)\s*=", line)
        if key:
            skipping = key.group(1) in DECLARED_UNCERTAINTY_KEYS
        elif not re.match(r"^\s+#", line):
            skipping = False  # a comment of its own or a blank line: not a key's continuation
        if not skipping and not line.startswith(("# Declared uncertainty", "# floor over all of it")):
            kept.append(line)
    body = "".join(kept)
    table = "\n[tuning]\n" + body if re.search(r"^\w+\s*=", body, re.M) else "\n"
    return head + table + rest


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


@pytest.fixture(scope="session", autouse=True)
def _one_blas_thread():
    """One BLAS thread for the whole session, as every stage runs (ribbonopt/threads.py).

    Tests that call the solvers directly ran with a thread per core; with two test
    processes, or one beside another job, they spent minutes waiting for each other's
    threads (issue 35: eigvals under ``dde_roots``). Set after collection, so that every
    BLAS the test modules load is seen (numpy and scipy each carry their own), and through
    threadpoolctl, as the stages set it, not by OPENBLAS_NUM_THREADS before loading: a
    BLAS started on one thread rounds differently, and the joint tuner on set-up B then
    ends at another design (``test_a_sweep_tunes_several_target_modes...`` failed). The
    processes the tests start run stages, which limit themselves. tests/test_threads.py
    raises the limit locally where it needs to.
    """
    import scipy.linalg  # noqa: F401  (its own BLAS, loaded before the limit is set)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


#: The default set's costliest files, most CPU seconds first (RIBBONOPT_TEST_CPU, summed per
#: file, docs/testing.md): run on several processes (``-n auto --dist loadfile``) they start
#: first, so that the run does not end with one of them alone on one core while the other
#: cores idle. xdist would order files by their number of tests (test_fuzz.py's 508 cases
#: of 0.05 s first, a tuning of 40 s among the last). A file not listed runs after them,
#: in collection order; refresh the list when the durations table is re-measured.
HEAVY_FILES_FIRST = (
    "test_multimode_tuning.py", "test_tuning_stage.py", "test_identify.py", "test_fuzz.py", "test_simulate.py",
    "test_identify_figures.py", "test_plant_uncertainty.py", "test_identify_modes.py", "test_identify_pairing.py",
    "test_study.py", "test_multimode_export.py", "test_docs.py", "test_evaluate_paths.py", "test_actuator_fit.py",
    "test_fuzz_families.py", "test_tuning_loop.py", "test_codegen.py", "test_no_pyplot.py", "test_artefact_schemas.py",
)


def pytest_xdist_auto_num_workers(config):
    """``-n auto``: one worker more than the machine has cores. The kernel shares the CPU
    between runnable processes, so beside one other CPU-bound job n workers get n/(n+1) of
    the cores: 2/3 with two workers on two cores (the suite takes at least 1.5× its idle
    time), 3/4 with three. Alone, the third worker fills the time another spends waiting
    on a compiler or a CLI subprocess. Measured in docs/testing.md (tests/measure_suite.sh);
    RIBBONOPT_TEST_WORKERS overrides it."""
    if os.environ.get("RIBBONOPT_TEST_WORKERS"):
        return int(os.environ["RIBBONOPT_TEST_WORKERS"])
    return len(os.sched_getaffinity(0)) + 1


def pytest_configure(config):
    # the file order of pytest_collection_modifyitems is the order files are handed out
    if getattr(config.option, "dist", "no") == "loadfile" and hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(config, items):
    if getattr(config.option, "dist", "no") != "loadfile" and not os.environ.get("PYTEST_XDIST_WORKER"):
        return  # one process: the order of the files changes nothing
    rank = {name: i for i, name in enumerate(HEAVY_FILES_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: tests keep their order in a file


@pytest.fixture(scope="session")
def default_problem():
    from ribbonopt.problem.loader import load_problem

    return load_problem(DEFAULT_PROBLEM)


@pytest.fixture(scope="session")
def fitted_problem(tmp_path_factory):
    """The default problem as fitted: its declared uncertainty left out (:func:`undeclared_text`),
    for the tests of the tuner's mechanics and of the figures docs quote for the model alone."""
    from ribbonopt.problem.loader import load_problem

    f = tmp_path_factory.mktemp("fitted") / DEFAULT_PROBLEM.name
    f.write_text(undeclared_text(DEFAULT_PROBLEM).replace("#:schema ../docs/", f"#:schema {ROOT}/docs/"),
                 encoding="utf-8")
    return load_problem(f)


@pytest.fixture(scope="session")
def default_model(default_problem):
    from ribbonopt.model.analysis import analyse_model

    return analyse_model(default_problem)


_FORCE_LOOPS: dict = {}


def force_loop(problem):
    """``equivalent_loop(problem).equivalent``, the force loop the tuner uses, once per
    muscle set-up and test process: it is fitted to the muscle's simulated step response
    (2 CPU s), and eight test files asked for the same one again and again. It depends on
    the muscle section and the operating force only (``actuator/force_control.py``); the
    problem's hash is in the key too, so that problems whose files differ never share one."""
    from ribbonopt.actuator.force_control import equivalent_loop, operating_force_N
    from ribbonopt.problem.hashing import problem_hash

    key = (problem.muscle, operating_force_N(problem), problem_hash(problem))
    if key not in _FORCE_LOOPS:
        _FORCE_LOOPS[key] = equivalent_loop(problem).equivalent
    return _FORCE_LOOPS[key]


@pytest.fixture
def rng():
    return np.random.default_rng(20110524)


__all__ = ["uniform_bridge", "midspan_actuator", "force_loop", "HandrailSpec", "SensorSpec", "DEFAULT_PROBLEM", "PROBLEMS", "ROOT",
           "undeclared_text", "DECLARED_UNCERTAINTY_KEYS"]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """With RIBBONOPT_TEST_CPU=FILE, append each test's CPU seconds (setup, call and
    teardown; this process and the children it waited for) to FILE: on a shared machine
    the wall-clock durations measure the neighbours as much as the test (docs/testing.md)."""
    out = os.environ.get("RIBBONOPT_TEST_CPU")
    if not out:
        yield
        return
    import resource

    def cpu():
        own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime

    t0 = cpu()
    yield
    with open(out, "a", encoding="utf-8") as f:
        f.write(f"{cpu() - t0:.2f}\t{item.nodeid}\n")
