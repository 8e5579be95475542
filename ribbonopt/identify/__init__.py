"""Identification from measured frequencies and records; ``ro.identify(...)`` is :func:`ribbonopt.api.identify`."""
