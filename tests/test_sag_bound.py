"""The prestress is bounded below by the sag the model describes (issue 34, case 2):
the parabola of ribbonopt/problem/sag.py, its limits, and the loader and model on it."""

from __future__ import annotations

import re

import pytest

from conftest import DEFAULT_PROBLEM, undeclared_text
from ribbonopt.errors import ProblemError
from ribbonopt.problem.sag import MAX_SAG_RATIO, minimum_prestress_N, parabolic_tension_N

W_N = 4336 * 9.81
L_M = 13.04
K_N_PER_M = 7.356e6


def _problem(tmp_path, prestress="300000", k="7.356e6"):
    text = undeclared_text()  # the prestress is edited far outside the declared range
    text = re.sub(r"^(prestress_N\s*=\s*)[^#\n]+", rf"\g<1>{prestress} ", text, count=1, flags=re.M)
    text = re.sub(r"^(bearing_stiffness_N_per_m\s*=\s*)[^#\n]+", rf"\g<1>{k} ", text, count=1, flags=re.M)
    f = tmp_path / "p.toml"
    f.write_text(text)
    return f


def test_the_parabola_in_its_limits():
    # no bearing springs: H is the prestress itself
    assert parabolic_tension_N(W_N, L_M, 3e5, 0.0) == pytest.approx(3e5, rel=1e-12)
    # no prestress: H from the bearings alone, H³ = k W² L / 48
    assert parabolic_tension_N(W_N, L_M, 0.0, K_N_PER_M) == pytest.approx((K_N_PER_M * W_N**2 * L_M / 48) ** (1 / 3),
                                                                          rel=1e-12)
    h = parabolic_tension_N(W_N, L_M, 3e5, K_N_PER_M)
    assert h**3 - 3e5 * h**2 == pytest.approx(K_N_PER_M * W_N**2 * L_M / 48, rel=1e-10)
    # at the least prestress the sag ratio is the limit
    least = minimum_prestress_N(W_N, L_M, 1000.0)
    assert W_N / (8 * parabolic_tension_N(W_N, L_M, least, 1000.0)) == pytest.approx(MAX_SAG_RATIO, rel=1e-9)
    assert minimum_prestress_N(W_N, L_M, K_N_PER_M) == 0.0  # the shipped bearings hold the deck alone


def test_a_tiny_prestress_on_the_shipped_bearings_is_a_sagged_bridge(tmp_path):
    """1 mN (the issue's case) used to stop Newton 10⁷ m from the equilibrium. The bearings
    carry the deck: the model's horizontal force is the parabola's, to the few per cent the
    chain's eight plates differ from a string."""
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.loader import load_problem

    res = analyse_model(load_problem(_problem(tmp_path, prestress="1e-3")))
    h = parabolic_tension_N(W_N, L_M, 1e-3, K_N_PER_M)
    assert res.op.horizontal_force_N == pytest.approx(h, rel=0.02)
    assert res.op.midspan_sag_m == pytest.approx(W_N * L_M / (8 * h), rel=0.03)
    assert res.op.midspan_sag_m / L_M < MAX_SAG_RATIO
    # docs/problem-format.md quotes these
    assert res.op.midspan_sag_m == pytest.approx(0.455, abs=5e-4)
    assert res.op.horizontal_force_N == pytest.approx(153.9e3, abs=50)
    assert L_M / res.op.midspan_sag_m == pytest.approx(29, abs=0.5)
    shipped = analyse_model(load_problem(DEFAULT_PROBLEM))
    assert L_M / shipped.op.midspan_sag_m == pytest.approx(62, abs=0.5)
    assert minimum_prestress_N(W_N, L_M, 1000.0) == pytest.approx(42.3e3, abs=50)


def test_a_prestress_that_cannot_hold_the_deck_is_refused(tmp_path):
    from ribbonopt.problem.loader import load_problem

    with pytest.raises(ProblemError) as e:
        load_problem(_problem(tmp_path, prestress="1e-3", k="1000"))
    msg = str(e.value)
    assert "p.toml" in msg and "[bridge.prestress_N]" in msg and "0.001" in msg
    assert f"{minimum_prestress_N(W_N, L_M, 1000.0):.4g} N" in msg
    load_problem(_problem(tmp_path, prestress=f"{1.001 * minimum_prestress_N(W_N, L_M, 1000.0)}", k="1000"))


def test_at_the_least_prestress_the_model_sags_by_the_limit(tmp_path):
    """The bound is the model's own: at the least prestress on soft bearings, the chain's
    equilibrium sags by 1/8 of its span to the few per cent a chain differs from a string."""
    from ribbonopt.model.analysis import analyse_model
    from ribbonopt.problem.loader import load_problem

    least = minimum_prestress_N(W_N, L_M, 1000.0)
    res = analyse_model(load_problem(_problem(tmp_path, prestress=f"{1.001 * least}", k="1000")))
    assert res.op.midspan_sag_m / L_M == pytest.approx(MAX_SAG_RATIO, rel=0.03)
