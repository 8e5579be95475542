"""Benchmarks: ``python -m benchmarks`` runs all and prints one table.

Each module exposes ``run() -> list[Row]``; a row holds a measured figure, the baseline
measured in the same run (or a fixed reference where none can be run), the target, and
whether it is met.
"""
