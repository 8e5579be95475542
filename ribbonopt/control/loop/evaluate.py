"""Fast damping of every structural mode in every scenario, by root continuation.

For one loop, the closed-loop structural poles are the roots of
f(z) = 1/P(z) + σ g K(z), which at g = 0 are exactly the open-loop structural poles
(the poles of P). Each root is followed by Newton from g = 0 to the design gain in a
few steps, so it is the continuation of a structural mode by construction. No
nearest-frequency matching is involved. Modes the loop cannot see (zero residue, e.g.
antisymmetric modes in a symmetric loop) keep their open-loop poles. All scenarios are
evaluated at once (stacked residues). The full-eigenvalue check is in
:mod:`ribbonopt.control.checks.certify`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ribbonopt.control.loop.transfer import ResiduePlant, loop_at, polar, power
from ribbonopt.control.loop.structure import ControllerParams

__all__ = ["Evaluation", "PlantBank", "evaluate", "evaluate_batch", "evaluate_from", "evaluate_near"]


def frequency_gap(structural_z: np.ndarray) -> np.ndarray:
    """Per mode, the distance in ω·Ts to the nearest neighbouring mode, (S, n_modes), of
    open-loop structural poles (S, n_modes) sorted by frequency."""
    w = np.log(structural_z).imag
    gap = np.full(w.shape, np.inf)
    gap[:, :-1] = np.minimum(gap[:, :-1], np.diff(w, axis=1))
    gap[:, 1:] = np.minimum(gap[:, 1:], np.diff(w, axis=1))
    return gap


@dataclass(frozen=True)
class PlantBank:
    """Residue plants of many scenarios stacked: arrays (S, n_poles) and (S, n_modes)."""

    poles: np.ndarray
    r0: np.ndarray
    r1: np.ndarray
    m: int
    Ts: float
    structural_z: np.ndarray
    coupled: np.ndarray
    #: per scenario, whole samples of loop delay beyond the plant's (an uncertainty corner;
    #: may be negative down to −m − the controller's delay); None: all zero
    extra_delay: np.ndarray | None = None
    #: per scenario, True where the row holds floors only (a margin goal's shifted loop,
    #: control/plant/uncertainty.py): mode 1 keeps its floor there, not the objective; None: none
    floor_only: np.ndarray | None = None

    @staticmethod
    def stack(plants: list[ResiduePlant]) -> "PlantBank":
        """Plants whose input delays differ by whole samples (a loop's timing moved across
        a sample boundary) share the smallest; the rest is each row's extra delay."""
        ms = np.array([p.m for p in plants], int)
        m0 = int(ms.min())
        return PlantBank(np.array([p.poles for p in plants]), np.array([p.r0 for p in plants]),
                         np.array([p.r1 for p in plants]), m0, plants[0].Ts,
                         np.array([p.structural_z for p in plants]), np.array([p.coupled for p in plants]),
                         None if np.all(ms == m0) else ms - m0)

    def rebased(self, m: int) -> "PlantBank":
        """The same loops with the shared input delay ``m`` (≤ this bank's), the difference
        moved into every row's extra delay."""
        if m == self.m:
            return self
        return dataclasses.replace(self, m=m, extra_delay=self.delay_shift + (self.m - m))

    @property
    def delay_shift(self) -> np.ndarray:
        """Per row, the whole samples of loop delay beyond the shared ``m`` (zeros when none is set)."""
        return np.zeros(len(self), int) if self.extra_delay is None else self.extra_delay

    @property
    def floor_only_rows(self) -> np.ndarray:
        """(S,) True where a row holds floors only (never the objective)."""
        return np.zeros(len(self), bool) if self.floor_only is None else self.floor_only

    @property
    def objective_rows(self) -> np.ndarray:
        """(S,) True where the objective (ζ₁ ≥ t) holds: every row but the floor-only ones."""
        return ~self.floor_only_rows

    def concat(self, other: "PlantBank") -> "PlantBank":
        """This bank's rows, then ``other``'s; with different shared delays both are rebased to the
        smaller first.

        Raises
        ------
        ValueError
            If the two are not the same loop (pole count or sample time differ).
        """
        if other.poles.shape[1:] != self.poles.shape[1:] or other.Ts != self.Ts:
            raise ValueError("banks of different loops cannot be joined")
        if other.m != self.m:
            m = min(self.m, other.m)
            return self.rebased(m).concat(other.rebased(m))
        extra = None if self.extra_delay is None and other.extra_delay is None else \
            np.concatenate([self.delay_shift, other.delay_shift])
        fo = None if self.floor_only is None and other.floor_only is None else \
            np.concatenate([self.floor_only_rows, other.floor_only_rows])
        return PlantBank(*(np.concatenate([getattr(self, k), getattr(other, k)]) for k in ("poles", "r0", "r1")),
                         self.m, self.Ts, np.concatenate([self.structural_z, other.structural_z]),
                         np.concatenate([self.coupled, other.coupled]), extra, fo)

    @staticmethod
    def concat_all(banks: list["PlantBank"]) -> "PlantBank":
        """Many banks joined at once (:meth:`concat` of each in turn, without its copies)."""
        m = min(b.m for b in banks)
        bs = [b.rebased(m) for b in banks]
        if any(b.poles.shape[1:] != bs[0].poles.shape[1:] or b.Ts != bs[0].Ts for b in bs):
            raise ValueError("banks of different loops cannot be joined")
        extra = None if all(b.extra_delay is None for b in bs) else np.concatenate([b.delay_shift for b in bs])
        fo = None if all(b.floor_only is None for b in bs) else np.concatenate([b.floor_only_rows for b in bs])
        cat = lambda k: np.concatenate([getattr(b, k) for b in bs])  # noqa: E731
        return PlantBank(cat("poles"), cat("r0"), cat("r1"), m, bs[0].Ts, cat("structural_z"), cat("coupled"), extra,
                         fo)

    def at_corners(self, rows, shifts, gains, floor_only=None) -> "PlantBank":
        """Rows ``rows`` again with ``shifts`` more samples of loop delay and the plant's gain
        times ``gains``: exact, as a pure delay multiplies P by z^−k and a gain scales its
        residues. ``floor_only`` (per new row, default none) marks a margin goal's rows."""
        rows = np.asarray(rows, int)
        g = np.asarray(gains, float)[:, None]
        fo = self.floor_only_rows[rows] | (False if floor_only is None else np.asarray(floor_only, bool))
        return PlantBank(self.poles[rows], self.r0[rows] * g, self.r1[rows] * g, self.m, self.Ts,
                         self.structural_z[rows], self.coupled[rows],
                         self.delay_shift[rows] + np.asarray(shifts, int), fo if fo.any() else None)

    def __len__(self) -> int:
        return self.poles.shape[0]

    @property
    def other_modes(self) -> np.ndarray:
        """The coupled modes that are constrained, not optimised: all but mode 1, (S, n_modes)."""
        live = self.coupled.copy()
        live[:, 0] = False
        return live

    @property
    def floor_modes(self) -> np.ndarray:
        """The coupled modes held to a floor, (S, n_modes): the other modes, and mode 1 too
        on the floor-only rows."""
        live = self.other_modes
        live[:, 0] = self.coupled[:, 0] & self.floor_only_rows
        return live

    @cached_property
    def frequency_gap(self) -> np.ndarray:
        """Per mode, the distance in ω·Ts to the nearest neighbouring mode, (S, n_modes)."""
        return frequency_gap(self.structural_z)

    def subset(self, idx) -> "PlantBank":
        """The rows ``idx`` (indices, a mask or a slice) as a bank of their own."""
        return PlantBank(self.poles[idx], self.r0[idx], self.r1[idx], self.m, self.Ts, self.structural_z[idx],
                         self.coupled[idx], None if self.extra_delay is None else self.extra_delay[idx],
                         None if self.floor_only is None else self.floor_only[idx])

    @cached_property
    def _partial_fractions(self):
        # (r0 + r1/z)/(z − p) = a/(z − p) − (r1/p)/z with a = r0 + r1/p: one division per
        # pole instead of three, which is most of the tuner's time (p ≠ 0: A_d = e^{A Ts})
        r1p = self.r1 / self.poles
        m = self.m if self.extra_delay is None else (self.m + self.extra_delay)[:, None]
        return (self.r0 + r1p)[:, None, :], r1p.sum(-1)[:, None], self.poles[:, None, :], m

    def value_and_derivative(self, z, polar_z=None):
        """P(z) and dP/dz for z of shape (..., S, modes); ``polar_z``: :func:`~ribbonopt.control.loop.transfer.polar`
        of ``z``, when the caller has it for the controller's delay too."""
        a, c, pol, m = self._partial_fractions
        inv_den = 1.0 / (z[..., None] - pol)
        t = a * inv_den
        iz = 1.0 / z
        ciz = c * iz
        base = t.sum(-1) - ciz
        dbase = ciz * iz - (t * inv_den).sum(-1)
        if np.isscalar(m) and m == 0:
            return base, dbase
        zm = power(z, m, polar_z)
        return base * zm, (dbase - m * base * iz) * zm


@dataclass(frozen=True)
class Evaluation:
    """The closed-loop structural poles of one design in every scenario, arrays (S, n_modes):
    z (sampled), ζ, natural frequency |s|/2π (Hz), and whether each root's continuation converged."""

    z: np.ndarray  # (n_scenarios, n_modes) closed-loop structural poles
    zeta: np.ndarray
    frequency_hz: np.ndarray
    converged: np.ndarray


def evaluate(bank: PlantBank, params: ControllerParams, steps: int = 6, newton: int = 5) -> Evaluation:
    """Structural poles of one design in every scenario; arrays (S, n_modes)."""
    ev = evaluate_batch(bank, params, [params.gains_Ns_per_m[0]], [params.delay_s], [params.lowpass_hz], steps, newton)
    return Evaluation(ev.z[0], ev.zeta[0], ev.frequency_hz[0], ev.converged[0])


def evaluate_from(bank: PlantBank, params: ControllerParams, z_prev: np.ndarray, newton: int = 8,
                  params_prev: ControllerParams | None = None) -> Evaluation:
    """Newton at ``params`` from the poles ``z_prev`` of a nearby design.

    A pole that does not converge, or that moves more than a quarter of the gap to its
    neighbouring modes (so it could have been exchanged for another root), rejects the
    jump. With ``params_prev`` (the design ``z_prev`` belongs to) the jump is then made
    in 4, then 16 steps along the straight line in (g, τ, f_lp, filter values), each step held to the
    same test; only if that fails too do the poles start again from g = 0.
    """
    with np.errstate(all="ignore"):
        z = _newton_jump(bank, params, z_prev, newton)
        if z is None and params_prev is not None and _same_structure(params, params_prev):
            for n_steps in (4, 16):
                z = z_prev
                for k in range(1, n_steps + 1):
                    z = _newton_jump(bank, _between(params_prev, params, k / n_steps), z, newton)
                    if z is None:
                        break
                if z is not None:
                    break
        if z is None:
            return evaluate(bank, params)
        s = np.log(z) / bank.Ts
        return Evaluation(z, -s.real / np.abs(s), np.abs(s) / (2 * np.pi), np.ones(z.shape, bool))


def _same_structure(a: ControllerParams, b: ControllerParams) -> bool:
    return (a.variant, a.signs, a.highpass_hz, a.sample_time_s, a.reference_hz, a.lowpass_kind,
            [st.kind for st in a.stages]) == \
        (b.variant, b.signs, b.highpass_hz, b.sample_time_s, b.reference_hz, b.lowpass_kind, [st.kind for st in b.stages])


def _between(a: ControllerParams, b: ControllerParams, t: float) -> ControllerParams:
    if not b.default_filter:  # the further filter values along the same line
        b = b.with_filter_values([(1 - t) * x + t * y for x, y in zip(a.filter_values, b.filter_values)])
    return b.with_(gains_Ns_per_m=((1 - t) * a.gains_Ns_per_m[0] + t * b.gains_Ns_per_m[0],),
                   delay_s=(1 - t) * a.delay_s + t * b.delay_s, lowpass_hz=(1 - t) * a.lowpass_hz + t * b.lowpass_hz)


def _newton_jump(bank: PlantBank, params: ControllerParams, z_prev: np.ndarray, newton: int):
    """The poles at ``params`` by Newton from ``z_prev``, or None when the test fails."""
    z, ok = _newton_rows(bank, params, z_prev, newton)
    return z if ok.all() else None


def _newton_rows(bank: PlantBank, params: ControllerParams, z_prev: np.ndarray, newton: int):
    """Newton at ``params`` from ``z_prev``: the poles and, per scenario row, whether every
    live pole converged without moving a quarter of the gap to its neighbours."""
    g = params.gains_Ns_per_m[0] * params.signs[0]
    d = params.delay_s / params.sample_time_s
    z = z_prev.copy()
    live = bank.coupled
    for _ in range(newton):
        pz = polar(z)
        P, dP = bank.value_and_derivative(z, pz)
        K, dK = loop_at(params, z, d, polar_z=pz)
        f = 1 / P + g * K
        dz = np.where(live, f / (-dP / P**2 + g * dK), 0.0)
        z = z - dz
        if np.all(~live | (np.abs(dz) <= 1e-12 * np.abs(z))):
            break
    pz = polar(z)
    P, dP = bank.value_and_derivative(z, pz)
    K, dK = loop_at(params, z, d, polar_z=pz)
    f = 1 / P + g * K
    moved = np.abs(np.log(z) - np.log(z_prev)) > 0.25 * bank.frequency_gap
    ok = ~live | ((np.abs(dz) <= 1e-9 * np.abs(z)) & (np.abs(f) <= 1e-6 * (np.abs(1 / P) + np.abs(g * K))))
    return z, np.all(ok & ~moved & np.isfinite(z), axis=-1)


def evaluate_near(bank: PlantBank, params: ControllerParams, z_near: np.ndarray, newton: int = 8) -> Evaluation:
    """The poles of ``params`` on ``bank`` from ``z_near``, poles of a nearby problem (the
    same design on the nominal rows, before a corner of the loop box moved them), row by
    row: a row whose jump passes :func:`evaluate_from`'s test keeps it, the others (and
    rows with a non-finite ``z_near``) are continued from g = 0 as :func:`evaluate` does."""
    z_near = np.asarray(z_near, complex)
    finite = np.all(np.isfinite(z_near), axis=-1)
    with np.errstate(all="ignore"):
        z, ok = _newton_rows(bank, params, np.where(finite[:, None], z_near, start_poles(bank)), newton)
    ok &= finite
    s = np.log(z) / bank.Ts
    out = {"z": z, "zeta": -s.real / np.abs(s), "frequency_hz": np.abs(s) / (2 * np.pi),
           "converged": np.ones(z.shape, bool)}
    bad = np.nonzero(~ok)[0]
    if bad.size:
        rest = evaluate(bank.subset(bad), params)
        for k, v in out.items():
            v[bad] = getattr(rest, k)
    return Evaluation(**out)


def start_poles(bank: PlantBank) -> np.ndarray:
    """Where the continuation starts at g = 0: the open-loop structural poles, each moved
    by 1e-13 of its modulus towards the origin where it is bit for bit one of the plant's
    poles. There P(z) is infinite and the first Newton step nan, so the pole was lost for
    every design (set-up B's identified bridge at 256 kN and 10.1 MN/m, mode 5: e^{sTs}
    and LAPACK's eigenvalue of A_d came out equal); elsewhere they differ by rounding and
    the start is unchanged."""
    zs = bank.structural_z
    on_a_pole = np.any(zs[..., None] == bank.poles[:, None, :], axis=-1)
    return np.where(on_a_pole, zs * (1 - 1e-13), zs)


def evaluate_batch(bank: PlantBank, params: ControllerParams, gains, delays_s, lowpass_hz, steps: int = 6,
                   newton: int = 5, refinements: int = 2) -> Evaluation:
    """Many designs at once (same variant, sign, high-pass): arrays (B, S, n_modes)."""
    with np.errstate(all="ignore"):  # runaway roots are caught below, not warned about
        return _evaluate(bank, params, np.asarray(gains, float), np.asarray(delays_s, float),
                         np.asarray(lowpass_hz, float), steps, newton, refinements)


def _evaluate(bank: PlantBank, params: ControllerParams, gains, delays_s, lowpass_hz, steps: int,
              newton: int, refinements: int = 2) -> Evaluation:
    """Predictor–corrector continuation in g with step control per design. A step in
    which a root's corrector had to move it far from the tangent prediction (or hit the
    step limiter, or lost the root) may have jumped to a neighbouring root: that design's
    step is taken again in quarters, down to 4^-refinements of the initial step, then it
    grows back. Redoing one step of one design, rather than the whole path (or the whole
    batch), costs a few evaluations."""
    B = len(gains)
    col = lambda v: v.reshape(B, 1, 1)  # noqa: E731
    g = col(gains) * params.signs[0]
    d = col(delays_s) / params.sample_time_s
    lp = col(lowpass_hz)
    z0 = np.broadcast_to(start_poles(bank), (B,) + bank.structural_z.shape)
    z = z0.copy()
    live = np.broadcast_to(bank.coupled, z.shape).copy()
    lost_any = np.zeros(z.shape, bool)
    zs = bank.structural_z
    dist = np.where(np.eye(zs.shape[1], dtype=bool), np.inf, np.abs(zs[:, :, None] - zs[:, None, :]))
    gap = np.minimum(dist.min(axis=2), np.abs(zs - np.conj(zs)))  # its own mirror image too
    h_max = 1.0 / steps
    h_min = h_max / 4 ** refinements
    t, h = np.zeros(B), np.full(B, h_max)
    # the last corrector iteration of each design, for the convergence test
    dz_end = np.zeros(z.shape, complex)
    f_end, scale_end = np.zeros(z.shape, complex), np.ones(z.shape)
    while True:
        act = np.nonzero(t < 1.0)[0]
        if act.size == 0:
            break
        za, ta, ha = z[act], t[act], h[act]
        tn = np.minimum(1.0, ta + ha)
        tn[1.0 - tn < 1e-9] = 1.0
        ga, da, lpa = g[act], d[act], lp[act]
        gk_prev, gk = ga * ta[:, None, None], ga * tn[:, None, None]
        # tangent predictor: dz/dg = -K / f_z at the last accepted point
        pz = polar(za)
        P, dP = bank.value_and_derivative(za, pz)
        K, dK = loop_at(params, za, da, lpa, pz)
        live_t = live[act]
        pred = np.where(live_t, -K / (-dP / P**2 + gk_prev * dK) * (gk - gk_prev), 0.0)
        z_pred = za + pred
        zt = z_pred
        lost_t, suspect = np.zeros(za.shape, bool), np.zeros(za.shape, bool)
        for it in range(newton + (4 if np.any(tn == 1.0) else 0)):
            pz = polar(zt)
            P, dP = bank.value_and_derivative(zt, pz)
            K, dK = loop_at(params, zt, da, lpa, pz)
            f = 1 / P + gk * K
            dz = np.where(live_t, f / (-dP / P**2 + gk * dK), 0.0)
            az = np.abs(zt)
            # the step limit: a fraction of the distance to the unit circle and of the
            # angle (|Im z| for it: the same to 1e-4 below 10 Hz at 1 kHz, and cheaper)
            lim = 0.3 * np.abs(1 - az) + 0.02 * np.abs(zt.imag) + 1e-12
            adz = np.abs(dz)
            limited = adz > lim
            if it > 0:
                suspect |= limited & live_t
            if limited.any():
                dz = np.where(limited, dz / np.maximum(adz, 1e-300) * lim, dz)
            zt = zt - dz
            az = np.abs(zt)
            lost = ~np.isfinite(zt) | (az > 1.5) | (az < 0.5)
            if lost.any():  # a root ran away: park it (it is reported as not converged)
                live_t = live_t & ~lost
                lost_t |= lost
                zt = np.where(lost, z0[act], zt)
            elif np.all(adz <= 1e-13 * az):  # Newton converges quadratically: done
                break
        # a jump to another root moves about one gap between neighbouring poles; a bend
        # the tangent did not foresee means another root (the delay's) is close
        corr = np.abs(zt - z_pred)
        suspect |= live_t & ((corr > 0.05 * gap) | (np.abs(pred) > 0.25 * gap)
                             | ((corr > 0.5 * np.abs(pred)) & (np.abs(pred) > 1e-3 * gap)))
        retry = (suspect | lost_t).any(axis=(1, 2)) & (ha > h_min * 1.000001)
        h[act[retry]] = ha[retry] / 4
        ok_step = ~retry
        acc = act[ok_step]
        z[acc], live[acc], t[acc] = zt[ok_step], live_t[ok_step], tn[ok_step]
        lost_any[acc] |= lost_t[ok_step]
        h[acc] = np.minimum(h_max, 2 * ha[ok_step])
        fin = ok_step & (tn == 1.0)
        if fin.any():
            done = act[fin]
            dz_end[done], f_end[done] = dz[fin], f[fin]
            scale_end[done] = np.abs(1 / P[fin]) + np.abs((gk * K)[fin]) + 1e-300
    # converged: the last Newton step was tiny and the residual small against its terms
    ok = ~live | ((np.abs(dz_end) <= 1e-9 * np.abs(z)) & (np.abs(f_end) <= 1e-6 * scale_end))
    ok &= ~lost_any
    s = np.log(z) / bank.Ts
    return Evaluation(z, -s.real / np.abs(s), np.abs(s) / (2 * np.pi), ok)
