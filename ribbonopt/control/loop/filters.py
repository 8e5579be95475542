"""The filter stages a controller's structure is built from: a registry, one entry per kind.

A structure is the variant's core (the band-limited integrator, see
:mod:`ribbonopt.control.loop.structure`) times one low-pass stage times any further
stages (notches, band-passes). Every stage is given in the normalised frequency
x = s/ω₀, ω₀ = 2π × its first parameter (a corner or centre frequency, Hz), as a product
of sections of order ≤ 2 whose coefficients depend on its other, dimensionless
parameters. That one form gives everything downstream without a case per kind: H(s),
its derivatives in s and in every parameter (for the tuner's exact gradients), the
Tustin sections the C code runs (a section of order 2 is one biquad), the state space
and the python-control form.

Structures are named by a short string (``[tuning] structure``, ``[controller]
structure``): stages joined by ``+``, the low-pass first, e.g.
``"butterworth3+notch@5"`` or ``"first_order+notch@7.1hz(depth=0.1)"``. ``@5`` places a
stage at the model's mode 5, ``@7.1hz`` at 7.1 Hz; values in parentheses are fixed, the
other parameters tuned.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np

from ribbonopt.registry import KindRecipe, recipe

__all__ = ["FilterKind", "ParamSpec", "FilterStage", "StageSpec", "StructureSpec", "FILTER_KINDS", "LOWPASS_KINDS",
           "DEFAULT_STRUCTURE", "parse_structure", "stage_sections", "stage_polys", "stage_response",
           "AUTO_STRUCTURES", "StructureError"]

#: The dimensionless parameters' complex-step size: the coefficients are polynomials in
#: them, so Im f(θ + ih)/h is their derivative to rounding, with no cancellation.
_COMPLEX_STEP = 1e-30


class StructureError(ValueError):
    """A structure string that names an unknown kind, a parameter a kind lacks, or a value
    out of its range; the message says what is allowed."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a stage: its name, default and the bounds the tuner keeps it in.
    A frequency's bounds are factors of its starting value; the others are absolute."""

    name: str
    default: float
    bounds: tuple[float, float]
    relative: bool = False

    def bounds_at(self, start: float) -> tuple[float, float]:
        """The (lower, upper) bounds of this parameter for a stage placed at ``start``: its
        bounds times ``start`` when they are relative (a frequency at ±25 % of a mode), else as given."""
        return (self.bounds[0] * start, self.bounds[1] * start) if self.relative else self.bounds


@dataclass(frozen=True)
class FilterKind:
    """A stage kind: its parameters (the first a frequency in Hz) and ``sections(θ')``,
    the normalised sections [(N(x), D(x)), …] (coefficients highest power first) as
    functions of the dimensionless parameters θ' (written with operations that accept
    complex numbers, for the complex-step derivative)."""

    name: str
    description: str
    params: tuple[ParamSpec, ...]
    sections: Callable[[tuple], list]
    lowpass: bool = False  # the structure's low-pass (its frequency is ControllerParams.lowpass_hz)

    @property
    def order(self) -> int:
        """The stage's order in s (the sum of its sections' denominator degrees)."""
        return sum(len(d) - 1 for _, d in self.sections(tuple(p.default for p in self.params[1:])))


def _butterworth(n: int):
    """Sections of the n-th order Butterworth low-pass, unit corner: (x² + 2 sin(φ) x + 1)
    for each pole pair, (x + 1) for the real pole of odd n."""
    def sections(_):
        out = [([1.0], [1.0, 1.0])] if n % 2 else []
        for k in range(n // 2):
            zeta = np.sin(np.pi * (2 * k + 1) / (2 * n))
            out.append(([1.0], [1.0, 2.0 * zeta, 1.0]))
        return out
    return sections


_FREQ = ParamSpec("frequency_hz", 1.0, (0.75, 1.25), relative=True)

FILTER_KINDS: dict[str, FilterKind] = {k.name: k for k in (
    FilterKind("first_order", "first-order low-pass ω/(s + ω) (today's default)",
               (ParamSpec("corner_hz", 5.0, (1.0, 30.0)),), lambda _: [([1.0], [1.0, 1.0])], lowpass=True),
    *(FilterKind(f"butterworth{n}", f"Butterworth low-pass of order {n}", (ParamSpec("corner_hz", 5.0, (1.0, 30.0)),),
                 _butterworth(n), lowpass=True) for n in (2, 3, 4)),
    FilterKind("second_order", "second-order low-pass ω²/(s² + 2ζωs + ω²), its damping ζ tuned",
               (ParamSpec("corner_hz", 5.0, (1.0, 30.0)), ParamSpec("damping", 0.7071, (0.2, 1.5))),
               lambda t: [([1.0], [1.0, 2.0 * t[0], 1.0])], lowpass=True),
    FilterKind("notch", "notch (s² + 2 δζωs + ω²)/(s² + 2ζωs + ω²): width ζ, depth δ (gain at ω; 0 a full notch)",
               (_FREQ, ParamSpec("width", 0.2, (0.02, 1.0)), ParamSpec("depth", 0.1, (0.0, 1.0))),
               lambda t: [([1.0, 2.0 * t[0] * t[1], 1.0], [1.0, 2.0 * t[0], 1.0])]),
    FilterKind("bandpass", "band-pass 2ζωs/(s² + 2ζωs + ω²), unit gain at its centre ω",
               (_FREQ, ParamSpec("damping", 0.7, (0.1, 2.0))),
               lambda t: [([2.0 * t[0], 0.0], [1.0, 2.0 * t[0], 1.0])]),
)}
LOWPASS_KINDS = tuple(k for k, v in FILTER_KINDS.items() if v.lowpass)

recipe(KindRecipe(
    "filter stage kind", "control/loop/filters.py: FILTER_KINDS",
    "FilterKind: name, description, parameters with defaults and bounds, its sections of order ≤ 2 in x = s/ω₀",
    ("control/loop/filters.py",), ("docs/control.md",),
    "its FilterKind entry",
    "structure strings ([tuning] and [controller] structure), the tuner's exact gradients, the Tustin sections "
    "the C code and the twin run as biquads, the state space, python-control, the certificates"))
DEFAULT_STRUCTURE = "first_order"

#: The candidates ``structure = "auto"`` tunes (docs/control.md says why these).
AUTO_STRUCTURES = ("first_order", "butterworth2", "butterworth3", "butterworth4", "second_order",
                   "first_order+notch@5", "butterworth2+notch@5", "butterworth2+notch@5+notch@7",
                   "first_order+bandpass@1")


@dataclass(frozen=True)
class FilterStage:
    """A stage with its values (in the kind's parameter order)."""

    kind: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class StageSpec:
    """A stage as a structure string gives it: its kind, where it sits (a mode number or a
    frequency, or neither: the kind's default), the fixed values by name."""

    kind: str
    mode: int | None = None
    frequency_hz: float | None = None
    fixed: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class StructureSpec:
    """A parsed structure: the low-pass stage and the further stages."""

    text: str
    lowpass: StageSpec
    stages: tuple[StageSpec, ...]

    @property
    def is_default(self) -> bool:
        """True for today's structure (a tuned first-order low-pass, nothing after it), which
        keeps its closed forms and the C code's bytes."""
        return self.lowpass.kind == "first_order" and not self.stages and not self.lowpass.fixed


_TOKEN = re.compile(r"^\s*([a-z_0-9]+)\s*(?:@\s*([0-9.]+)\s*(hz)?)?\s*(?:\((.*)\))?\s*$", re.IGNORECASE)


def parse_structure(text: str) -> StructureSpec:
    """``"butterworth3+notch@5(depth=0.1)"`` → :class:`StructureSpec`; a bad string raises
    :class:`StructureError` saying what is allowed."""
    if not isinstance(text, str) or not text.strip():
        raise StructureError(f"a structure is a string such as 'butterworth3+notch@5', got {text!r}")
    specs = []
    for tok in text.split("+"):
        m = _TOKEN.match(tok)
        if m is None:
            raise StructureError(f"stage {tok.strip()!r} of {text!r}: write kind, kind@mode, kind@7.1hz, "
                                 "optionally with fixed values kind@5(depth=0.1)")
        kind, at, hz, fixed = m.group(1).lower(), m.group(2), m.group(3), m.group(4)
        if kind not in FILTER_KINDS:
            raise StructureError(f"stage {tok.strip()!r} of {text!r}: unknown filter kind {kind!r}; allowed: "
                                 + ", ".join(FILTER_KINDS))
        fk = FILTER_KINDS[kind]
        pairs = []
        for item in (fixed.split(",") if fixed and fixed.strip() else []):
            name, _, val = item.partition("=")
            name = name.strip()
            names = [p.name for p in fk.params[1:]]
            if name not in names:
                raise StructureError(f"stage {tok.strip()!r} of {text!r}: {kind} has no fixed parameter {name!r}; "
                                     f"allowed: {', '.join(names) or 'none'}")
            try:
                v = float(val)
            except ValueError:
                raise StructureError(f"stage {tok.strip()!r} of {text!r}: {name} = {val.strip()!r} is not a number") from None
            lo, hi = next(p for p in fk.params if p.name == name).bounds
            if not lo <= v <= hi:
                raise StructureError(f"stage {tok.strip()!r} of {text!r}: {name} = {v:g} outside [{lo:g}, {hi:g}]")
            pairs.append((name, v))
        mode = freq = None
        if at is not None:
            try:
                if hz:
                    freq = float(at)
                else:
                    mode = int(at)
            except ValueError:
                raise StructureError(f"stage {tok.strip()!r} of {text!r}: a mode is a whole number (kind@5), "
                                     "a frequency ends in hz (kind@7.1hz)") from None
            if fk.lowpass:
                raise StructureError(f"stage {tok.strip()!r} of {text!r}: a low-pass's corner is tuned "
                                     "(tuning.lowpass_bounds_hz), not placed with @")
            if (mode is not None and mode < 1) or (freq is not None and freq <= 0):
                raise StructureError(f"stage {tok.strip()!r} of {text!r}: mode numbers start at 1, frequencies above 0")
        elif not fk.lowpass:
            raise StructureError(f"stage {tok.strip()!r} of {text!r}: a {kind} needs a place: {kind}@mode or {kind}@7.1hz")
        specs.append(StageSpec(kind, mode, freq, tuple(pairs)))
    if not FILTER_KINDS[specs[0].kind].lowpass:
        specs.insert(0, StageSpec("first_order"))
    if any(FILTER_KINDS[s.kind].lowpass for s in specs[1:]):
        raise StructureError(f"structure {text!r}: one low-pass, first; allowed low-passes: {', '.join(LOWPASS_KINDS)}")
    return StructureSpec(text.strip(), specs[0], tuple(specs[1:]))


def stage_sections(kind: str, rest) -> list:
    """The normalised sections of a stage with dimensionless parameters ``rest``."""
    return FILTER_KINDS[kind].sections(tuple(rest))


def stage_polys(kind: str, rest) -> tuple[np.ndarray, np.ndarray]:
    """N(x), D(x) of the whole stage (the sections multiplied)."""
    num, den = np.array([1.0], dtype=np.result_type(*rest, float)), np.array([1.0], dtype=np.result_type(*rest, float))
    for n, d in stage_sections(kind, rest):
        num, den = np.polymul(num, n), np.polymul(den, d)
    return num, den


def _frozen(*arrays):
    for a in arrays:
        a.setflags(write=False)
    return arrays


@lru_cache(maxsize=4096)
def _stage_coefficients(kind: str, rest: tuple[float, ...]):
    """(N, D, N', D') of a stage and, per dimensionless parameter, (dN/dθ, dD/dθ) by complex
    step. A tuning asks for the same values at every scenario's every pole, thousands of
    times per IPOPT evaluation: the polynomial products were a third of a tuning's time."""
    num, den = stage_polys(kind, rest)
    out = _frozen(num, den, np.polyder(num), np.polyder(den))
    grads = []
    for j in range(len(rest)):
        shifted = list(rest)
        shifted[j] = complex(rest[j], _COMPLEX_STEP)
        cn, cd = stage_polys(kind, shifted)
        grads.append(_frozen(cn.imag / _COMPLEX_STEP, cd.imag / _COMPLEX_STEP))
    return out, tuple(grads)


def stage_response(kind: str, values, s, grad: bool = True):
    """H(s) of one stage, d ln H/ds and, with ``grad``, d ln H/dθ for each of its values
    (a list, the frequency first). ``values[0]`` (Hz) may be an array broadcasting
    against ``s`` (a batch of designs)."""
    f = values[0]
    rest = tuple(float(v) for v in values[1:])
    w0 = 2 * np.pi * np.asarray(f, float)
    x = s / w0
    (num, den, dnum, dden), dparams = _stage_coefficients(kind, rest)
    N, D = np.polyval(num, x), np.polyval(den, x)
    dlx = np.polyval(dnum, x) / N - np.polyval(dden, x) / D  # d ln H / dx
    H = N / D
    dls = dlx / w0
    if not grad:
        return H, dls, None
    grads = [-dlx * x / np.asarray(f, float)]
    for dn, dd in dparams:
        grads.append(np.polyval(dn, x) / N - np.polyval(dd, x) / D)
    return H, dls, grads
