"""Each channel's filter structure from ``[tuning] structure``.

The strings are the single loop's (:mod:`ribbonopt.control.loop.filters`): one string gives
every channel that structure, a list of as many strings as target modes gives each channel
its own, in target-mode order. ``kind@n`` places a stage at the empty deck's mode n, as the
single loop does; the low-pass's corner keeps ``[tuning] lowpass_bounds_hz``.
"""

from __future__ import annotations

from ribbonopt.control.loop.filters import FILTER_KINDS, StructureError
from ribbonopt.control.tuner.structures import StructureBase, structure_base
from ribbonopt.errors import ProblemError

__all__ = ["channel_structures"]


def channel_structures(problem, mode_frequencies_hz) -> tuple[StructureBase, ...]:
    """One :class:`~ribbonopt.control.tuner.structures.StructureBase` per target mode; a
    ProblemError naming ``tuning.structure`` for ``"auto"``, a list of the wrong length or
    a string the grammar refuses."""
    sp = problem.tuning
    items, c = sp.structure, len(sp.target_modes)
    if items == ("auto",) or len(items) not in (1, c):
        raise ProblemError(f"value {list(items)}: with target_modes = {list(sp.target_modes)} write one structure "
                           f"for every channel or a list of {c}, one per target mode in their order (the "
                           "multivariable tuning does not search among structures)", file=problem.source_file,
                           key="tuning.structure")
    if len(items) == 1:
        items = items * c
    out = []
    for text in items:
        try:
            out.append(structure_base(text, mode_frequencies_hz))
        except StructureError as exc:
            raise ProblemError(f"{exc} (kinds: {', '.join(FILTER_KINDS)}; docs/control.md)", file=problem.source_file,
                               key="tuning.structure") from None
    return tuple(out)
