"""A tuning result is re-verified before it becomes firmware, not trusted.

1. **Content, exactly typed** (:meth:`ribbonopt.control.controller.TunedController.checked_design`):
   numbers are numbers, 0 < high-pass < low-pass < Nyquist, gain, delay and low-pass
   inside the problem's ``[tuning]`` bounds, the sample time the problem's, the sign ±1,
   the reference frequency the tuner's or the target modes the problem's, every design
   scenario on the deck.
2. **The closed loop again, from the numbers that will be written:** the runtime
   configuration (every channel's modal-filter row, Tustin filter coefficients, Lagrange
   delay taps, the gain matrix) is closed around the sampled plant of every design row
   the tuning records (all sensors and pairs, the recorded force-loop model, the row's
   uncertainty corner and plant variant), and each loop must be stable and each checked
   mode's ζ equal the record within 1 % (one channel: ζ₁; several: every target mode's ζ,
   the closed-loop pole nearest the recorded one, or in a file without the poles'
   frequencies the one whose eigenvector matches the mode's shape best, one to one). A
   one-character edit that flips the feedback sign, a gain pasted from elsewhere, or a
   defect between the tuner's parameters and the runtime numbers fails here with exit 2.
"""

from __future__ import annotations

import numpy as np

from ribbonopt.control.controller import Controller, DesignRecord, TunedController
from ribbonopt.errors import ProblemError
from ribbonopt.problem.schema import Problem

__all__ = ["reverify", "load_verified_controller", "verified_choice", "REVERIFY_TOLERANCE"]

#: ζ of the rebuilt loop against the tuning's record, relative.
REVERIFY_TOLERANCE = 0.01


def _where(scenario) -> str:
    return "the empty deck" if not scenario.masses_kg else f"scenario {scenario.name!r}"


def _unstable(where: str, rho: float, source: str, key: str) -> ProblemError:
    return ProblemError(f"the exported loop would be unstable on {where} (spectral radius {rho:.6f}): the tuning "
                        "does not describe a stable design", file=source, key=key)


def _differs(label: str, zeta: float, recorded: float, where: str, source: str, key: str) -> ProblemError:
    return ProblemError(f"re-verification: the exported loop gives {label} = {100 * zeta:.4g} % on {where}, the tuning records {100 * recorded:.4g} % (allowed "
                        f"{100 * REVERIFY_TOLERANCE:g} %): the file was changed or is not this design",
                        file=source, key=key)


def reverify(problem: Problem, record: DesignRecord, controller: Controller, progress=None) -> dict:
    """Close every design row's sampled plant with the controller exactly as it will be
    written (:func:`~ribbonopt.codegen.config.runtime_config`); ProblemError when a loop
    is unstable or a checked mode's ζ differs from the record by more than 1 %.
    ``progress(done, total)`` is called after each row."""
    from ribbonopt.codegen.config import runtime_config
    from ribbonopt.control.plant.sampled import continuous_plant, sample_plant
    from ribbonopt.model.analysis import analyse_model, build_chain

    cfg = runtime_config(problem, controller)
    chain = build_chain(problem)
    # one channel damping mode 1: ζ₁ at each row's corner; target modes: each mode's ζ by its shape
    one = len(controller.channels) == 1 and record.checked_modes == (1,)
    check = _one_channel(problem, controller, cfg) if one else _by_mode_shape(problem, controller, record, cfg)
    checked = []
    for row in record.rows:
        v = row.variant
        # a row on another plant (a vertex of the declared box of plants): that plant, rebuilt
        res = analyse_model(problem, row.scenario, chain=chain, p=None if v.nominal else v.parameters(problem.bridge))
        plant = sample_plant(continuous_plant(res, record.force_loop if v.nominal else v.loop(record.force_loop)),
                             cfg.sample_time_s)
        checked.append(check(plant, row))
        if progress is not None:
            progress(len(checked), len(record.rows))
    return {"scenarios": checked}


def _one_channel(problem, controller: Controller, cfg):
    """ζ₁ of the runtime loop, at the row's uncertainty corner (its loop shifted, as the tuner did)."""
    from ribbonopt.codegen.config import runtime_config
    from ribbonopt.codegen.runtime_loop import runtime_loop_poles
    from ribbonopt.control.checks.certify import at_corner

    def check(plant, row) -> dict:
        k, g = row.corner
        c = cfg if (k, g) == (0, 1.0) else runtime_config(problem, controller.with_params(
            at_corner(controller.params, k, g)))
        poles = runtime_loop_poles(plant, c)
        where, recorded = _where(row.scenario), row.zeta[0]
        if not poles.spectral_radius < 1:
            raise _unstable(where, poles.spectral_radius, controller.source, "gain_Ns_per_m")
        if abs(poles.zeta1 - recorded) > REVERIFY_TOLERANCE * abs(recorded):
            raise _differs("ζ₁", poles.zeta1, recorded, where, controller.source, row.key)
        return {"scenario": row.scenario.name, "zeta1": poles.zeta1, "recorded_zeta1": recorded,
                "spectral_radius": poles.spectral_radius}

    return check


def _by_mode_shape(problem, controller: Controller, record: DesignRecord, cfg):
    """Every target mode's ζ: the closed-loop pole nearest the one the tuning recorded (its ζ and
    frequency), or where the file has no frequencies the poles matched to the modes by their
    shapes (MAC), one to one; a row at a corner of the loop box closed by every channel there."""
    import dataclasses

    from scipy.optimize import linear_sum_assignment

    from ribbonopt.codegen.config import runtime_config
    from ribbonopt.codegen.runtime_loop import runtime_controller_ss
    from ribbonopt.control.checks.certify import at_corner
    from ribbonopt.control.loop.closed_loop import close_loop, damping_of, z_to_s

    by_corner = {(0, 1.0): runtime_controller_ss(cfg)}
    modes = [m - 1 for m in record.checked_modes]

    def at(corner):
        if corner not in by_corner:
            k, g = corner
            shifted = dataclasses.replace(controller, channels=tuple(
                dataclasses.replace(c, params=at_corner(c.params, k, g)) for c in controller.channels))
            by_corner[corner] = runtime_controller_ss(runtime_config(problem, shifted))
        return by_corner[corner]

    def check(plant, row) -> dict:
        cl = close_loop(plant, at(row.corner), np.eye(cfg.n_sensors))
        lam, V = np.linalg.eig(cl.A)
        rho = float(np.abs(lam).max())
        where = _where(row.scenario)
        if not rho < 1:
            raise _unstable(where, rho, controller.source, "controller.channels")
        nb = plant.cont.n_bridge
        Phi, Vb = plant.cont.modal_basis, V[:nb]
        with np.errstate(all="ignore"):  # delay-line eigenvectors have no bridge part
            mac = np.abs(Phi.conj().T @ Vb) ** 2 / np.outer(np.sum(np.abs(Phi) ** 2, axis=0),
                                                          np.sum(np.abs(Vb) ** 2, axis=0))
        mac = np.nan_to_num(mac)
        mac[:, lam.imag <= 0] = -1.0
        r, c = linear_sum_assignment(-mac)
        zeta = damping_of(z_to_s(lam[c[np.argsort(r)]], plant.Ts))
        if row.frequency_hz is not None:
            # the recorded pole by its place: a strongly damped target mode and a filter pole
            # can share its shape (set-up B's mode 3 at 35 % beside a Butterworth pole at 27 %,
            # MAC 0.76 and 0.84), and the shape alone then names the wrong one
            zeta = zeta.copy()
            s_all = z_to_s(lam, plant.Ts)
            for m in modes:
                w = 2 * np.pi * row.frequency_hz[m]
                s_rec = w * (-row.zeta[m] + 1j * np.sqrt(max(0.0, 1 - row.zeta[m] ** 2)))
                zeta[m] = damping_of(s_all[np.argmin(np.abs(s_all - s_rec))])
        for m in modes:
            if abs(zeta[m] - row.zeta[m]) > REVERIFY_TOLERANCE * abs(row.zeta[m]):
                raise _differs(f"ζ{m + 1}", zeta[m], row.zeta[m], where, controller.source, row.key)
        return {"scenario": row.scenario.name, "zeta_target_modes": [float(zeta[m]) for m in modes],
                "spectral_radius": rho}

    return check


def load_verified_controller(problem: Problem, path, progress=None):
    """(Controller, SHA-256 of the file) of a tuning file for ``problem``: read through its
    one reader, tuned for this problem, its content checked and every recorded design row
    re-verified (``progress(done, total)``)."""
    from ribbonopt.control.controller import read_tuned_controller

    tc, sha = read_tuned_controller(path)
    return verified_choice(problem, tc, progress), sha


def verified_choice(problem: Problem, tc: TunedController, progress=None) -> Controller:
    """The Controller of a TunedController on ``problem``, after the hash, the content and
    every recorded design row are checked."""
    tc.check_problem(problem)
    controller = tc.choice(problem)
    reverify(problem, tc.checked_design(problem), controller, progress=progress)
    return controller
