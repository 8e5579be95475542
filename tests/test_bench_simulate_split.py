"""The critical-path model of benchmarks/bench_simulate_split.py on functions whose
longest chain is known by hand."""

import casadi as ca

from benchmarks.bench_simulate_split import critical_path_cycles


def test_a_chain_adds_its_latencies():
    x = ca.SX.sym("x")
    # load 4, sqrt 20, divide 13, add 3
    f = ca.Function("f", [x], [ca.sqrt(x) / 7.0 + 1.0])
    assert critical_path_cycles(f) == 40


def test_parallel_branches_cost_the_longer_one():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    slow = ca.sqrt(x)  # 4 + 20
    fast = y * 3.0  # 4 + 3
    f = ca.Function("f", [x, y], [slow + fast])  # + 3
    assert critical_path_cycles(f) == 27


def test_the_longest_of_several_outputs():
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [x + 1.0, ca.exp(x)])  # 4 + 3 against 4 + 40
    assert critical_path_cycles(f) == 44
