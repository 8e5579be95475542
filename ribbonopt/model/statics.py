"""The plate chain's static quantities in closed form, with numpy: ∂V/∂q, K = ∂²V/∂q², the
mass matrix at rest, the handrail's tendon lengths and their Jacobian.

The same physics as the symbolic model (:mod:`ribbonopt.model.chain`), written with the
chain's structure in view: every plate's angle, sine, cosine and shortening depends on
its own height difference Δz_i alone, a handrail member on the one or two plates its
posts stand on, and the horizontal joint motion on the cumulative shortening. So ∂V/∂Δz
is a vector of per-plate terms, ∂²V/∂Δz² tridiagonal plus the bearings' rank-one term,
and nothing needs a symbolic build: the sag, the linear model and the modes of a chain
take milliseconds for any N, where building the CasADi Functions takes longer than all
of them (the Functions are built on first use, for the simulator). Held to the symbolic
model at 1e-12 by tests/test_model_statics.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ribbonopt.geometry.layout import ChainLayout
from ribbonopt.geometry.tendons import tendon_members

__all__ = ["ChainStatics", "chain_statics"]


@dataclass(frozen=True)
class _PlateTerms:
    """Per plate, as functions of its height difference Δz: value, d/dΔz, d²/dΔz²."""

    s: tuple[np.ndarray, np.ndarray, np.ndarray]  # sine of the plate angle
    c: tuple[np.ndarray, np.ndarray, np.ndarray]  # cosine
    theta: tuple[np.ndarray, np.ndarray, np.ndarray]
    short: tuple[np.ndarray, np.ndarray, np.ndarray]  # horizontal shortening L (1 - cos θ)


def _plate_terms(dz: np.ndarray, L: np.ndarray, geometry: str) -> _PlateTerms:
    zero = np.zeros_like(dz)
    s = dz / L
    if geometry == "exact":
        c = np.sqrt(1 - s**2)
        c3 = c**3
        return _PlateTerms((s, 1 / L, zero), (c, -s / (c * L), -1 / (c3 * L**2)),
                           (np.arcsin(s), 1 / (c * L), s / (c3 * L**2)), (L * (1 - c), s / c, 1 / (c3 * L)))
    # the paper's small angles: θ = Δz/L, cos θ = 1 - θ²/2
    return _PlateTerms((s, 1 / L, zero), (1 - s**2 / 2, -s / L, -1 / L**2), (s, 1 / L, zero),
                       (L * s**2 / 2, s, 1 / L))


def _to_q(v_dz: np.ndarray) -> np.ndarray:
    """∂/∂q of a function of Δz = D q (z = [0, q, 0]) along the last axis: v_j - v_{j+1}."""
    return v_dz[..., :-1] - v_dz[..., 1:]


def _hessian_to_q(H: np.ndarray) -> np.ndarray:
    """Dᵀ H D for the difference map Δz = D q."""
    return H[:-1, :-1] - H[1:, :-1] - H[:-1, 1:] + H[1:, 1:]


@dataclass(frozen=True)
class ChainStatics:
    """A chain's static model, from its specs alone (see :func:`chain_statics`)."""

    L: np.ndarray  # plate lengths (m), (N,)
    plate_masses_kg: np.ndarray
    plate_inertias_kgm2: np.ndarray
    gravity_m_per_s2: float
    geometry: str
    handrail_height_m: float
    n_railing: bool  # railing springs present (N > 2)
    member_plates: np.ndarray  # (n_members, 2): the plates of a member's two posts
    member_fractions: np.ndarray  # (n_members, 2): the posts' fractions along them
    member_dx0_m: np.ndarray  # (n_members,): horizontal span of the straight chain
    tendon_incidence: np.ndarray  # (n_actuators, n_members): 1 where a tendon runs

    @property
    def n_plates(self) -> int:
        return self.L.size

    def _terms(self, q: np.ndarray) -> tuple[np.ndarray, _PlateTerms]:
        dz = np.diff(np.concatenate([[0.0], np.asarray(q, float).ravel(), [0.0]]))
        return dz, _plate_terms(dz, self.L, self.geometry)

    def shortening_m(self, q: np.ndarray) -> float:
        return float(np.sum(self._terms(q)[1].short[0]))

    def horizontal_force_N(self, q: np.ndarray, p: np.ndarray) -> float:
        return float(p[0] + p[1] * self.shortening_m(q) / 2)

    @cached_property
    def _member_constants(self):
        """The members' fixed factors: (fa − across, across − fa, −fb) with across = 1 where
        the two posts stand on neighbouring plates (the same values each Newton step)."""
        i, j = self.member_plates[:, 0], self.member_plates[:, 1]
        fa, fb = self.member_fractions[:, 0], self.member_fractions[:, 1]
        across = (j != i).astype(float)
        out = fa - across, across - fa, -fb
        for a in out:
            a.setflags(write=False)  # shared by every call
        return out

    @cached_property
    def _rail_coupling(self) -> np.ndarray:
        """EᵀE of the railing's angle differences, (N, N)."""
        N = self.n_plates
        EtE = 2 * np.eye(N) - np.eye(N, k=1) - np.eye(N, k=-1)
        EtE[0, 0] = EtE[-1, -1] = 1.0
        EtE.setflags(write=False)  # shared by every call
        return EtE

    def _members(self, dz: np.ndarray, pt: _PlateTerms):
        """Each member's length, its gradient (n_m, 2) and Hessian (n_m, 2, 2) in its two
        plates' Δz (the two may be one plate: a caller adds the entries up)."""
        i, j = self.member_plates[:, 0], self.member_plates[:, 1]
        fb = self.member_fractions[:, 1]
        fa_across, across_fa, minus_fb = self._member_constants
        h = self.handrail_height_m
        sh, s, c = pt.short, pt.s, pt.c
        # post top: x = x0 + X_i - f short_i - h s_i, z = z_i + f Δz_i + h c_i, X_{i+1} = X_i - short_i
        dx = self.member_dx0_m + fa_across * sh[0][i] + h * s[0][i] - fb * sh[0][j] - h * s[0][j]
        dzm = across_fa * dz[i] - h * c[0][i] + fb * dz[j] + h * c[0][j]
        # columns filled in place (np.stack's overhead was a fifth of a Newton step here)
        gx, hx, gz, hz = (np.empty((i.size, 2)) for _ in range(4))
        gx[:, 0], gx[:, 1] = fa_across * sh[1][i] + h * s[1][i], minus_fb * sh[1][j] - h * s[1][j]
        hx[:, 0], hx[:, 1] = fa_across * sh[2][i] + h * s[2][i], minus_fb * sh[2][j] - h * s[2][j]
        gz[:, 0], gz[:, 1] = across_fa - h * c[1][i], fb + h * c[1][j]
        hz[:, 0], hz[:, 1] = -h * c[2][i], h * c[2][j]
        ell = np.sqrt(dx**2 + dzm**2)
        g = (dx[:, None] * gx + dzm[:, None] * gz) / ell[:, None]
        H = (np.einsum("ma,mb->mab", gx, gx) + np.einsum("ma,mb->mab", gz, gz)
             - np.einsum("ma,mb->mab", g, g)) / ell[:, None, None]
        diag = (dx[:, None] * hx + dzm[:, None] * hz) / ell[:, None]
        H[:, 0, 0] += diag[:, 0]
        H[:, 1, 1] += diag[:, 1]
        return ell, g, H

    def _member_gradient_dz(self, g: np.ndarray) -> np.ndarray:
        """Members' gradients scattered into the plates' Δz, (n_m, N)."""
        G = np.zeros((g.shape[0], self.n_plates))
        rows = np.arange(g.shape[0])
        np.add.at(G, (rows, self.member_plates[:, 0]), g[:, 0])
        np.add.at(G, (rows, self.member_plates[:, 1]), g[:, 1])
        return G

    def handrail_length_m(self, q: np.ndarray) -> np.ndarray:
        """Each actuator's tendon length (m), (n_actuators,)."""
        if self.tendon_incidence.shape[0] == 0:
            return np.zeros(0)
        return self.tendon_incidence @ self._members(*self._terms(q))[0]

    def handrail_jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂l/∂q, (n_actuators, N-1)."""
        if self.tendon_incidence.shape[0] == 0:
            return np.zeros((0, self.n_plates - 1))
        _, g, _ = self._members(*self._terms(q))
        return _to_q(self.tendon_incidence @ self._member_gradient_dz(g))

    def gradient_and_stiffness(self, q: np.ndarray, u: np.ndarray, p: np.ndarray, m_ped: np.ndarray):
        """∂V/∂q (N-1,) and K = ∂²V/∂q² (N-1, N-1) of the total potential with constant
        actuator tensions ``u``: bearings, railing springs, gravity, tendons."""
        prestress, k_bearing, mass_scale, k_rail = (float(v) for v in np.asarray(p, float))
        N = self.n_plates
        dz, pt = self._terms(q)
        sh = pt.short
        delta = float(np.sum(sh[0]))
        H_bear = prestress + k_bearing * delta / 2
        g_dz = H_bear * sh[1]
        H_dz = np.diag(H_bear * sh[2]) + (k_bearing / 2) * np.outer(sh[1], sh[1])
        if self.n_railing:
            th = pt.theta
            d = np.diff(th[0])
            Ed = np.concatenate([[0.0], d]) - np.concatenate([d, [0.0]])  # ∂/∂θ of ½ Σ (θ_{i+1} - θ_i)²
            g_dz = g_dz + k_rail * th[1] * Ed
            H_dz = H_dz + k_rail * (th[1][:, None] * self._rail_coupling * th[1][None, :] + np.diag(th[2] * Ed))
        u = np.asarray(u, float).ravel()
        if u.size:
            _, g, H = self._members(dz, pt)
            w = u @ self.tendon_incidence  # each member's tension
            g_dz = g_dz + w @ self._member_gradient_dz(g)
            a, b = self.member_plates[:, 0], self.member_plates[:, 1]
            wH = w[:, None, None] * H
            for (r, rr), (c, cc) in (((a, 0), (a, 0)), ((a, 0), (b, 1)), ((b, 1), (a, 0)), ((b, 1), (b, 1))):
                np.add.at(H_dz, (r, c), wH[:, rr, cc])
        # gravity is linear in the joint heights z = [0, q, 0]
        m = mass_scale * self.plate_masses_kg
        mp = np.asarray(m_ped, float).reshape(N, 3)
        gz = np.zeros(N + 1)
        gz[:-1] += m / 2 + mp[:, 0] - mp[:, 1]
        gz[1:] += m / 2 + mp[:, 1]
        grad = _to_q(g_dz) + self.gravity_m_per_s2 * gz[1:-1]
        return grad, _hessian_to_q(H_dz)

    def mass_matrix(self, q: np.ndarray, p: np.ndarray, m_ped: np.ndarray) -> np.ndarray:
        """M(q) = M_zz + J_xᵀ M_j J_x + J_θᵀ diag(I) J_θ (kg), (N-1, N-1)."""
        N = self.n_plates
        mass_scale = float(np.asarray(p, float)[2])
        _, pt = self._terms(q)
        mp = np.asarray(m_ped, float).reshape(N, 3)
        m0, m1, m2 = mp[:, 0], mp[:, 1], mp[:, 2]
        m = mass_scale * self.plate_masses_kg
        Mj = np.zeros((N + 1, N + 1))
        k = np.arange(N)
        Mj[k, k] += m / 4 + (m0 - 2 * m1 + m2)
        Mj[k + 1, k + 1] += m / 4 + m2
        Mj[k, k + 1] += m / 4 + (m1 - m2)
        Mj[k + 1, k] += m / 4 + (m1 - m2)
        # X_j = Δ/2 - Σ_{i<j} short_i: ∂X_j/∂Δz_i = short'_i (1/2 - [i < j])
        below = np.arange(N)[None, :] < np.arange(N + 1)[:, None]
        Jx = _to_q((0.5 - below) * pt.short[1][None, :])
        Jt = _to_q(np.diag(pt.theta[1]))
        I = mass_scale * self.plate_inertias_kgm2
        return Mj[1:-1, 1:-1] + Jx.T @ Mj @ Jx + Jt.T @ (I[:, None] * Jt)


def chain_statics(layout: ChainLayout, bridge, handrail, actuators) -> ChainStatics:
    """The static model of a chain built from these specs (as :func:`~ribbonopt.model.chain.plate_chain`)."""
    L = np.asarray(layout.plate_lengths_m, float)
    N = L.size
    fr = tuple(handrail.post_fractions)
    plates = np.repeat(np.arange(N), len(fr))
    fracs = np.tile(np.asarray(fr, float), N)
    post_x0 = layout.post_positions_m(fr)
    inc = np.zeros((len(actuators), max(len(post_x0) - 1, 0)))
    for a, act in enumerate(actuators):
        inc[a, list(tendon_members(post_x0, act, layout.length_m))] = 1.0
    return ChainStatics(
        L=L, plate_masses_kg=np.asarray(bridge.plate_masses_kg, float),
        plate_inertias_kgm2=np.asarray(bridge.plate_inertias_kgm2, float), gravity_m_per_s2=float(bridge.gravity_m_per_s2),
        geometry=bridge.geometry, handrail_height_m=float(handrail.height_m), n_railing=N > 2,
        member_plates=np.stack([plates[:-1], plates[1:]], axis=1), member_fractions=np.stack([fracs[:-1], fracs[1:]], axis=1),
        member_dx0_m=np.diff(post_x0), tendon_incidence=inc)
