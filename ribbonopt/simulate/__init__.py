"""Nonlinear closed-loop simulation; ``ro.simulate(...)`` is :func:`ribbonopt.api.simulate`."""
