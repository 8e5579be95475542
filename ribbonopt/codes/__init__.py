"""Pedestrian loads and comfort verdicts by named design code: the registry.

The problem's ``[simulation] design_code`` names one entry of :data:`DESIGN_CODES`; the
load of each kind (walk, run, jump, crowd) and the verdict on a peak acceleration then
follow that code's :class:`~ribbonopt.codes.base.DesignCode`. The loader reads each
code's options and their choices from here, ``simulate --code`` its names, the problem
files' JSON Schema what the loader reads, the reports its title.

A code is one module of this package (its figures, its load models, its verdict and its
``CODE`` entry) and one line below (docs/architecture.md, "Registries"). A code that
defines no load of a kind refuses it with the codes that do.
"""

from __future__ import annotations

from ribbonopt.codes import bachmann_ammann, hivoss, setra, uk_na, young
from ribbonopt.codes.base import CodeOption, CodeOptions, CrowdLoad, DesignCode, PersonLoad, refuse_kind
from ribbonopt.errors import ProblemError
from ribbonopt.registry import KindRecipe, recipe, register

__all__ = ["DESIGN_CODES", "DesignCode", "CodeOption", "CodeOptions", "PersonLoad", "CrowdLoad", "register_code",
           "design_code", "person_load", "crowd_load", "verdict", "option_keys", "case_label", "code_title"]

#: name → DesignCode, in the order the CLI and the reports list them (the first is the default).
DESIGN_CODES: dict[str, DesignCode] = {}


def register_code(code: DesignCode) -> DesignCode:
    """Add a design code; the loader, the CLI, the schema and the simulation take it from here."""
    return register(DESIGN_CODES, code.name, code, "design code")


for _module in (bachmann_ammann, hivoss, setra, uk_na, young):
    register_code(_module.CODE)

recipe(KindRecipe(
    "design code", "codes/__init__.py: DESIGN_CODES",
    "DesignCode: title, load kinds, [simulation] options with their choices, person and crowd models, "
    "verdict, goal classes, case names",
    ("codes/<name>.py", "codes/__init__.py"), ("docs/simulate.md",),
    "the code's figures, load models, verdict and CODE = DesignCode(...) in its module, and its name "
    "in the registration line",
    "the loader's design_code and option choices, simulate --design-code, the JSON Schema, the standard "
    "load set, case names, goals and report titles",
    optional="codes/base.py, when the code brings a new [simulation] option (a CodeOptions field)"))


def design_code(name: str) -> DesignCode:
    """The registered code of that name; ProblemError naming the ones there are."""
    try:
        return DESIGN_CODES[name]
    except KeyError:
        raise ProblemError(f"value {name!r} is not a design code; allowed: {', '.join(DESIGN_CODES)}",
                           key="design_code") from None


def code_title(name: str) -> str:
    """Whose loads and verdicts a code name stands for (the name itself if no code has it:
    an artefact written by another version)."""
    code = DESIGN_CODES.get(name)
    return code.title if code is not None else name


def option_keys() -> dict[str, CodeOption]:
    """Every ``[simulation]`` key a registered code reads, once, in registry order."""
    out: dict[str, CodeOption] = {}
    for code in DESIGN_CODES.values():
        for opt in code.options:
            out.setdefault(opt.key, opt)
    return out


def _refuse(name: str, kind: str) -> ProblemError:
    return refuse_kind(name, kind, tuple(c.name for c in DESIGN_CODES.values() if kind in c.kinds))


def person_load(opts: CodeOptions, kind: str, f_hz: float, weight_N: float, *, zeta: float,
                effective_span: float) -> PersonLoad:
    """The load of one walker, runner or jumper (or the code's group of them) at pacing f."""
    code = design_code(opts.design_code)
    if kind not in code.kinds or kind in ("free", "crowd"):
        raise _refuse(code.name, kind)
    return code.person(opts, kind, f_hz, weight_N, zeta, effective_span)


def crowd_load(opts: CodeOptions, f_hz: float, *, area_m2: float, zeta: float, span_m: float,
               effective_span: float) -> CrowdLoad:
    """The crowd of the code's class at load frequency f, as a load per m² of deck."""
    code = design_code(opts.design_code)
    if "crowd" not in code.kinds:
        raise _refuse(code.name, "crowd")
    return code.crowd(opts, f_hz, area_m2, zeta, span_m, effective_span)


def verdict(opts: CodeOptions, peak_m_per_s2: float) -> dict:
    """The code's class of a peak vertical acceleration, its limit and whether it is met."""
    return design_code(opts.design_code).verdict(opts, peak_m_per_s2)


def case_label(opts: CodeOptions, kind: str, traffic_class: str | None = None) -> str:
    """A case's name, and its folder under ``simulation/``: the load and what the code sets
    it by (walk, walk_hivoss, walk_uk_na_B, run_uk_na_C, walk_young_mean, crowd_TC3,
    crowd_setra_II), so cases of two codes never share a folder. The free decay is no code's."""
    if kind == "free":
        return kind
    suffix = design_code(opts.design_code).case_suffix(opts, kind, traffic_class)
    return f"{kind}_{suffix}" if suffix else kind
