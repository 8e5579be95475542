"""The adversary's batched compass search (ribbonopt.control.tuner.adversary.pattern_search)."""

from __future__ import annotations

import numpy as np

from ribbonopt.control.tuner.adversary import pattern_search


def _counting(f):
    calls = []

    def batch(xs):
        xs = np.asarray(xs)
        calls.append(len(xs))
        return np.array([f(x) for x in xs])
    return batch, calls


def test_it_descends_a_bowl_to_within_the_last_step_and_polls_in_batches():
    target = np.array([0.3, -1.2, 2.0])
    f = lambda x: float(np.sum((x - target) ** 2))  # noqa: E731
    batch, calls = _counting(f)
    x0 = np.zeros(3)
    x, fx = pattern_search(batch, x0, f(x0), np.ones(3), polls=12)
    assert calls == [6] * 12  # one batch of ±step along each axis per poll
    assert fx == f(x)
    # every coordinate of the target is a dyadic multiple reachable by the halved steps
    # to within the last step; 12 polls from step 1 leave steps of at most 1/2
    assert np.all(np.abs(x - target) <= 0.5)
    assert fx < 0.05 * f(x0)


def test_it_never_returns_worse_than_the_start():
    rng = np.random.default_rng(3)
    for _ in range(20):
        x0 = rng.normal(size=3)
        f = lambda x: float(np.sin(7 * x).sum())  # noqa: E731  (rugged, many minima)
        x, fx = pattern_search(_counting(f)[0], x0, f(x0), np.full(3, 0.1), polls=4)
        assert fx <= f(x0) and fx == f(x)


def test_a_start_at_the_minimum_stays_and_shrinks():
    f = lambda x: float(np.abs(x).sum())  # noqa: E731
    x, fx = pattern_search(_counting(f)[0], np.zeros(3), 0.0, np.ones(3), polls=3)
    assert np.array_equal(x, np.zeros(3)) and fx == 0.0
