"""The generated C controller against its Python twin, the embedded rules, the safety
behaviour, and the export command's refusals."""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from tuning_files import tuning_json

from ribbonopt.codegen.build import STRICT_FLAGS, HostController, compile_shared, compiler
from ribbonopt.codegen.config import STATUS_BITS
from ribbonopt.control.controller import Controller
from ribbonopt.problem.hashing import problem_hash
from ribbonopt.codegen.export import export_controller
from ribbonopt.codegen.muscle_terms import muscle_terms_function
from ribbonopt.codegen.package import write_package
from ribbonopt.codegen.sx_emit import python_function
from ribbonopt.codegen.twin import ControllerTwin
from ribbonopt.control.loop.structure import ControllerParams

PARAMS = ControllerParams((6800.0,), 0.157, 0.2, 1.0, "acceleration", 1.33, (-1.0,), 1e-3)
B = STATUS_BITS


@pytest.fixture(scope="module")
def package(default_problem):
    return export_controller(default_problem, Controller.single_loop(PARAMS, default_problem, source="test"), None)


@pytest.fixture(scope="module")
def lib(package):
    return compile_shared(package.files)


def realistic_inputs(n: int, seed: int):
    """A decaying mode-1 acceleration with noise, and muscle readings around the pre-tension."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    env = np.exp(-0.05 * (t % 20.0))
    acc = (0.8 * env * np.sin(2 * np.pi * 1.33 * t) + 0.02 * rng.standard_normal(n))[:, None]
    F = 300 + 60 * env[:, None] * np.sin(2 * np.pi * 1.33 * t + 0.3)[:, None] + rng.standard_normal((n, 2))
    P = 2.4e5 + 3e4 * env[:, None] * np.sin(2 * np.pi * 1.33 * t)[:, None] + 200 * rng.standard_normal((n, 2))
    K = 10 + 0.4 * env[:, None] * np.sin(2 * np.pi * 1.33 * t - 0.2)[:, None] + 1e-3 * rng.standard_normal((n, 2))
    return np.arange(n, dtype=np.uint32), acc, F, P, K


def random_inputs(n: int, seed: int):
    """Uniform random readings over (and a little beyond) the plausible ranges, with tick jumps."""
    rng = np.random.default_rng(seed)
    tick = np.cumsum(np.where(rng.random(n) < 1e-3, 3, 1)).astype(np.uint32)
    acc = rng.uniform(-35, 35, (n, 1))
    F = rng.uniform(-60, 1500, (n, 2))
    P = rng.uniform(0.4e5, 9e5, (n, 2))
    K = rng.uniform(-6, 41, (n, 2))
    return tick, acc, F, P, K


def run_twin(twin, tick, acc, F, P, K):
    out = [twin.step(int(tick[k]), acc[k], F[k], P[k], K[k]) for k in range(len(tick))]
    return (np.array([o.spool for o in out]), np.array([o.force_ref_N for o in out]),
            np.array([o.status for o in out], np.uint32))


def test_muscle_terms_agree_with_the_actuator_model(default_problem):
    ms = default_problem.muscle
    f = muscle_terms_function(ms)
    g = python_function(f, "terms")
    fm, m = ms.force_map, ms.muscle
    from ribbonopt.actuator.pneumatics import max_mass_flow_kg_s, volume_m3

    for p_abs, k in [(1.5e5, 2.0), (2.4e5, 10.0), (6.9e5, 18.0), (1.01325e5, 25.0)]:
        t = g(p_abs, k)
        np.testing.assert_allclose(t, np.array([float(v) for v in f(p_abs, k)]), rtol=1e-15, atol=0)
        pb = (p_abs - m.atmosphere_Pa) * 1e-5
        ref = [float(fm.force(pb, k)), float(fm.force(m.max_pressure_bar, k)), float(fm.dF_dp(k)) * 1e-5,
               float(fm.dF_dkappa(pb, k)), volume_m3(m, k), None,
               float(max_mass_flow_kg_s(m, p_abs, True)), float(max_mass_flow_kg_s(m, p_abs, False))]
        for got, want in zip(t, ref):
            if want is not None:
                assert got == pytest.approx(want, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("use_float", [False, True])
def test_generated_code_compiles_strictly(package, tmp_path, use_float):
    write_package(package.files, tmp_path)
    flags = [*STRICT_FLAGS, "-Wconversion", "-c"] + (["-DRIBBONOPT_USE_FLOAT"] if use_float else [])
    for src in ("ribbonopt_ctrl.c", "example_main.c", "ribbonopt_host.c"):
        r = subprocess.run([*compiler(), *flags, str(tmp_path / src), "-o", str(tmp_path / (src + ".o"))],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    r = subprocess.run(["make", "-C", str(tmp_path), "all", "float"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_embedded_rules_hold_in_the_source(package):
    c = package.files["ribbonopt_ctrl.c"]
    code = re.sub(r"/\*.*?\*/", "", c, flags=re.S)
    for banned in ("malloc", "calloc", "realloc", "free(", "printf", "static ro_", "#include <stdio.h>", "#include <stdlib.h>"):
        assert banned not in code, banned
    includes = set(re.findall(r"#include [<\"]([^>\"]+)[>\"]", code))
    assert includes <= {"ribbonopt_ctrl.h", "math.h", "string.h"}
    # no recursion: no function calls itself
    for name in re.findall(r"^\w[\w\s\*]*?\b(ro_\w+)\s*\(", code, flags=re.M):
        body = code.split(name + "(", 1)[1]
        body = body[body.index("{"):]
        depth, end = 0, 0
        for i, ch in enumerate(body):
            depth += ch == "{"
            depth -= ch == "}"
            if depth == 0:
                end = i
                break
        assert re.search(rf"\b{name}\s*\(", body[:end]) is None, f"{name} is recursive"
    # no VLAs: every array bound is a literal or an RO_ constant
    for bound in re.findall(r"\w+\s+\w+\[([^\]]+)\];", code):
        assert re.fullmatch(r"\d+|RO_[A-Z_]+", bound.strip()), bound


def _c_against_twin(default_problem, package, lib, n):
    host = HostController(lib, 1, 2)
    twin = ControllerTwin(package.config, default_problem.muscle)
    worst, seen = 0.0, []
    real = realistic_inputs(n, 1)
    # a stuck accelerometer: one reading held 50 samples past the stuck count (no random
    # or noisy reading repeats, and a count one sample late passed both replays)
    k0, held = n // 3, package.config.stuck_samples + 50
    real[1][k0:k0 + held] = real[1][k0]
    for inputs in (real, random_inputs(n, 2)):
        s_c, r_c, st_c = host.run(*inputs)
        s_p, r_p, st_p = run_twin(twin, *inputs)
        np.testing.assert_array_equal(st_c, st_p)
        worst = max(worst, float(np.max(np.abs(s_c - s_p))), float(np.max(np.abs(r_c - r_p) / np.abs(r_p))))
        seen.append(st_c)
    assert worst <= 1e-12
    st = np.concatenate(seen)
    # every path was exercised: feedback active and off, limits, saturation and each fault
    assert ((st & B["SAFE_STATE"]) == 0).sum() > n // 2
    for flag in ("SAFE_STATE", "ACC_INVALID", "ACC_STUCK", "MUSCLE_INVALID", "MISSED_STEP", "FORCE_LIMITED",
                 "VALVE_SATURATED"):
        assert (st & B[flag]).any(), flag


def test_c_matches_the_twin(default_problem, package, lib):
    """10^5 steps (half realistic, half random readings), every status path included."""
    _c_against_twin(default_problem, package, lib, 50_000)


@pytest.mark.slow  # the Python twin steps 10^6 times (20 s); the default run takes 10^5
def test_c_matches_the_twin_over_a_million_steps(default_problem, package, lib):
    _c_against_twin(default_problem, package, lib, 500_000)


def test_float_build_stays_within_its_documented_tolerance(default_problem, package):
    lib32 = compile_shared(package.files, use_float=True)
    n = 100_000
    inputs = realistic_inputs(n, 3)
    s32, r32, st32 = HostController(lib32, 1, 2).run(*inputs)
    s64, r64, st64 = HostController(compile_shared(package.files), 1, 2).run(*inputs)
    # docs/codegen.md: on an open-loop replay (no plant to pull the integrators back) the
    # float build's spool stays within 0.03 of the double build in 99 % of the samples and
    # within 0.1 always (the worst samples sit at valve saturation, where the anti-windup
    # switches a sample earlier or later); force references within 0.1 N
    d = np.abs(s32 - s64).max(axis=1)
    assert np.percentile(d, 99) < 0.03 and d.max() < 0.1
    assert np.max(np.abs(r32 - r64)) < 0.1
    assert np.mean(st32 == st64) > 0.98


def test_adversarial_inputs_under_sanitizers(package, tmp_path, default_problem):
    adversarial_run_under_sanitizers(package.files, tmp_path, default_problem)


def adversarial_run_under_sanitizers(files, tmp_path, problem) -> None:
    """tests/c/adversarial_main.c against the package ``files`` (10⁶ steps of hostile
    inputs), built with ASan and UBSan in double and in single precision: no runtime error."""
    write_package(files, tmp_path)
    ms = problem.muscle
    ref_max = float(ms.force_map.force(ms.muscle.max_pressure_bar, -5.0))
    exe = tmp_path / "adv"
    src = __import__("pathlib").Path(__file__).parent / "c" / "adversarial_main.c"
    for extra in ([], ["-DRIBBONOPT_USE_FLOAT"]):
        r = subprocess.run([*compiler(), *STRICT_FLAGS, "-g", "-O1", "-fsanitize=address,undefined",
                            "-fno-sanitize-recover=all", f"-DRO_TEST_REF_MAX={ref_max!r}", *extra,
                            f"-I{tmp_path}", str(src), str(tmp_path / "ribbonopt_ctrl.c"), "-o", str(exe), "-lm"],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
        assert "ok 1000000 steps" in run.stdout and "runtime error" not in run.stderr


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_example_program_is_clean_under_valgrind(package, tmp_path):
    write_package(package.files, tmp_path)
    r = subprocess.run(["make", "-C", str(tmp_path), "example_main"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    tick, acc, F, P, K = realistic_inputs(3000, 4)
    rows = np.column_stack([tick, acc, F, P, K])
    (tmp_path / "sensors.csv").write_text("# tick,acc,F0,F1,p0,p1,k0,k1\n" +
                                          "\n".join(",".join(repr(float(v)) for v in row) for row in rows) + "\nnan,1\n")
    run = subprocess.run(["valgrind", "--leak-check=full", "--error-exitcode=3", "--errors-for-leak-kinds=all",
                          str(tmp_path / "example_main"), str(tmp_path / "sensors.csv")],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 2, run.stderr[-2000:]  # the last line is malformed: refused, clean exit
    assert "ERROR SUMMARY: 0 errors" in run.stderr
    assert len(run.stdout.splitlines()) == 3000


def _steady(n, acc=0.1):
    t = np.arange(n)
    return (t.astype(np.uint32), (acc * np.sin(0.0083 * t) + 1e-4 * np.cos(0.37 * t))[:, None],
            np.full((n, 2), 300.0), np.full((n, 2), 2.4e5), np.full((n, 2), 10.0))


FAULTS = {
    "ACC_INVALID": lambda d, k: d[1].__setitem__((slice(k, k + 50), 0), np.nan),
    "ACC_STUCK": lambda d, k: d[1].__setitem__((slice(k, k + 800), 0), 0.123),
    "MUSCLE_INVALID": lambda d, k: d[3].__setitem__((slice(k, k + 50), 1), np.inf),
    "MISSED_STEP": lambda d, k: d[0].__setitem__(slice(k, None), d[0][k:] + 5),
}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_each_fault_is_flagged_then_recovered(default_problem, package, lib, fault):
    n, k = 3000, 1000
    data = list(_steady(n))
    FAULTS[fault](data, k)
    s_c, r_c, st_c = HostController(lib, 1, 2).run(*data)
    s_p, r_p, st_p = run_twin(ControllerTwin(package.config, default_problem.muscle), *data)
    np.testing.assert_array_equal(st_c, st_p)
    flagged = (st_c & B[fault]) != 0
    assert not flagged[:k].any() and flagged[k:k + 900].any()
    safe = (st_c & B["SAFE_STATE"]) != 0
    assert safe[np.nonzero(flagged)[0]].all()  # a fault always means the safe state
    assert not safe[-200:].any()  # and it recovers once the readings are sane
    assert np.isfinite(s_c).all() and (np.abs(s_c) <= 1).all()
    # in the safe state the reference is the pre-tension (or held)
    assert np.allclose(r_c[flagged], 300.0, atol=25.0)


def test_two_instances_do_not_interfere(package, lib):
    a_in, b_in = realistic_inputs(20_000, 5), random_inputs(20_000, 6)
    alone_a = HostController(lib, 1, 2).run(*a_in)
    alone_b = HostController(lib, 1, 2).run(*b_in)
    ha, hb = HostController(lib, 1, 2), HostController(lib, 1, 2)
    parts_a, parts_b = [], []
    for lo in range(0, 20_000, 1000):  # interleave the two instances in blocks
        sl = slice(lo, lo + 1000)
        parts_a.append(ha.run(*(x[sl] for x in a_in)))
        parts_b.append(hb.run(*(x[sl] for x in b_in)))
    for alone, parts in ((alone_a, parts_a), (alone_b, parts_b)):
        for i in range(3):
            np.testing.assert_array_equal(alone[i], np.concatenate([p[i] for p in parts]))


def test_state_size_meets_the_target(package, lib):
    assert HostController(lib, 1, 2).state_bytes == package.manifest["state_bytes_double"] <= 4096


def _tuning_json(problem, **over):
    return tuning_json(problem, PARAMS, **over)


@pytest.mark.parametrize("over, words", [
    ({"problem_sha256": "0" * 64}, "different problem"),
    ({"delay_s": None}, "missing field(s) delay_s"),
    ({"sensor": "nowhere"}, "sensor 'nowhere'"),
    ({"gain_Ns_per_m": "lots"}, "[gain_Ns_per_m] value 'lots' must be a finite number"),
    ({"delay_s": 5.0}, "outside the problem's bounds"),
])
def test_export_refuses_inconsistent_tuning(default_problem, tmp_path, capsys, over, words):
    from ribbonopt.cli.main import main

    t = tmp_path / "tuning.json"
    t.write_text(json.dumps(_tuning_json(default_problem, **over)))
    out = tmp_path / "pkg"
    rc = main(["export", "problems/tub_setup_a.toml", "--tuning", str(t), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err
    assert not out.exists()


def test_export_cli_writes_a_complete_package(default_problem, tmp_path):
    from ribbonopt.cli.main import main

    t = tmp_path / "tuning.json"
    t.write_text(json.dumps(_tuning_json(default_problem)))
    out = tmp_path / "pkg"
    assert main(["export", "problems/tub_setup_a.toml", "--tuning", str(t), "--out", str(out), "--json"]) == 0
    man = json.loads((out / "manifest.json").read_text())
    assert man["problem_sha256"] == problem_hash(default_problem)
    import hashlib

    for name, digest in man["files"].items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == digest
    assert {"ribbonopt_ctrl.h", "ribbonopt_ctrl.c", "example_main.c", "Makefile", "CMakeLists.txt", "README.md"} <= set(man["files"])
