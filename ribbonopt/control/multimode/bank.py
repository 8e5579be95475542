"""The sampled multi-input multi-output plants of many scenarios, stacked, as the
multivariable evaluation needs them: reduced to the controller's channels.

Per scenario x_{k+1} = A_d x_k + G₀ u_{k−m} + G₁ u_{k−m−1}, y_k = C x_k + D u_{k−j}
(:mod:`ribbonopt.control.plant.sampled`; j = m + 1 when the loop delay has a fractional part).
With the channels' modal filter W and force distribution B the loop sees the c × c
transfer matrix from the channels' outputs to their inputs,

    M(z) = W C (zI − A_d)⁻¹ (G₀ B z^{−m} + G₁ B z^{−m−1}) + W D B z^{−j}
         = z^{−m} (Σ_k a_k / (z − λ_k) − c₀ / z) + Q z^{−j},

kept as poles λ_k of A_d and c × c residues (a_k = A0_k + A1_k / λ_k, c₀ = Σ A1_k / λ_k
from the partial fractions of (A0_k + A1_k z⁻¹)/(z − λ_k)), so M and M' cost O(n c²)
at any point. The state matrices are kept too, for the full-eigenvalue check.

A row at a corner of the declared loop box (k whole samples more loop delay, the
actuators' gain times γ; control/plant/uncertainty.py) is the same plant with M times
γ z^{−k}: exact, its residues scaled and its delay exponents moved by k
(:meth:`ChannelBank.at_corners`). The state matrices stay the nominal plant's: the
full-eigenvalue check closes them with the shifted controller instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ribbonopt.control.loop.evaluate import frequency_gap
from ribbonopt.control.plant.sampled import SampledPlant

__all__ = ["ChannelBank", "channel_bank"]


@dataclass(frozen=True)
class ChannelBank:
    """The plants of many scenarios reduced to the controller's c channels (M(z) of the module
    docstring): state matrices, the poles λ of A_d and c × c residues, scenario on the first axis."""

    Ad: np.ndarray  # (S, n, n)
    Gb0: np.ndarray  # (S, n, c)
    Gb1: np.ndarray  # (S, n, c)
    Cw: np.ndarray  # (S, c, n)
    Q: np.ndarray  # (S, c, c)
    m: int
    j_d: int  # the output's feedthrough sees u_{k − j_d}
    Ts: float
    structural_z: np.ndarray  # (S, n_modes) open-loop structural poles, by frequency
    lam: np.ndarray  # (S, n) eigenvalues of A_d
    a: np.ndarray  # (S, n, c, c) residues
    c0: np.ndarray  # (S, c, c)
    struct_index: np.ndarray  # (S, n_modes): which λ each structural pole is
    #: per row, whole samples of loop delay beyond m (a corner of the loop box); None: all zero
    shift: np.ndarray | None = None

    @property
    def delay_shift(self) -> np.ndarray:
        """(S,) whole samples of loop delay beyond ``m`` per row (zeros when none is set)."""
        return np.zeros(len(self), int) if self.shift is None else self.shift

    def exponents(self, rows=None):
        """(m, j_d) of rows ``rows`` (all by default): scalars without a shift, else per row
        as (R, 1) arrays, to broadcast against poles (R, M)."""
        if self.shift is None:
            return self.m, self.j_d
        k = self.shift if rows is None else self.shift[rows]
        return (self.m + k)[:, None], (self.j_d + k)[:, None]

    def at_corners(self, rows, shifts, gains) -> "ChannelBank":
        """Rows ``rows`` again with ``shifts`` more samples of loop delay and the actuators'
        gain times ``gains`` (one each per new row)."""
        r = np.asarray(rows, int)
        g = np.asarray(gains, float)
        g3, g4 = g[:, None, None], g[:, None, None, None]
        return ChannelBank(self.Ad[r], self.Gb0[r] * g3, self.Gb1[r] * g3, self.Cw[r], self.Q[r] * g3, self.m,
                           self.j_d, self.Ts, self.structural_z[r], self.lam[r], self.a[r] * g4, self.c0[r] * g3,
                           self.struct_index[r], self.delay_shift[r] + np.asarray(shifts, int))

    def __len__(self) -> int:
        return self.Ad.shape[0]

    def subset(self, rows) -> "ChannelBank":
        """The scenarios ``rows`` (indices) as a bank of their own."""
        r = np.asarray(rows, int)
        return ChannelBank(self.Ad[r], self.Gb0[r], self.Gb1[r], self.Cw[r], self.Q[r], self.m, self.j_d, self.Ts,
                           self.structural_z[r], self.lam[r], self.a[r], self.c0[r], self.struct_index[r],
                           None if self.shift is None else self.shift[r])

    def concat(self, other: "ChannelBank") -> "ChannelBank":
        """This bank's scenarios, then ``other``'s.

        Raises
        ------
        ValueError
            If the two are not the same loop (input or feedthrough delay, sample time or state
            size differ).
        """
        if (other.m, other.j_d, other.Ts) != (self.m, self.j_d, self.Ts) or other.Ad.shape[1:] != self.Ad.shape[1:]:
            raise ValueError("banks of different loops cannot be joined")
        cat = lambda k: np.concatenate([getattr(self, k), getattr(other, k)])  # noqa: E731
        shift = None if self.shift is None and other.shift is None else \
            np.concatenate([self.delay_shift, other.delay_shift])
        return ChannelBank(cat("Ad"), cat("Gb0"), cat("Gb1"), cat("Cw"), cat("Q"), self.m, self.j_d, self.Ts,
                           cat("structural_z"), cat("lam"), cat("a"), cat("c0"), cat("struct_index"), shift)

    @cached_property
    def frequency_gap(self) -> np.ndarray:
        """Per mode, the distance in ω·Ts to the nearest neighbouring mode, (S, n_modes)."""
        return frequency_gap(self.structural_z)


def channel_bank(sampled: list[SampledPlant] | tuple[SampledPlant, ...], W: np.ndarray, B: np.ndarray,
                 corners=None) -> ChannelBank:
    """``W`` channels × sensors, ``B`` pairs × channels; ``corners`` (per plant (extra delay
    samples, gain factor), as :attr:`ScenarioPlants.corners`) puts each row at its corner."""
    sp0 = sampled[0]
    m = sp0.m
    frac = sp0.cont.delay_s / sp0.Ts - m > 1e-12
    if any(s.m != m or (s.cont.delay_s / s.Ts - s.m > 1e-12) != frac or s.Ad.shape != sp0.Ad.shape for s in sampled):
        raise ValueError("every scenario's plant must have the same loop delay and size")
    Ad = np.array([s.Ad for s in sampled])
    Gb0, Gb1 = np.array([s.G0 @ B for s in sampled]), np.array([s.G1 @ B for s in sampled])
    Cw = np.array([W @ s.C for s in sampled])
    zs = np.array([np.exp(s.cont.open_loop_poles * s.Ts) for s in sampled])
    lam, V = np.linalg.eig(Ad)
    Vi = np.linalg.inv(V)
    Cv = Cw @ V  # (S, c, n)
    V0, V1 = Vi @ Gb0, Vi @ Gb1  # (S, n, c)
    A1 = np.einsum("sik,skj->skij", Cv, V1)
    a = np.einsum("sik,skj->skij", Cv, V0) + A1 / lam[:, :, None, None]  # A_d = e^{A Ts}: λ ≠ 0
    c0 = (A1 / lam[:, :, None, None]).sum(axis=1)
    idx = np.abs(zs[:, :, None] - lam[:, None, :]).argmin(axis=2)
    bank = ChannelBank(Ad, Gb0, Gb1, Cw, np.array([W @ s.D @ B for s in sampled]), m, m + 1 if frac else m, sp0.Ts,
                       zs, lam, a, c0, idx)
    if corners is None:
        return bank
    c = np.asarray(corners, float).reshape(-1, 2)
    if np.all(c[:, 0] == 0) and np.all(c[:, 1] == 1):
        return bank
    return bank.at_corners(np.arange(len(bank)), c[:, 0].astype(int), c[:, 1])
