"""Nonlinear closed-loop simulation (``ro.simulate(...)`` calls :func:`ribbonopt.api.simulate`)."""

from ribbonopt.callable_package import make_callable

make_callable(__name__, "simulate")
