"""The multivariable design checked the independent way: the exact closed loop with the
controller as it runs (Lagrange delay lines, every channel's filter), all its
eigenvalues by LAPACK, against the continuation's structural poles. A row at a corner of
the declared loop box is the nominal plant closed by the shifted controller
(:meth:`~ribbonopt.control.multimode.structure.MultiModeController.shifted`), while the
continuation ran on the shifted plant: two routes to one loop."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ribbonopt.control.loop.closed_loop import close_loop, damping_of, z_to_s
from ribbonopt.control.loop.evaluate import Evaluation
from ribbonopt.control.multimode.structure import MultiModeController

__all__ = ["FullCheck", "full_check"]


@dataclass(frozen=True)
class FullCheck:
    """The full-eigenvalue check's verdict: the largest spectral radius over the scenarios, and
    how far the continuation's structural poles (and their ζ) lie from LAPACK's eigenvalues."""

    scenarios: int
    spectral_radius: float  # the largest over the scenarios; < 1 is stable
    largest_pole_distance: float  # |z_continuation − z_eig|, the largest
    zeta_difference: float  # largest |ζ_continuation − ζ_eig|
    controller_states: int

    @property
    def stable(self) -> bool:
        """Every scenario's closed loop has its eigenvalues inside the unit circle."""
        return self.spectral_radius < 1.0

    def to_json(self) -> dict:
        """The check as the multimode tuning file's ``full_eigenvalue_check`` table."""
        return {"scenarios": self.scenarios, "spectral_radius": self.spectral_radius, "stable": self.stable,
                "largest_pole_distance": self.largest_pole_distance, "zeta_difference": self.zeta_difference,
                "controller_states": self.controller_states}


def full_check(sampled, ctrl: MultiModeController, ev: Evaluation, corners=None) -> FullCheck:
    """Each plant of ``sampled`` closed by ``ctrl`` as it runs (every sensor in), all its eigenvalues
    by LAPACK, matched one-to-one (Hungarian) to the continuation's poles in ``ev``; ``corners``
    (per plant (extra delay samples, gain factor)) closes each by the controller of its corner."""
    ss = ctrl.state_space()
    n_sens = ss[1].shape[1]
    rho, dist, dzeta = 0.0, 0.0, 0.0
    cs = None if corners is None else np.asarray(corners, float).reshape(-1, 2)
    n_states = ss[0].shape[0]
    by_corner = {(0, 1.0): ss}
    for i, sp in enumerate(sampled):
        key = (0, 1.0) if cs is None else (int(cs[i, 0]), float(cs[i, 1]))
        if key not in by_corner:
            by_corner[key] = ctrl.shifted(*key).state_space()
        ss_i = by_corner[key]
        n_states = max(n_states, ss_i[0].shape[0])
        cl = close_loop(sp, ss_i, np.eye(n_sens))
        lam = np.linalg.eigvals(cl.A)
        rho = max(rho, float(np.abs(lam).max()))
        cost = np.abs(ev.z[i][:, None] - lam[None, :])
        r, c = linear_sum_assignment(cost)
        dist = max(dist, float(cost[r, c].max()))
        dzeta = max(dzeta, float(np.abs(damping_of(z_to_s(lam[c], sp.Ts)) - ev.zeta[i][r]).max()))
    return FullCheck(len(sampled), rho, dist, dzeta, int(n_states))
