"""Identification from measured frequencies and records (``ro.identify(...)`` calls :func:`ribbonopt.api.identify`)."""

from ribbonopt.callable_package import make_callable

make_callable(__name__, "identify")
