"""Bachmann & Ammann (1987): the Fourier series of one walker, runner or jumper with fixed
load factors; crowds and verdicts as HiVoSS. The default code, and the load model of the
source paper's time (docs/simulate.md)."""

from __future__ import annotations

import math

from ribbonopt.codes.hivoss import COMFORT_LIMITS_M_PER_S2, OPTIONS as HIVOSS_OPTIONS, hivoss_crowd, hivoss_verdict
from ribbonopt.codes.base import CodeOptions, DesignCode, PersonLoad

__all__ = ["CODE", "BACHMANN_DLF", "BACHMANN_PHASES"]

#: Vertical load factors of harmonics 1–3, and their phases (rad).
BACHMANN_DLF = {"walk": (0.4, 0.1, 0.1), "run": (1.6, 0.7, 0.2), "jump": (1.8, 1.3, 0.7)}
BACHMANN_PHASES = (0.0, math.pi / 2, math.pi / 2)


def _person(opts: CodeOptions, kind: str, f_hz: float, weight_N: float, zeta: float,
            effective_span: float) -> PersonLoad:
    dlf = BACHMANN_DLF[kind]
    return PersonLoad(tuple((i + 1, a * weight_N, BACHMANN_PHASES[i]) for i, a in enumerate(dlf)), None, 1,
                      {"design_code": opts.design_code, "dlf": dlf, "weight_N": weight_N})


def _suffix(opts: CodeOptions, kind: str, traffic_class: str | None) -> str:
    # the default code's cases are the bare kind (walk, run, jump); crowds by their HiVoSS class
    return traffic_class or opts.hivoss_traffic_class if kind == "crowd" else ""


CODE = DesignCode("bachmann_ammann", "Bachmann & Ammann (1987) loads, HiVoSS (2008) comfort classes",
                  ("free", "walk", "run", "jump", "crowd"), HIVOSS_OPTIONS, hivoss_verdict, _person,
                  hivoss_crowd, goal_classes=COMFORT_LIMITS_M_PER_S2[:-1], goal_source="HiVoSS",
                  limit_inclusive=False, case_suffix=_suffix)
