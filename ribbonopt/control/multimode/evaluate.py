"""Every structural pole of the multivariable loop in every scenario, by root
continuation, and its exact gradient.

With the channels' gains Λ(z) = diag(−σ_j g_j H_j(z) z^{−d_j}) (the ideal fractional
delay, as :mod:`ribbonopt.control.loop.transfer`; the Lagrange line differs by < 1e-9 at the
bridge's frequencies) and the channels' loop M(z) (:mod:`.bank`), the closed-loop poles
are the roots of

    f(z) = det(zI − A_d) · det(I − Λ(z) M(z)),

the return difference times the open-loop characteristic polynomial, which cancels
M's poles. At zero gain the roots are the open-loop poles, so each structural pole is
followed from there by Newton on log f as every gain grows from 0 to the design's:

    (log f)' = Σ_k 1/(z − λ_k) + tr(R⁻¹ R'),   R = I − Λ M,

only c × c matrices (c channels) however long the delays are. No eigenvector matching
is involved, as in the single loop (:mod:`ribbonopt.control.loop.evaluate`). The first step
leaves the open-loop pole p along its residue: dz/dt = tr(Λ(p) Res_p M) at t = 0.

The gradient follows from the implicit function theorem:
dz/dΛ_jj = (M R⁻¹)_jj / (log f)'.
"""

from __future__ import annotations

import numpy as np

from ribbonopt.control.loop.evaluate import Evaluation
from ribbonopt.control.loop.transfer import filter_log_gradient, loop_at, power
from ribbonopt.control.multimode.bank import ChannelBank
from ribbonopt.control.multimode.structure import MultiModeController

__all__ = ["evaluate_multi", "evaluate_multi_from", "multi_gradient", "to_evaluation"]


def _channel_terms(ctrl: MultiModeController, z):
    """K_j(z) = H_j z^{−d_j} and its z-derivative, stacked on a last channel axis: every
    channel at once, the filters H(s(z)) of :func:`ribbonopt.control.loop.transfer.filter_at`
    (the tests hold the two equal). A channel of another structure is the single loop's
    :func:`~ribbonopt.control.loop.transfer.loop_at` of its parameters."""
    if not ctrl.default_filters:
        parts = [loop_at(ctrl.channel_params(j), z) for j in range(len(ctrl.channels))]
        return np.stack([k for k, _ in parts], -1), np.stack([dk for _, dk in parts], -1)
    Ts = ctrl.sample_time_s
    zc = np.asarray(z, complex)[..., None]
    s = 2 / Ts * (zc - 1) / (zc + 1)
    ds_dz = 4 / Ts / (zc + 1) ** 2
    wh = 2 * np.pi * ctrl.highpass_hz
    ch = ctrl.channels
    wl = 2 * np.pi * np.array([c.lowpass_hz for c in ch])
    vel = np.array([c.variant == "velocity" for c in ch])
    w0 = 2 * np.pi * np.array([c.reference_hz for c in ch])
    d = np.array([c.delay_s for c in ch]) / Ts
    sh, sl = s + wh, s + wl
    H = np.where(vel, wl * s / (sh * sh * sl), wl / w0 * s / (sh * sl))
    dlog = 1 / s - np.where(vel, 2.0, 1.0) / sh - 1 / sl
    zd = power(zc, d)
    K = H * zd
    return K, (H * dlog * ds_dz) * zd - d * K / zc


def _signed_gains(ctrl: MultiModeController) -> np.ndarray:
    return np.array([c.sign * c.gain_Ns_per_m for c in ctrl.channels], float)


class _Loop:
    """(log f)' and the gradient's pieces at poles z (R, M) of rows ``rows``, every gain
    times ``scale`` (scalar or one per row)."""

    def __init__(self, bank: ChannelBank, ctrl: MultiModeController, z: np.ndarray, scale=1.0, rows=None):
        r = slice(None) if rows is None else rows
        c = len(ctrl.channels)
        I_c = np.eye(c)
        K, dK = _channel_terms(ctrl, z)
        sg = np.asarray(scale, float).reshape(-1, 1, 1) * _signed_gains(ctrl)
        self.K = K
        lam, dlam = -sg * K, -sg * dK
        inv = 1.0 / (z[..., None] - bank.lam[r][:, None, :])  # (R, M, n)
        a, c0 = bank.a[r], bank.c0[r][:, None]
        zz = z[..., None, None]
        a2 = a.reshape(a.shape[0], a.shape[1], c * c)
        base = (inv @ a2).reshape(z.shape + (c, c)) - c0 / zz
        dbase = -((inv * inv) @ a2).reshape(z.shape + (c, c)) + c0 / zz**2
        m, jd = bank.exponents(rows)
        if not np.isscalar(m):  # per row (corners of the loop box): (R, 1) → (R, 1, 1, 1)
            m, jd = m[..., None, None], jd[..., None, None]
        zm = zz ** -m
        Q = bank.Q[r][:, None]
        self.M = base * zm + Q * zz ** -jd
        dM = (dbase - m * base / zz) * zm - jd * Q * zz ** (-jd - 1.0)
        R = I_c - lam[..., :, None] * self.M
        dR = -dlam[..., :, None] * self.M - lam[..., :, None] * dM
        # R is singular at a root (that is what a root is): the adjugate instead of the
        # inverse, f'/f = Σ 1/(z − λ_k) + tr(adj R R')/det R multiplied through by det R
        self.adj = _adjugate(R)
        self.det = np.einsum("...ij,...ji->...", R[..., :1, :], self.adj[..., :, :1]) if c > 1 else R[..., 0, 0]
        self.dlog_scaled = self.det * inv.sum(-1) + np.einsum("rmij,rmji->rm", self.adj, dR)  # det R · f'/f

    def newton_step(self) -> np.ndarray:
        return self.det / self.dlog_scaled

    def dz_dlambda(self) -> np.ndarray:
        """(R, M, c): dz/dΛ_jj."""
        return np.diagonal(self.M @ self.adj, axis1=-2, axis2=-1) / self.dlog_scaled[..., None]


def _adjugate(R: np.ndarray) -> np.ndarray:
    """adj R over the last two axes by cofactors (c ≤ 6 channels: c² small determinants),
    finite where R is singular."""
    c = R.shape[-1]
    if c == 1:
        return np.ones_like(R)
    if c == 2:
        return np.stack([np.stack([R[..., 1, 1], -R[..., 0, 1]], -1), np.stack([-R[..., 1, 0], R[..., 0, 0]], -1)], -2)
    if c == 3:  # the cofactors written out: the common case (three target modes), a third of the time
        a = [[R[..., i, j] for j in range(3)] for i in range(3)]
        cof = [[a[(i + 1) % 3][(j + 1) % 3] * a[(i + 2) % 3][(j + 2) % 3]
                - a[(i + 1) % 3][(j + 2) % 3] * a[(i + 2) % 3][(j + 1) % 3] for j in range(3)] for i in range(3)]
        return np.stack([np.stack([cof[j][i] for j in range(3)], -1) for i in range(3)], -2)
    out = np.empty_like(R)
    idx = np.arange(c)
    for i in range(c):
        for j in range(c):
            minor = R[..., idx != j, :][..., :, idx != i]
            out[..., i, j] = (-1) ** (i + j) * np.linalg.det(minor)
    return out


def _leaving_open_loop(bank: ChannelBank, ctrl: MultiModeController, rows) -> np.ndarray:
    """dz/dt at t = 0 (every pole at its open-loop place): tr(Λ(p) Res_p M)."""
    p = bank.structural_z[rows]
    K, _ = _channel_terms(ctrl, p)
    lam = -_signed_gains(ctrl) * K  # (R, M, c)
    idx = bank.struct_index[rows]
    m, _ = bank.exponents(rows)
    res = np.take_along_axis(bank.a[rows], idx[:, :, None, None], axis=1) * (p ** -m)[..., None, None]
    return np.einsum("rmi,rmii->rm", lam, res)


def to_evaluation(z: np.ndarray, Ts: float, converged: np.ndarray) -> Evaluation:
    """An :class:`~ribbonopt.control.loop.evaluate.Evaluation` of sampled poles ``z``: ζ and natural
    frequency (Hz) from s = ln(z)/Ts."""
    s = np.log(z) / Ts
    return Evaluation(z, -s.real / np.abs(s), np.abs(s) / (2 * np.pi), converged)


def _limited(dz, z):
    """The continuation's step limit: a fraction of the distance to the unit circle and of
    the angle (as in the single loop's continuation)."""
    lim = 0.3 * np.abs(1 - np.abs(z)) + 0.02 * np.abs(z.imag) + 1e-12
    a = np.abs(dz)
    return np.where(a > lim, dz / np.maximum(a, 1e-300) * lim, dz), a > lim


def _correct(bank, ctrl, z, t, iters, rows=None):
    """Newton at gain fraction t (scalar or per row); returns (z, last |dz|, whether the
    step limiter acted after the first iteration)."""
    limited_late = np.zeros(z.shape, bool)
    adz = np.full(z.shape, np.inf)
    for it in range(iters):
        dz = _Loop(bank, ctrl, z, t, rows).newton_step()
        dz = np.where(np.isfinite(dz), dz, 0.0)  # at an open-loop pole exactly (a mode no channel sees)
        dz, lim = _limited(dz, z)
        if it > 0:
            limited_late |= lim
        z = z - dz
        adz = np.abs(dz)
        if np.all(adz <= 1e-13 * np.abs(z)):
            break
    return z, adz, limited_late


def evaluate_multi(bank: ChannelBank, ctrl: MultiModeController, steps: int = 6, newton: int = 6,
                   refinements: int = 3) -> Evaluation:
    """Structural poles (S, n_modes) of ``ctrl`` by continuation from zero gain.

    Predictor–corrector in the gain fraction t (every gain times t), with step control
    per scenario: a step is taken again in quarters where a corrector moved far from the
    tangent prediction or the step limiter acted (a jump to a neighbouring root moves
    about one gap between poles), down to 4^−refinements of the first step."""
    S = len(bank)
    with np.errstate(all="ignore"):
        z = bank.structural_z.astype(complex).copy()
        gap = np.minimum(bank.frequency_gap, 2 * np.abs(np.log(z).imag))
        h_max = 1.0 / steps
        h_min = h_max / 4**refinements
        t, h = np.zeros(S), np.full(S, h_max)
        adz = np.zeros(z.shape)
        ok_all = np.ones(z.shape, bool)
        while True:
            act = np.nonzero(t < 1.0 - 1e-12)[0]
            if act.size == 0:
                break
            za, ta, ha = z[act], t[act], h[act]
            tn = np.minimum(1.0, ta + ha)
            tn[1.0 - tn < 1e-9] = 1.0
            first = ta == 0
            slope = np.empty(za.shape, complex)
            if first.any():
                slope[first] = _leaving_open_loop(bank, ctrl, act[first])
            if (~first).any():
                nf = act[~first]
                lp = _Loop(bank, ctrl, za[~first], ta[~first], nf)
                slope[~first] = (lp.dz_dlambda() * (-_signed_gains(ctrl) * lp.K)).sum(-1)
            slope = np.where(np.isfinite(slope), slope, 0.0)  # a pole at its open-loop place exactly
            pred = slope * (tn - ta)[:, None]
            zp = za + pred
            zc, adz_a, late = _correct(bank, ctrl, zp, tn, newton + (4 if np.any(tn == 1.0) else 0), act)
            w_move = np.abs(np.log(zc) - np.log(zp))
            bad = (~np.isfinite(zc) | late | (w_move > 0.05 * gap[act]) | (np.abs(pred) > 0.25 * gap[act] * np.abs(za))
                   | (np.abs(np.abs(zc) - 1) > 0.5))
            retry = bad.any(axis=1) & (ha > h_min * 1.000001)
            h[act[retry]] = ha[retry] / 4
            acc = ~retry
            ia = act[acc]
            ok_all[ia] &= ~bad[acc]
            z[ia], t[ia], adz[ia] = zc[acc], tn[acc], adz_a[acc]
            h[ia] = np.minimum(h_max, 2 * ha[acc])
        conv = ok_all & np.isfinite(z) & (adz <= 1e-9 * np.abs(z))
        return to_evaluation(z, bank.Ts, conv)


def evaluate_multi_from(bank: ChannelBank, ctrl: MultiModeController, z_prev: np.ndarray, newton: int = 8,
                        ctrl_prev: MultiModeController | None = None) -> Evaluation:
    """Newton at ``ctrl`` from the poles of a nearby design, row by row: a scenario whose
    poles do not all converge, or one of which moves more than a quarter of the gap to
    its neighbouring modes (it could have been exchanged for another root), is taken
    along the straight line from ``ctrl_prev`` (the design ``z_prev`` belongs to) in 4,
    then 16 steps held to the same test, and only then continued from zero gain."""
    z_prev = np.asarray(z_prev, complex)
    z, ok = _jump(bank, ctrl, z_prev, newton)
    bad = np.nonzero(~ok)[0]
    if bad.size and ctrl_prev is not None:
        x0, x1 = ctrl_prev.vector(), ctrl.vector()
        for n_steps in (4, 16):
            if not bad.size:
                break
            zb = z_prev[bad]
            alive = np.ones(bad.size, bool)
            for k in range(1, n_steps + 1):
                zk, okk = _jump(bank.subset(bad), ctrl.with_vector(x0 + (x1 - x0) * k / n_steps), zb, newton)
                alive &= okk
                zb = np.where(alive[:, None], zk, zb)
            z[bad[alive]] = zb[alive]
            bad = bad[~alive]
    out = to_evaluation(z, bank.Ts, np.ones(z.shape, bool))
    if bad.size:
        rest = evaluate_multi(bank.subset(bad), ctrl)
        for k in ("z", "zeta", "frequency_hz", "converged"):
            getattr(out, k)[bad] = getattr(rest, k)
    return out


def _jump(bank: ChannelBank, ctrl: MultiModeController, z_prev: np.ndarray, newton: int):
    """Newton at ``ctrl`` from ``z_prev``: (poles, per row whether every pole converged
    without moving a quarter of the gap to its neighbours)."""
    with np.errstate(all="ignore"):
        z, adz, _ = _correct(bank, ctrl, z_prev.copy(), 1.0, newton)
        moved = np.abs(np.log(z) - np.log(z_prev)) > 0.25 * bank.frequency_gap
        ok = (np.isfinite(z) & (adz <= 1e-9 * np.abs(z)) & ~moved).all(axis=1)
    return z, ok


def multi_gradient(bank: ChannelBank, ctrl: MultiModeController, ev: Evaluation):
    """(dz/dθ, dζ/dθ), each (S, n_modes, n_θ) over θ = ctrl.vector() = (g_1 N s/m, τ_1 s,
    f_lp,1 Hz, the further filter values of channel 1, g_2, …): a filter value's column
    from d ln H_j/dθ of :func:`~ribbonopt.control.loop.transfer.filter_log_gradient`
    (exact: each stage's closed form)."""
    z = ev.z
    with np.errstate(all="ignore"):
        lp = _Loop(bank, ctrl, z)
        dzl = lp.dz_dlambda()  # (S, M, c)
        Ts = bank.Ts
        cols = []
        dzl = np.where(np.isfinite(dzl), dzl, 0.0)  # a pole at its open-loop place: no channel moves it
        s = 2 / Ts * (z - 1) / (z + 1)
        for j, c in enumerate(ctrl.channels):
            K = lp.K[..., j]
            sg = c.sign
            dlam = [-sg * K, sg * c.gain_Ns_per_m * K * np.log(z) / Ts]
            p = ctrl.channel_params(j)
            if p.default_filter:
                wl = 2 * np.pi * c.lowpass_hz
                dlam.append(-sg * c.gain_Ns_per_m * K * (1 / wl - 1 / (s + wl)) * 2 * np.pi)
            else:  # the corner, then the further values
                dln = filter_log_gradient(p, z)
                dlam += [-sg * c.gain_Ns_per_m * K * dln[..., k] for k in range(dln.shape[-1])]
            cols += [dzl[..., j] * d for d in dlam]
        dz = np.stack(cols, -1)
    L = np.log(z)
    u, v = L.real, L.imag
    n3 = np.abs(L) ** 3
    dL = dz / z[..., None]
    dzeta = (-(v**2) / n3)[..., None] * dL.real + (u * v / n3)[..., None] * dL.imag
    return dz, dzeta
