"""Covariance-driven stochastic subspace identification (SSI-cov) with a stabilisation
diagram and automatic selection of the stable poles.

Steps (Peeters & De Roeck 1999):

1. Output correlations R_k = E[y_{t+k} y_tᵀ] for k = 0 … 2i, over the same samples t
   for every lag, all channel pairs at once by FFT (O(N log N), not the O(i² N) product
   of stacked data).
2. The block Toeplitz matrix T = [R_{i+p−q}] (p, q = 0 … i−1) and its SVD T = U S Vᵀ.
3. For every order n: the state matrix from the shift of the observability matrix,
   A_n = (U_up,n)⁺ U_down,n, computed for all orders from one QR decomposition of U_up
   (A_n = R_n⁻¹ (QᵀU_down)_n); poles λ = eig(A_n), s = f_s ln λ, f = |s|/2π,
   ζ = −Re s / |s|; shapes φ = U_{1,n} ψ.
4. A pole is stable when the next lower order has one within 1 % in frequency, 5 % in
   damping and MAC ≥ 0.98. Stable poles are grouped by frequency and shape; a group
   that persists over at least 40 % of the orders is a mode (median frequency and
   damping, shape of the pole nearest the median).
5. Intervals: the record is cut into blocks; each block's own correlations give the
   mode again at the selected order, and the spread over blocks (Student t) gives the
   95 % interval of frequency and damping.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
from scipy import stats

__all__ = ["SSIPoles", "SSIMode", "SSIResult", "ssi_cov", "block_rows_for", "correlations", "mac"]


@dataclass(frozen=True)
class SSIPoles:
    """The stabilisation diagram: per order, the physical poles and their stability.

    orders : (k,) model orders; f_hz, zeta, stable : lists of k arrays (poles of that
    order); shapes : list of k arrays (poles, channels) complex.
    """

    orders: tuple[int, ...]
    f_hz: tuple[np.ndarray, ...]
    zeta: tuple[np.ndarray, ...]
    shapes: tuple[np.ndarray, ...]
    stable: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class SSIMode:
    frequency_hz: float
    zeta: float
    shape: np.ndarray  # (channels,) real, largest component +1
    frequency_ci95_hz: tuple[float, float]
    zeta_ci95: tuple[float, float]
    n_poles: int  # stable poles in the group
    order: int  # the order the shape and the block intervals were taken at
    mpc: float  # modal phase collinearity of the shape (1: a real mode)

    def to_json(self) -> dict:
        return {"frequency_hz": self.frequency_hz, "zeta": self.zeta, "shape": self.shape.tolist(),
                "frequency_ci95_hz": list(self.frequency_ci95_hz), "zeta_ci95": list(self.zeta_ci95),
                "stable_poles": self.n_poles, "order": self.order, "mpc": self.mpc}


@dataclass(frozen=True)
class SSIResult:
    poles: SSIPoles
    modes: tuple[SSIMode, ...]
    block_rows: int
    sample_rate_hz: float
    blocks: int


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the columns of a (l, p) and b (l, q): (p, q)."""
    a = np.atleast_2d(a.T).T if a.ndim == 1 else a
    b = np.atleast_2d(b.T).T if b.ndim == 1 else b
    num = np.abs(a.conj().T @ b) ** 2
    den = np.real(np.sum(a.conj() * a, axis=0))[:, None] * np.real(np.sum(b.conj() * b, axis=0))[None, :]
    return num / np.where(den > 0, den, 1.0)


def correlations(y: np.ndarray, max_lag: int) -> np.ndarray:
    """R_k (k = 0 … max_lag) of zero-mean outputs y (n, l): array (max_lag + 1, l, l),
    R_k[a, b] = Σ_{t < n − max_lag} y_a(t + k) y_b(t) / (n − max_lag).

    Every lag sums over the same samples t: with n − k terms per lag instead, a record
    that decays (a hammer test) weighs its quiet end differently at every lag, which
    biases the damping (by −13 % and −24 % on a 12 s hammer record's first two modes)."""
    n, _ = y.shape
    m = n - max_lag
    nfft = 1 << int(math.ceil(math.log2(n + max_lag + 1)))
    Y = np.fft.rfft(y, nfft, axis=0)
    Yt = np.fft.rfft(y[:m], nfft, axis=0)
    S = Y[:, :, None] * Yt[:, None, :].conj()
    return np.fft.irfft(S, nfft, axis=0)[: max_lag + 1] / m


def _toeplitz(R: np.ndarray, i: int) -> np.ndarray:
    l = R.shape[1]
    p = np.arange(i)
    lag = i + p[:, None] - p[None, :]  # block (p, q) holds R_{i+p-q}
    return R[lag].transpose(0, 2, 1, 3).reshape(i * l, i * l)


def _poles_all_orders(T: np.ndarray, l: int, orders, fs: float):
    U, S, _ = np.linalg.svd(T)
    nmax = max(orders)
    Uu, Ud = U[:-l, :nmax], U[l:, :nmax]
    Q, Rq = np.linalg.qr(Uu)
    M = Q.T @ Ud
    C = U[:l, :nmax]
    out = []
    for n in orders:
        A = la.solve_triangular(Rq[:n, :n], M[:n, :n])
        lam, psi = np.linalg.eig(A)
        out.append(_physical(lam, C[:, :n] @ psi, fs))
    return out, S


def _physical(lam: np.ndarray, phi: np.ndarray, fs: float):
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(lam.astype(complex)) * fs
    w = np.abs(s)
    keep = (s.imag > 0) & (w > 0) & np.isfinite(w)
    s, phi = s[keep], phi[:, keep]
    f = np.abs(s) / (2 * np.pi)
    z = -s.real / np.abs(s)
    order = np.argsort(f)
    return f[order], z[order], phi[:, order].T  # shapes (poles, channels)


def _mpc(phi: np.ndarray) -> float:
    """Modal phase collinearity (Pappa et al. 1993): 1 for a real (classically damped)
    shape, 0 for a circular one; from the 2 × 2 covariance of its real and imaginary parts."""
    X = np.vstack([phi.real, phi.imag])
    w = np.linalg.eigvalsh(X @ X.T)
    return float(((w[1] - w[0]) / (w[1] + w[0])) ** 2) if w.sum() > 0 else 0.0


def _real(v: np.ndarray) -> np.ndarray:
    k = int(np.argmax(np.abs(v)))
    r = np.real(v * np.exp(-1j * np.angle(v[k])))
    return r / r[k]


def ssi_cov(y: np.ndarray, fs: float, *, band_hz: tuple[float, float], block_rows: int | None = None,
            orders=None, blocks: int = 8, max_zeta: float = 0.2, f_tol: float = 0.01, z_tol: float = 0.05,
            mac_tol: float = 0.98, min_fraction: float = 0.4) -> SSIResult:
    """SSI-cov of outputs ``y`` (n, channels) sampled at ``fs``; modes in ``band_hz``.

    ``block_rows`` defaults to the samples in half a period of the band's lower edge,
    within 20 to 100 (and enough rows for the highest order); ``orders`` to 2, 4, … 80.
    """
    y = np.asarray(y, float)
    y = y - y.mean(axis=0)
    n, l = y.shape
    orders = tuple(orders or range(2, 81, 2))
    i = block_rows or block_rows_for(fs, band_hz[0], l, max(orders))
    i = min(i, max(2, (n // 4) // 2))
    if l * (i - 1) < max(orders):
        orders = tuple(o for o in orders if o <= l * (i - 1)) or (2,)
    R = correlations(y, 2 * i)
    per_order, _ = _poles_all_orders(_toeplitz(R, i), l, orders, fs)
    F, Z, P, ST = [], [], [], []
    prev = None
    for (f, z, phi) in per_order:
        ok = (z > 0) & (z < max_zeta) & (f >= band_hz[0]) & (f <= band_hz[1])
        f, z, phi = f[ok], z[ok], phi[ok]
        stable = np.zeros(f.size, bool)
        if prev is not None and f.size and prev[0].size:
            pf, pz, pphi = prev
            df = np.abs(f[:, None] - pf[None, :]) / f[:, None]
            dz = np.abs(z[:, None] - pz[None, :]) / z[:, None]
            mm = mac(phi.T, pphi.T)
            stable = np.any((df < f_tol) & (dz < z_tol) & (mm > mac_tol), axis=1)
        F.append(f)
        Z.append(z)
        P.append(phi)
        ST.append(stable)
        prev = (f, z, phi)
    poles = SSIPoles(orders, tuple(F), tuple(Z), tuple(P), tuple(ST))
    modes = _select(poles, min_fraction, f_tol, y, fs, i, blocks, band_hz, max_zeta)
    return SSIResult(poles, tuple(modes), i, fs, blocks)


def block_rows_for(fs: float, f_low_hz: float, channels: int, max_order: int = 80) -> int:
    """Block rows for SSI-cov: the samples in half a period of ``f_low_hz`` (Peeters & De
    Roeck's rule), within 20 to 100 and never fewer than ``max_order`` needs.

    Past 100 rows the SVD dominates the run time, and modes below 0.5 fs/100 Hz suffer.
    """
    return max(min(100, int(math.ceil(0.5 * fs / f_low_hz))), 20, int(math.ceil((max_order + channels) / channels)))


def _select(poles: SSIPoles, min_fraction, f_tol, y, fs, i, blocks, band_hz, max_zeta) -> list[SSIMode]:
    rows = [(float(f), float(z), o, phi) for o, fs_, zs, ps, st in
            zip(poles.orders, poles.f_hz, poles.zeta, poles.shapes, poles.stable)
            for f, z, phi, s in zip(fs_, zs, ps, st) if s]
    if not rows:
        return []
    rows.sort(key=lambda r: r[0])
    groups: list[list] = []
    sorted_f: list[list[float]] = []  # each group's frequencies in order, for its median
    median_f: list[float] = []  # kept as the group grows: recomputing it per pole was most of the time
    for r in rows:
        for k, g in enumerate(groups):
            fm = median_f[k]
            if abs(r[0] - fm) / fm < 2 * f_tol and mac(r[3][:, None], g[0][3][:, None])[0, 0] > 0.9:
                g.append(r)
                bisect.insort(sorted_f[k], r[0])
                median_f[k] = _median_of_sorted(sorted_f[k])
                break
        else:
            groups.append([r])
            sorted_f.append([r[0]])
            median_f.append(r[0])
    need = max(3, int(math.ceil(min_fraction * len(poles.orders))))
    modes = []
    for g in groups:
        if len({x[2] for x in g}) < need:
            continue
        fm, zm = float(np.median([x[0] for x in g])), float(np.median([x[1] for x in g]))
        best = min(g, key=lambda x: abs(x[0] - fm) / fm + abs(x[1] - zm) / zm)
        modes.append((fm, zm, best, len(g)))
    # one mode per frequency: a group split by a shape wobble joins its neighbour
    modes.sort(key=lambda m: m[0])
    merged = []
    for m in modes:
        if merged and abs(m[0] - merged[-1][0]) / m[0] < 2 * f_tol:
            if m[3] > merged[-1][3]:
                merged[-1] = m
            continue
        merged.append(m)
    out = []
    ci = _block_intervals(y, fs, i, [(m[0], m[1], m[2][3], m[2][2]) for m in merged], blocks, band_hz, max_zeta)
    for (fm, zm, best, cnt), (hf, hz) in zip(merged, ci):
        out.append(SSIMode(fm, zm, _real(best[3]), (fm - hf, fm + hf), (zm - hz, zm + hz), cnt, best[2], _mpc(best[3])))
    return out


def _median_of_sorted(v: list[float]) -> float:
    """np.median of the ascending ``v``, the same float (the mean of the middle two)."""
    h = len(v) // 2
    return v[h] if len(v) % 2 else (v[h - 1] + v[h]) / 2


def _block_intervals(y, fs, i, targets, blocks, band_hz, max_zeta):
    """Half-widths of the 95 % intervals of f and ζ from the spread over contiguous blocks."""
    n, l = y.shape
    nb = 0 if blocks <= 0 else (blocks if n // blocks > 8 * i else n // (8 * i))
    nan = (math.nan, math.nan)
    if nb < 3 or not targets:
        return [nan for _ in targets]
    orders = sorted({t[3] for t in targets})
    est = [[] for _ in targets]
    L = n // nb
    for b in range(nb):
        yb = y[b * L:(b + 1) * L]
        per, _ = _poles_all_orders(_toeplitz(correlations(yb - yb.mean(axis=0), 2 * i), i), l, orders, fs)
        by_order = dict(zip(orders, per))
        for k, (f0, z0, phi0, o) in enumerate(targets):
            f, z, phi = by_order[o]
            ok = (z > 0) & (z < max_zeta)
            if not ok.any():
                continue
            f, z, phi = f[ok], z[ok], phi[ok]
            score = np.abs(f - f0) / f0 + (1 - mac(phi.T, phi0[:, None])[:, 0])
            j = int(np.argmin(score))
            if abs(f[j] - f0) / f0 < 0.02:
                est[k].append((f[j], z[j]))
    out = []
    for e in est:
        if len(e) < 3:
            out.append(nan)
            continue
        e = np.array(e)
        tq = stats.t.ppf(0.975, len(e) - 1)
        # the full record's estimate is about the mean of the blocks'; its spread is the blocks' / √nb
        sf, sz = e[:, 0].std(ddof=1) / math.sqrt(len(e)), e[:, 1].std(ddof=1) / math.sqrt(len(e))
        out.append((float(tq * sf), float(tq * sz)))
    return out
