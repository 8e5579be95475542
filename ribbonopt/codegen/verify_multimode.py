"""Re-verification of a multimode tuning (several target modes, control/multimode)
before it becomes firmware, as :mod:`ribbonopt.codegen.verify` does for one loop.

1. **Content:** the sample time is the problem's, the target modes are the problem's,
   every channel's gain, delay and low-pass corner lies in the problem's ``[tuning]``
   bounds, the design record holds a ζ per mode for each design scenario.
2. **The closed loop again, from the numbers that will be written:** the runtime
   configuration (every channel's modal-filter row, Tustin filter, Lagrange taps, the
   gain matrix) is closed around the sampled plant of every recorded design scenario;
   each loop must be stable and every target mode's ζ (the closed-loop pole whose
   eigenvector matches the mode's shape best, one to one) equal the record within 1 %.
"""

from __future__ import annotations

import numpy as np

from ribbonopt.codegen.recorded import (MAX_DESIGN_SCENARIOS, REVERIFY_TOLERANCE, finite_number, recorded_force_loop,
                                        recorded_scenario)
from ribbonopt.errors import ProblemError

__all__ = ["check_multimode_content", "reverify_multimode"]


def check_multimode_content(problem, tuning: dict, mm, source: str) -> None:
    sp = problem.tuning
    Ts = mm.sample_time_s
    if abs(Ts - sp.sample_time_s) > 1e-12:
        raise ProblemError(f"value {Ts!r} s is not the problem's sample time {sp.sample_time_s!r} s", file=source,
                           key="controller.sample_time_s")
    if mm.modes != sp.target_modes:
        raise ProblemError(f"the channels target modes {list(mm.modes)}, the problem's [tuning] target_modes are "
                           f"{list(sp.target_modes)}", file=source, key="controller.channels")
    for j, c in enumerate(mm.channels):
        for key, v, (lo, hi) in (("gain_Ns_per_m", c.gain_Ns_per_m, sp.gain_bounds_Ns_per_m),
                                 ("delay_s", c.delay_s, sp.delay_bounds_s),
                                 ("lowpass_hz", c.lowpass_hz, sp.lowpass_bounds_hz)):
            if not (lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9)):
                raise ProblemError(f"value {v!r} is outside the problem's bounds [{lo:g}, {hi:g}]", file=source,
                                   key=f"controller.channels[{j}].{key}")
    fl = tuning.get("force_loop_model")
    for k in ("a_s", "b_s", "c_s2", "delay_s"):
        finite_number(fl, k, source, "force_loop_model.")
    design, zs = tuning.get("design_scenarios"), tuning.get("zeta_per_scenario")
    if not (isinstance(design, list) and 0 < len(design) <= MAX_DESIGN_SCENARIOS):
        raise ProblemError(f"design_scenarios must be a list of 1 … {MAX_DESIGN_SCENARIOS} scenarios", file=source,
                           key="design_scenarios")
    n_modes = max(mm.modes)
    if not (isinstance(zs, list) and len(zs) == len(design) and all(
            isinstance(r, list) and len(r) >= n_modes and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              for x in r) for r in zs)):
        raise ProblemError(f"zeta_per_scenario must have one row of at least {n_modes} numbers per design scenario",
                           file=source, key="zeta_per_scenario")


def reverify_multimode(problem, tuning: dict, choice, source: str, progress=None) -> dict:
    from scipy.optimize import linear_sum_assignment

    from ribbonopt.codegen.config import runtime_config
    from ribbonopt.codegen.runtime_loop import runtime_controller_ss
    from ribbonopt.control.closed_loop import close_loop, damping_of, z_to_s
    from ribbonopt.control.plant import continuous_plant, sample_plant
    from ribbonopt.model.analysis import analyse_model, build_chain

    loop = recorded_force_loop(tuning, source)
    cfg = runtime_config(problem, choice)
    ctrl = runtime_controller_ss(cfg)
    chain = build_chain(problem)
    modes = [m - 1 for m in choice.multimode.modes]
    L = problem.bridge.length_m
    todo = tuning["design_scenarios"]
    checked = []
    for i, d in enumerate(todo):
        sc = recorded_scenario(d, L, source, f"design_scenarios[{i}]")
        plant = sample_plant(continuous_plant(analyse_model(problem, sc, chain=chain), loop), cfg.sample_time_s)
        cl = close_loop(plant, ctrl, np.eye(cfg.n_sensors))
        lam, V = np.linalg.eig(cl.A)
        rho = float(np.abs(lam).max())
        where = "the empty deck" if not sc.masses_kg else f"scenario {sc.name!r}"
        if not rho < 1:
            raise ProblemError(f"the exported loop would be unstable on {where} (spectral radius {rho:.6f}): the "
                               "tuning does not describe a stable design", file=source, key="controller.channels")
        nb = plant.cont.n_bridge
        Phi, Vb = plant.cont.modal_basis, V[:nb]
        with np.errstate(all="ignore"):  # delay-line eigenvectors have no bridge part
            mac = np.abs(Phi.conj().T @ Vb) ** 2 / np.outer(np.sum(np.abs(Phi) ** 2, axis=0),
                                                          np.sum(np.abs(Vb) ** 2, axis=0))
        mac = np.nan_to_num(mac)
        mac[:, lam.imag <= 0] = -1.0
        r, c = linear_sum_assignment(-mac)
        zeta = damping_of(z_to_s(lam[c[np.argsort(r)]], plant.Ts))
        for m in modes:
            rec = float(tuning["zeta_per_scenario"][i][m])
            if abs(zeta[m] - rec) > REVERIFY_TOLERANCE * abs(rec):
                raise ProblemError(f"re-verification: the exported loop gives ζ{m + 1} = {100 * zeta[m]:.4g} % on "
                                   f"{where}, the tuning records {100 * rec:.4g} % (allowed "
                                   f"{100 * REVERIFY_TOLERANCE:g} %): the file was changed or is not this design",
                                   file=source, key=f"zeta_per_scenario[{i}]")
        checked.append({"scenario": sc.name, "zeta_target_modes": [float(zeta[m]) for m in modes],
                        "spectral_radius": rho})
        if progress is not None:
            progress(len(checked), len(todo))
    return {"scenarios": checked}
