"""The KYP LMI of the saturation certificate decided without an SDP solver (issue 39).

The LMI (:class:`ribbonopt.control.checks.certify._KypLmi`) asks for P with

    P ⪰ ε I,   M(P) = [[AᵀPA − P, AᵀPB + Cᵀ], [BᵀPA + C, BᵀPB − 2/k]] ⪯ −ε I.

Both of its answers have a short, checkable proof, and both are found here in
milliseconds where Clarabel's interior point took 9–28 s per solve on set-up A's
31-state loop (a dense 1024 × 496 constraint matrix):

* **feasible**: P itself. By the Schur complement, M(P) ≺ 0 when 2/k − BᵀPB > 0 and
  AᵀPA − P + (AᵀPB + Cᵀ)(2/k − BᵀPB)⁻¹(BᵀPA + C) = −q I, a discrete Riccati equation
  (``scipy.linalg.solve_discrete_are`` with X = −P, S = −Cᵀ, R = 2/k, Q = −q I). Its
  stabilising solution is then *checked*: the eigenvalues of P and of M(P), computed
  from P as the LMI states them, must clear ±ε. The answer stands on that check alone,
  whatever the Riccati solver did.
* **infeasible**: an unstable A, or a frequency. M(P) ≺ 0 holds AᵀPA − P ≺ 0 with P ≻ 0,
  which no A with an eigenvalue on or outside the unit circle admits (Lyapunov); a
  balanced truncation can be so where the loop is not (set-up B's: spectral radius
  1.001, the full loop's 0.99998). And for |z| = 1 and u = (zI − A)⁻¹B, [u; 1]* M(P) [u; 1] =
  2 Re C u − 2/k for every P, so a z with Re G(z) ≥ 1/k, G(z) = C(zI − A)⁻¹B, rules
  every P out. The peaks of Re G on the certificate's frequency grid are refined to
  find one.

When neither is found (a sector at the edge of what the LMI proves), the caller solves
the LMI as before; neither answer here can contradict a correct SDP solution.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

__all__ = ["lmi_holds", "riccati_certificate", "infeasibility_witness", "rules_out_every_p", "KYP_EPS"]

#: the margins the LMI asks for (P ⪰ ε I, M ⪯ −ε I), as the SDP poses them
KYP_EPS = 1e-8
#: Riccati right-hand sides tried: large enough that M clears −ε by a wide margin, small
#: enough not to cost the sector (q |(zI − A)⁻¹B|² is subtracted from the frequency
#: condition, and the light modes make |(zI − A)⁻¹B| large: 1e-4 already failed at 1/k = 2
#: on set-up A, where 1e-6 proves it with M ⪯ −9.9e-7 I)
RICCATI_Q = (1e-6, 1e-7)
#: peaks of Re G on the grid refined for a witness
N_PEAKS = 32
#: a spectral radius this far above 1 is an eigenvalue outside the circle, rounding aside
UNSTABLE_BY = 1e-9


def lmi_matrix(A: np.ndarray, B: np.ndarray, C: np.ndarray, P: np.ndarray, inv_k: float) -> np.ndarray:
    """M(P) of the module's LMI, symmetrised as the SDP poses it."""
    M = np.block([[A.T @ P @ A - P, A.T @ P @ B + C.T], [B.T @ P @ A + C, B.T @ P @ B - 2 * inv_k]])
    return 0.5 * (M + M.T)


def lmi_holds(A: np.ndarray, B: np.ndarray, C: np.ndarray, P: np.ndarray, inv_k: float,
              eps: float = KYP_EPS) -> bool:
    """Does P satisfy the LMI with its margins: P ⪰ ε I and M(P) ⪯ −ε I?"""
    P = 0.5 * (P + P.T)
    if not np.all(np.isfinite(P)):
        return False
    return bool(np.linalg.eigvalsh(P).min() >= eps and np.linalg.eigvalsh(lmi_matrix(A, B, C, P, inv_k)).max() <= -eps)


def riccati_certificate(A: np.ndarray, B: np.ndarray, C: np.ndarray, inv_k: float) -> np.ndarray | None:
    """A P that satisfies the LMI at ``inv_k`` (checked by :func:`lmi_holds`), from the
    stabilising solution of the Riccati equation of the module's docstring; None if none
    of :data:`RICCATI_Q` gives one."""
    n = A.shape[0]
    for q in RICCATI_Q:
        try:
            X = sla.solve_discrete_are(A, B, -q * np.eye(n), np.array([[2 * inv_k]]), s=-C.T)
        except (np.linalg.LinAlgError, ValueError):
            continue
        P = -0.5 * (X + X.T)
        if lmi_holds(A, B, C, P, inv_k):
            return P
    return None


def _response(A: np.ndarray, B: np.ndarray, C: np.ndarray):
    def G(w_rad_per_sample: float) -> complex:
        return complex((C @ np.linalg.solve(np.exp(1j * w_rad_per_sample) * np.eye(len(A)) - A, B))[0, 0])
    return G


def infeasibility_witness(A: np.ndarray, B: np.ndarray, C: np.ndarray, inv_k: float,
                          w_rad_per_sample: np.ndarray) -> float | None:
    """A frequency (rad/sample) where Re C(e^{iω}I − A)⁻¹B ≥ ``inv_k``, which proves the
    LMI infeasible; None if the refined peaks of the grid ``w_rad_per_sample`` show none.
    The search uses the modal form of G; the witness is the direct solve's value."""
    lam, V = np.linalg.eig(A)
    res = (C @ V)[0] * np.linalg.solve(V, B)[:, 0]
    w = np.asarray(w_rad_per_sample, float)
    g = (res[None, :] / (np.exp(1j * w)[:, None] - lam[None, :])).sum(axis=1).real
    inner = np.flatnonzero((g[1:-1] >= g[:-2]) & (g[1:-1] >= g[2:])) + 1
    peaks = np.r_[0, inner, len(w) - 1]
    peaks = peaks[np.argsort(-g[peaks], kind="stable")[:N_PEAKS]]
    G = _response(A, B, C)
    for i in peaks:
        candidates = [float(w[i])]
        lo, hi = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
        if hi > lo:
            r = minimize_scalar(lambda x: -G(x).real, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
            candidates.append(float(r.x))
        for x in candidates:
            if G(x).real >= inv_k:
                return x
    return None


def rules_out_every_p(A: np.ndarray) -> bool:
    """Is A's spectral radius above 1 (by :data:`UNSTABLE_BY`), so that no P satisfies
    the LMI at any 1/k?"""
    return bool(np.max(np.abs(np.linalg.eigvals(A))) >= 1 + UNSTABLE_BY)
