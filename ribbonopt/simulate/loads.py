"""Pedestrian loads as sampled histories: generalised forces and moving masses.

Every load returns a :class:`LoadHistory` at the controller's sample times:
``force`` (n_samples, n_dof), the generalised vertical load on the joints (N), and
``m_ped`` (n_samples, 3 N), the mass moments of the people on the deck (their weight
and inertia; see :mod:`ribbonopt.model.pedestrians`). The static weight therefore lives
in ``m_ped``; ``force`` carries the dynamic part only.

Which load a kind is follows the problem's design code (:mod:`ribbonopt.codes`,
sources in docs/simulate.md); here is how each is placed on the chain:

* walk / run: a pulsating point load F(t) = Σ A_h sin(2π h f t − φ_h) moving at
  ``speed`` (default: the code's speed, else step length × pacing; 0: on the spot), with
  the mass of the person or the code's group moving along. Under Bachmann & Ammann the
  series is used as published; for running it dips below −G in part of the cycle (a
  pull), which the codes accept as the harmonic equivalent of the contact pulses.
* jump (Bachmann & Ammann only): ``group_size`` people jumping in phase at one place.
* crowd: a load per m² p(t) = p₀ cos(2π f t) over the deck, signed with mode 1's shape,
  with the crowd's mass spread evenly.
* free: no load (the initial condition carries the motion); optionally
  ``standing_count`` people standing still at ``position_m`` (their mass only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal, get_args

import numpy as np

from ribbonopt.errors import ProblemError
from ribbonopt.model.pedestrians import pedestrian_moments
from ribbonopt.codes import CodeOptions, case_label, crowd_load, design_code, person_load
from ribbonopt.codes.bachmann_ammann import BACHMANN_DLF
from ribbonopt.codes.hivoss import TRAFFIC_CLASSES
from ribbonopt.codes.uk_na import effective_span_m
from ribbonopt.registry import KindRecipe, recipe

__all__ = ["LoadCase", "load_cases", "LOAD_KINDS", "MIN_DURATION_S", "STANDARD_LOADS", "DEFAULT_DURATION_S", "LoadHistory", "load_history", "standard_loads", "case_label", "harmonic_series",
           "PACING_RANGES_HZ", "DLF"]

LoadKind = Literal["free", "walk", "run", "jump", "crowd"]
#: Every load kind (the CLI, the sweep and the validation read this).
LOAD_KINDS: tuple[str, ...] = get_args(LoadKind)

recipe(KindRecipe(
    "pedestrian load kind", "simulate/loads.py: LOAD_KINDS",
    "a name of LoadKind, with its pacing range, default duration and placement",
    ("simulate/loads.py", "codes/<code>.py"), ("docs/simulate.md",),
    "the kind in LoadKind with its pacing range, default duration and a branch of load_history; in each "
    "design code that defines it, the kind in its DesignCode.kinds and its load in the person or crowd model",
    "simulate --load, sweep --load, ro.simulate and the validation; a code that does not list the kind "
    "refuses it, naming the codes that do",
    optional="simulate/case.py, for a load that changes the initial state (like free)"))

#: Bachmann & Ammann dynamic load factors (vertical) for harmonics 1–3.
DLF = BACHMANN_DLF
#: Documented pacing ranges (Hz); they include the resonant cases of this bridge
#: (walking at 1.33 Hz, running at 2.66 Hz) below the codes' usual ranges. A crowd's
#: upper end is Sétra's range 3 (second harmonic, to 5 Hz).
PACING_RANGES_HZ = {"walk": (1.0, 2.6), "run": (1.9, 3.5), "jump": (1.0, 3.5), "crowd": (1.0, 5.0)}
STEP_LENGTH_M = {"walk": 0.75, "run": 1.2}
DEFAULT_JUMP_HZ = 2.0


@dataclass(frozen=True)
class LoadCase:
    kind: LoadKind
    duration_s: float
    pacing_hz: float | None = None  # default: walk/crowd at f1, run at 2 f1, jump at 2.0 Hz
    speed_m_per_s: float | None = None  # default: step length × pacing frequency; 0 = on the spot
    position_m: float | None = None  # start (speed > 0) or place (speed 0, jump); default 0 / midspan
    pedestrian_mass_kg: float = 75.0
    group_size: int = 2
    traffic_class: str | None = None  # HiVoSS crowd: default the problem's [simulation] hivoss_traffic_class
    initial_mode: int = 1  # free: which mode
    initial_amplitude_m: float = 0.01  # free: midspan amplitude of the initial deflection
    standing_count: int = 0  # free: people standing still at position_m (default midspan) during the decay
    name: str = ""

    @property
    def label(self) -> str:
        return self.name or self.kind


#: The standard set ('--load all', the study) under Bachmann & Ammann: the paper's free
#: decay and the resonant pedestrian cases, with their default simulated time (s). Under
#: another code, the kinds that code defines (:func:`standard_loads`).
STANDARD_LOADS = LOAD_KINDS
#: The shortest simulation a user may ask for: the comfort codes' running rms is over 1 s,
#: so a shorter run has no rms and no verdict (the engine itself runs anything of a sample).
MIN_DURATION_S = 1.0
DEFAULT_DURATION_S = {"free": 20.0, "walk": 40.0, "run": 25.0, "jump": 20.0, "crowd": 40.0}


def standard_loads(code: CodeOptions) -> tuple[str, ...]:
    """The standard set under a design code: the kinds it defines, in :data:`LOAD_KINDS` order."""
    return tuple(k for k in LOAD_KINDS if k in design_code(code.design_code).kinds)


def load_cases(problem, kinds=None, *, duration_s: float | None = None, traffic_class: str | None = None,
               **options) -> list["LoadCase"]:
    """One LoadCase per kind (default: :func:`standard_loads` of the problem's code) with the
    problem's pedestrian mass and the default durations (the problem's ``[simulation]
    duration_s`` or :data:`DEFAULT_DURATION_S`); ``options`` are LoadCase fields
    (pacing_hz, speed_m_per_s, position_m, group_size, …)."""
    sim = problem.simulation
    code = sim.code_options()
    kinds = standard_loads(code) if kinds is None else kinds
    return [LoadCase(kind=k, duration_s=duration_s if duration_s is not None else sim.duration_s or DEFAULT_DURATION_S[k],
                     pedestrian_mass_kg=sim.pedestrian_mass_kg, traffic_class=traffic_class,
                     name=case_label(code, k, traffic_class), **options)
            for k in kinds]


def _err(field: str, msg: str, source: str) -> ProblemError:
    return ProblemError(msg, file=source, key=field)


def validate(case: LoadCase, length_m: float, source: str = "load", *, min_duration_s: float = MIN_DURATION_S) -> None:
    """Refuse what cannot be simulated, naming the field, value and what is allowed;
    ``min_duration_s``: what a user may ask for (the engine passes its sample time)."""
    if not (math.isfinite(case.duration_s) and case.duration_s > 0):
        raise _err("duration_s", f"value {case.duration_s:g} s must be a finite number > 0", source)
    if case.duration_s < min_duration_s:
        why = ("the comfort codes' running rms is over 1 s" if min_duration_s == MIN_DURATION_S
               else "shorter than one sample")
        raise _err("duration_s", f"value {case.duration_s:g} s is too short ({why}); allowed {min_duration_s:g} "
                   "to 3600 s", source)
    if case.duration_s > 3600:
        raise _err("duration_s", f"value {case.duration_s:g} s is above the allowed maximum 3600 s", source)
    if case.kind not in LOAD_KINDS:
        raise _err("kind", f"value {case.kind!r} is not one of {', '.join(LOAD_KINDS)}", source)
    if case.pacing_hz is not None and case.kind in PACING_RANGES_HZ:
        lo, hi = PACING_RANGES_HZ[case.kind]
        if not (lo <= case.pacing_hz <= hi):
            raise _err("pacing_hz", f"value {case.pacing_hz:g} Hz is outside the documented range for {case.kind} "
                       f"({lo:g} to {hi:g} Hz)", source)
    if case.speed_m_per_s is not None and not (case.speed_m_per_s >= 0 and math.isfinite(case.speed_m_per_s)):
        raise _err("speed_m_per_s", f"value {case.speed_m_per_s:g} m/s must be ≥ 0 (0 = on the spot)", source)
    if case.speed_m_per_s is not None and case.speed_m_per_s > 10:
        raise _err("speed_m_per_s", f"value {case.speed_m_per_s:g} m/s is above the allowed maximum 10 m/s", source)
    if case.position_m is not None and not (0 <= case.position_m <= length_m):
        raise _err("position_m", f"value {case.position_m:g} m is off the deck; allowed 0 to {length_m:.4g} m", source)
    if not (20 <= case.pedestrian_mass_kg <= 200):
        raise _err("pedestrian_mass_kg", f"value {case.pedestrian_mass_kg:g} kg is outside 20 to 200 kg", source)
    if case.group_size < 1 or case.group_size > 100:
        raise _err("group_size", f"value {case.group_size} must be between 1 and 100", source)
    if case.traffic_class is not None and case.traffic_class not in TRAFFIC_CLASSES:
        raise _err("traffic_class", f"value {case.traffic_class!r} is not one of {', '.join(TRAFFIC_CLASSES)}", source)
    if not (0 <= case.standing_count <= 1000):
        raise _err("standing_count", f"value {case.standing_count} must be between 0 and 1000", source)
    if case.initial_mode < 1:
        raise _err("initial_mode", f"value {case.initial_mode} must be ≥ 1", source)
    if not (0 <= abs(case.initial_amplitude_m) <= 0.5):
        raise _err("initial_amplitude_m", f"value {case.initial_amplitude_m:g} m is outside −0.5 to 0.5 m", source)


@dataclass(frozen=True)
class LoadHistory:
    force: np.ndarray  # (n_samples, n_dof), N
    m_ped: np.ndarray  # (n_samples, 3 N) or (1, 3 N) if constant
    description: dict
    pacing_hz: float | None

    def m_ped_at(self, k: int) -> np.ndarray:
        return self.m_ped[k if self.m_ped.shape[0] > 1 else 0]


def _moving_moments(layout, mass_kg: float, x: np.ndarray, on: np.ndarray) -> np.ndarray:
    """Per-sample mass moments of one person at x(t) (zero while off the deck)."""
    xj = layout.joint_positions_m
    xc = np.clip(x, 0, xj[-1])
    i = np.clip(np.searchsorted(xj, xc, side="right") - 1, 0, layout.n_plates - 1)
    xi = (xc - xj[i]) / np.asarray(layout.plate_lengths_m)[i]
    out = np.zeros((x.size, layout.n_plates, 3))
    k = np.arange(x.size)
    out[k, i] = mass_kg * np.column_stack([np.ones_like(xi), xi, xi**2]) * on[:, None]
    return out.reshape(x.size, -1)


def harmonic_series(harmonics, f: float, t: np.ndarray) -> np.ndarray:
    """Σ A_h sin(2π h f t − φ_h) of a code's harmonics ((h, A_h, φ_h), N) at times t."""
    return sum(a * np.sin(2 * np.pi * h * f * t - phi) for h, a, phi in harmonics)


def load_history(case: LoadCase, layout, Ts: float, *, f1_hz: float, mode1_deck=None, zeta1: float = 0.005,
                 deck_width_m: float = 1.0, gravity: float = 9.81, code: CodeOptions = CodeOptions(),
                 loaded_f1_hz=None) -> LoadHistory:
    """Sampled load of a case on the chain ``layout`` under the design ``code``.
    ``mode1_deck(x)`` gives mode 1's vertical deck shape at positions x (the crowd's
    signs and the UK NA's effective span); ``loaded_f1_hz(m_ped)``, mode 1's frequency
    with the people ``m_ped`` standing on the deck: a crowd's default pacing, as the codes
    load at the natural frequency of the occupied bridge (a crowd of TC3 lowers this
    bridge's f₁ by 3.5 %, sixteen times its damping ratio)."""
    n_s = int(round(case.duration_s / Ts))
    t = np.arange(n_s) * Ts
    L = layout.length_m
    nd = layout.n_plates - 1
    F = np.zeros((n_s, nd))
    none = np.zeros((1, 3 * layout.n_plates))
    G = case.pedestrian_mass_kg * gravity
    if case.kind == "free":
        x0 = 0.5 * L if case.position_m is None else case.position_m
        m_ped = none if case.standing_count == 0 else pedestrian_moments(
            layout, [case.pedestrian_mass_kg] * case.standing_count, [x0] * case.standing_count)[None, :]
        return LoadHistory(F, m_ped, {"kind": "free", "initial_mode": case.initial_mode,
                                      "initial_amplitude_m": case.initial_amplitude_m,
                                      "standing_count": case.standing_count, "standing_at_m": x0}, None)
    # jumping in resonance with mode 1 (1.33 Hz, α₁ = 1.8) drives this bridge far past any
    # valid amplitude within seconds; the default is a typical jumping rate instead
    f = case.pacing_hz or {"run": 2 * f1_hz, "jump": DEFAULT_JUMP_HZ}.get(case.kind, f1_hz)
    xs = (np.arange(200) + 0.5) * L / 200
    shape = mode1_deck(xs) if mode1_deck is not None else np.ones_like(xs)
    s_eff = effective_span_m(shape, xs)
    if case.kind in ("walk", "run"):
        pl = person_load(code, case.kind, f, G, zeta=zeta1, effective_span=s_eff)
        v_default = pl.speed_m_per_s if pl.speed_m_per_s is not None else STEP_LENGTH_M[case.kind] * f
        v = v_default if case.speed_m_per_s is None else case.speed_m_per_s
        x0 = (0.0 if v > 0 else 0.5 * L) if case.position_m is None else case.position_m
        x = x0 + v * t
        on = (x >= 0) & (x <= L)
        dyn = harmonic_series(pl.harmonics, f, t)
        rows = layout.interpolation_matrix(np.clip(x, 0, L))  # (n_s, nd)
        F = rows * (dyn * on)[:, None]
        mass = case.pedestrian_mass_kg * pl.persons
        if v > 0:
            m_ped = _moving_moments(layout, mass, x, on)
        else:
            m_ped = pedestrian_moments(layout, [case.pedestrian_mass_kg] * pl.persons, [x0] * pl.persons)[None, :]
        desc = {"kind": case.kind, "pacing_hz": f, "speed_m_per_s": v, "start_m": x0,
                "time_on_deck_s": float(on.sum() * Ts), "weight_N": G, "persons": pl.persons, **pl.description}
        return LoadHistory(F, m_ped, desc, f)
    if case.kind == "jump":
        pl = person_load(code, "jump", f, G, zeta=zeta1, effective_span=s_eff)
        x0 = 0.5 * L if case.position_m is None else case.position_m
        row = layout.interpolation_matrix([x0])[0]
        dyn = case.group_size * harmonic_series(pl.harmonics, f, t)
        F = dyn[:, None] * row[None, :]
        m_ped = pedestrian_moments(layout, [case.pedestrian_mass_kg] * case.group_size, [x0] * case.group_size)[None, :]
        return LoadHistory(F, m_ped, {"kind": "jump", "pacing_hz": f, "group_size": case.group_size, "position_m": x0,
                                      "weight_N": G, **pl.description}, f)
    if case.traffic_class is not None:
        code = replace(code, hivoss_traffic_class=case.traffic_class)
    area = L * deck_width_m
    cl = crowd_load(code, f, area_m2=area, zeta=zeta1, span_m=L, effective_span=s_eff)
    n_int = max(1, int(round(cl.persons)))
    pos = (np.arange(n_int) + 0.5) * L / n_int
    m_ped = pedestrian_moments(layout, [case.pedestrian_mass_kg * cl.persons / n_int] * n_int, list(pos))[None, :]
    if case.pacing_hz is None and loaded_f1_hz is not None:
        f = float(loaded_f1_hz(m_ped[0]))
        cl = crowd_load(code, f, area_m2=area, zeta=zeta1, span_m=L, effective_span=s_eff)
    rows = layout.interpolation_matrix(xs)
    w_vec = (rows * (np.sign(shape) * deck_width_m * L / 200)[:, None]).sum(axis=0)  # N per (N/m²)
    p_t = cl.amplitude_N_per_m2 * np.cos(2 * np.pi * f * t)
    F = p_t[:, None] * w_vec[None, :]
    return LoadHistory(F, m_ped, {"kind": "crowd", "pacing_hz": f, "deck_area_m2": area,
                                  "load_amplitude_N_per_m2": cl.amplitude_N_per_m2, **cl.description}, f)
