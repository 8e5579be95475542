"""identify/decay.py piece by piece, on records whose answer is known in closed form
(fast enough to run under mutation testing: each test well under a second; issue 17).

A free decay y = A e^{−ζωt} cos(ω_d t) has its peaks a period T_d = 1/f_d apart and
successive ratios e^{ζω T_d}; its damped-sine model's Jacobian is the model's derivative;
white noise of variance σ² has a flat density σ²/(fs/2); a least-squares fit to white
residuals has covariance σ²(JᵀJ)⁻¹."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ribbonopt.identify.decay import (DecayError, _hac_covariance, _model_and_jacobian, analysis_window, bandpass,
                                      damped_sine_fit, log_decrement, noise_in_band_rms)

FS, F, ZETA = 200.0, 1.33, 0.004


def _decay(seconds=30.0, f=F, zeta=ZETA, amp=1.0, noise=0.0, seed=0, t0=2.0):
    """Quiet until t0, then a free decay: what a release test records."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, seconds, 1 / FS)
    w = 2 * math.pi * f
    wd = w * math.sqrt(1 - zeta ** 2)
    tt = np.clip(t - t0, 0, None)
    y = np.where(t >= t0, amp * np.exp(-zeta * w * tt) * np.cos(wd * tt), 0.0)
    return t, y + noise * rng.standard_normal(t.size)


def test_log_decrement_recovers_an_exact_decay():
    t, y = _decay()
    est = log_decrement(t, y, F)
    assert est.method == "log_decrement"
    # 0.5 %: the band-pass's own response to a decaying sine (it is 0.2 % here)
    assert est.zeta == pytest.approx(ZETA, rel=5e-3)
    assert est.frequency_hz == pytest.approx(F * math.sqrt(1 - ZETA ** 2), rel=1e-4)
    assert est.zeta_ci95[0] <= est.zeta <= est.zeta_ci95[1]
    assert est.zeta_ci95[1] - est.zeta_ci95[0] < 0.1 * ZETA  # a clean record pins it down
    assert est.n_cycles > 10 and est.window_s[0] >= 2.0
    # the first peak of the window carries what is left of the release's unit amplitude
    assert est.amplitude == pytest.approx(math.exp(-ZETA * 2 * math.pi * F * (est.window_s[0] - 2.0)), rel=0.01)


def test_log_decrement_wants_three_peaks():
    t, y = _decay(seconds=5.0)
    with pytest.raises(DecayError, match="peaks"):
        log_decrement(t, y, F, window=(int(2.0 * FS), int(3.0 * FS)))


@pytest.mark.parametrize("zeta", [0.002, 0.02])
def test_the_damped_sine_fit_recovers_frequency_and_damping(zeta):
    t, y = _decay(zeta=zeta, noise=0.002, seed=4)
    (est,) = damped_sine_fit(t, y, F)
    assert est.zeta == pytest.approx(zeta, rel=0.02)
    assert est.frequency_hz == pytest.approx(F, rel=1e-4)
    assert est.zeta_ci95[0] < zeta < est.zeta_ci95[1]
    # the fit sees the record low-passed at 3 × 1.3 f0 (8th order): white noise keeps the
    # share cut / (fs/2) of its variance
    assert est.rms_residual == pytest.approx(0.002 * math.sqrt(3 * 1.3 * F / (FS / 2)), rel=0.1)


def test_two_close_modes_are_fitted_together():
    t, y1 = _decay(f=1.33, zeta=0.004)
    _, y2 = _decay(f=1.60, zeta=0.01, amp=0.5)
    ests = damped_sine_fit(t, y1 + y2, [1.33, 1.60], window=(int(2.2 * FS), int(25 * FS)))
    assert [e.frequency_hz for e in ests] == pytest.approx([1.33, 1.60], rel=1e-4)
    assert [e.zeta for e in ests] == pytest.approx([0.004, 0.01], rel=0.01)
    assert [e.amplitude for e in ests][1] < [e.amplitude for e in ests][0]


def test_a_window_shorter_than_a_period_is_refused():
    t, y = _decay()
    with pytest.raises(DecayError, match="less than one period"):
        damped_sine_fit(t, y, F, window=(400, 500))


def test_the_model_jacobian_is_the_models_derivative():
    t = np.linspace(0, 5, 400)
    th = np.array([0.7, -0.3, 1.4, 0.03, 0.2, 0.5, 2.1, 0.05, 0.01])
    y, J = _model_and_jacobian(th, t)
    for k in range(th.size):
        h = 1e-6 * max(1.0, abs(th[k]))
        e = np.zeros_like(th)
        e[k] = h
        fd = (_model_and_jacobian(th + e, t, False)[0] - _model_and_jacobian(th - e, t, False)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, k], fd, rtol=1e-5, atol=1e-8)
    # and the model itself at t = 0 is the sum of the cosine amplitudes and the offset
    assert y[0] == pytest.approx(0.7 + 0.2 + 0.01)


def test_white_noise_in_a_band_has_the_flat_density_times_the_band():
    rng = np.random.default_rng(2)
    sigma = 0.1
    y = sigma * rng.standard_normal(int(120 * FS))
    # white noise of variance σ² spreads over 0 … fs/2; a band of 2 × 0.25 × f0 holds that share
    expect = sigma * math.sqrt(2 * 0.25 * F / (FS / 2))
    assert noise_in_band_rms(y, FS, F) == pytest.approx(expect, rel=0.1)


def test_the_bandpass_keeps_its_band_and_removes_the_rest():
    t = np.arange(0, 60, 1 / FS)
    inside, outside = np.sin(2 * math.pi * F * t), np.sin(2 * math.pi * 3 * F * t)
    mid = slice(int(10 * FS), int(50 * FS))
    assert np.std(bandpass(inside, FS, F)[mid]) == pytest.approx(np.std(inside[mid]), rel=0.01)
    assert np.std(bandpass(outside, FS, F)[mid]) < 0.01 * np.std(outside[mid])
    with pytest.raises(DecayError, match="Nyquist"):
        bandpass(inside, FS, 90.0)


def test_the_window_starts_at_the_release_and_ends_in_the_noise():
    t, y = _decay(seconds=100.0, zeta=0.01, noise=0.01, seed=5)
    yb = bandpass(y, FS, F)
    i0, i1 = analysis_window(yb, FS, F, noise_rms=noise_in_band_rms(y, FS, F))
    assert 2.0 <= t[i0] < 4.0
    # the envelope e^{−ζωt} reaches 3 × 1.25 × the band's noise (about 0.003) near 70 s
    t_floor = 2.0 + math.log(1 / (3 * 1.25 * noise_in_band_rms(y, FS, F))) / (0.01 * 2 * math.pi * F)
    assert t[i1] == pytest.approx(t_floor, abs=4.0)


def test_hac_covariance_is_the_ols_one_for_white_residuals_and_wider_for_coloured():
    rng = np.random.default_rng(7)
    n = 4000
    J = np.column_stack([np.ones(n), np.linspace(-1, 1, n)])
    white = rng.standard_normal(n)
    ols = (white @ white / (n - 2)) * np.linalg.inv(J.T @ J)
    hac = _hac_covariance(J, white, n - 2)
    np.testing.assert_allclose(np.diag(hac), np.diag(ols), rtol=0.15)
    # AR(1) residuals with ρ = 0.9: the slope's variance is several times the OLS figure
    e = np.empty(n)
    e[0] = white[0]
    for k in range(1, n):
        e[k] = 0.9 * e[k - 1] + white[k]
    ols_c = (e @ e / (n - 2)) * np.linalg.inv(J.T @ J)
    hac_c = _hac_covariance(J, e, n - 2)
    assert hac_c[1, 1] > 4 * ols_c[1, 1]


def test_coarse_sampling_leans_on_the_peak_interpolation():
    """At 12 samples a period the raw peaks miss the crest by up to 1 − cos(π/12) = 3.4 %
    and by up to 1/24 of a period in time; the parabola through each peak and its
    neighbours recovers them. (Without it, or with its correction of the wrong sign, ζ is
    2 % off and the frequency 1.2e-4.) The window keeps four periods clear of the
    band-pass's edges, which alone bias ζ by 2 %."""
    fs = 16.0
    t = np.arange(0, 60, 1 / fs)
    w = 2 * math.pi * F
    fd = F * math.sqrt(1 - ZETA ** 2)
    y = np.exp(-ZETA * w * t) * np.cos(2 * math.pi * fd * t + 0.4)
    window = (int(4 * fs), len(t) - int(4 * fs))
    est = log_decrement(t, y, F, window=window)
    assert est.zeta == pytest.approx(ZETA, rel=0.01)
    assert est.frequency_hz == pytest.approx(fd, rel=3e-5)
    # one peak a period: n_cycles counts the intervals between the peaks in the window
    assert est.n_cycles == pytest.approx((window[1] - window[0]) / fs * fd, abs=2.0)  # partial ends
    lo, hi = est.frequency_ci95_hz
    assert lo < fd < hi and hi - lo < 2e-3 * F


@pytest.mark.parametrize("modes, noise", [(((F, ZETA, 1.0),), 0.01), (((F, ZETA, 1.0), (1.45, 0.008, 0.5)), 0.02)])
def test_the_damped_sine_fit_is_the_least_squares_minimum(modes, noise):
    """The Levenberg–Marquardt loop must end at the least-squares minimum of its own data,
    not merely near the truth: scipy's MINPACK (an independent implementation) from the
    true parameters on the same window and samples reaches the same minimum. Its stopping
    test claims the parameters settled to about 3e-6 relative; 1e-5 is that claim."""
    from scipy.optimize import least_squares

    from ribbonopt.identify.decay import _decimate

    rng = np.random.default_rng(11)
    t = np.arange(0, 30.0, 1 / FS)
    y = 0.003 + noise * rng.standard_normal(t.size)
    start = []
    for f, z, a in modes:
        w = 2 * math.pi * f
        y = y + a * np.exp(-z * w * t) * np.cos(w * math.sqrt(1 - z * z) * t)
        start += [a, 0.0, f * 1.0002, z * 1.05]  # off the truth: the noise moves the minimum anyway
    window = (int(1.0 * FS), int(25.0 * FS))
    fit = damped_sine_fit(t, y, [m[0] for m in modes], window=window)
    # the fit's data, as damped_sine_fit makes it: low-passed at 3 × the highest frequency,
    # decimated, cut to the window, time from the window's start
    fmax = max(m[0] for m in modes)
    td, yd = _decimate(t, y, fmax * 1.3)
    keep = (td >= t[window[0]]) & (td <= t[window[1]])
    td, yd = td[keep] - t[window[0]], yd[keep]
    x0 = np.array(start + [0.0])
    ref = least_squares(lambda th: _model_and_jacobian(th, td, jacobian=False)[0] - yd, x0,
                        jac=lambda th: _model_and_jacobian(th, td)[1], method="lm", xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, max_nfev=10000)
    assert ref.success
    for m, est in enumerate(fit):
        assert est.frequency_hz == pytest.approx(ref.x[4 * m + 2], rel=1e-5)
        assert est.zeta == pytest.approx(ref.x[4 * m + 3], rel=1e-5)
        assert est.amplitude == pytest.approx(math.hypot(ref.x[4 * m], ref.x[4 * m + 1]), rel=1e-5)
    # the residual RMS the fit reports is that of the minimum
    assert fit[0].rms_residual == pytest.approx(math.sqrt(2 * ref.cost / (td.size - x0.size)), rel=1e-6)
    # and its 95 % intervals are ±1.96 σ of the Newey–West covariance there, per mode
    # (the covariance's own tests are above; here, which of its entries each interval takes)
    r = _model_and_jacobian(ref.x, td, jacobian=False)[0] - yd
    cov = _hac_covariance(_model_and_jacobian(ref.x, td)[1], r, td.size - x0.size)
    for m, est in enumerate(fit):
        sf, sz = math.sqrt(cov[4 * m + 2, 4 * m + 2]), math.sqrt(cov[4 * m + 3, 4 * m + 3])
        for (lo, hi), centre, sigma in ((est.frequency_ci95_hz, est.frequency_hz, sf), (est.zeta_ci95, est.zeta, sz)):
            assert (lo + hi) / 2 == pytest.approx(centre, rel=1e-12)
            # the half-width to 1e-3: the fit's minimum and MINPACK's differ by 1e-5
            assert (hi - lo) / 2 == pytest.approx(1.959964 * sigma, rel=1e-3)


def test_hac_covariance_is_the_bartlett_newey_west_estimator_its_docstring_states():
    """By value, written out the textbook way: residual autocorrelation ρ_k; the lag
    window L = min(n/4, 2 × (first k ≥ 1 with |ρ_k| < 0.05)); S = Σ_{|l| ≤ L} (1 − |l|/(L+1))
    Σ_i g_i g_{i−l}ᵀ with g_i = J_i r_i, scaled by n/dof; cov = H⁻¹ S H⁻¹, H = JᵀJ. The
    AR(1) residual with ρ = 0.9 falls below 0.05 near k = 28 and below 0.07 a few lags
    earlier, so the threshold decides L."""
    rng = np.random.default_rng(21)
    n = 6000
    J = np.column_stack([np.ones(n), np.linspace(-1, 1, n), np.sin(np.linspace(0, 9, n))])
    e = np.empty(n)
    e[0] = rng.standard_normal()
    for k in range(1, n):
        e[k] = 0.9 * e[k - 1] + rng.standard_normal()
    dof = n - 3
    rc = e - e.mean()
    rho = [float(rc[k:] @ rc[:n - k] / (rc @ rc)) for k in range(200)]
    first = next(k for k in range(1, 200) if abs(rho[k]) < 0.05)
    assert next(k for k in range(1, 200) if abs(rho[k]) < 0.07) < first  # the threshold matters here
    L = min(n // 4, 2 * first)
    g = J * e[:, None]

    def lagged(lag):  # Σ_i g_i g_{i−lag}ᵀ over the i where both exist
        return g[lag:].T @ g[:n - lag] if lag >= 0 else lagged(-lag).T

    S = sum((1 - abs(lag) / (L + 1)) * lagged(lag) for lag in range(-L, L + 1))
    Hinv = np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(_hac_covariance(J, e, dof), Hinv @ (S * n / dof) @ Hinv, rtol=1e-10)


def test_the_log_decrement_interval_is_the_weighted_line_fit_s(monkeypatch):
    """Peaks whose amplitudes alternate ±1 % about e^{−ζω t}: the line through ln a_k,
    weighted by a_k/max a, and its covariance scaled by the residuals on n − 2 degrees of
    freedom (numpy's polyfit, an independent implementation) give ζ and its interval. The
    band-pass is taken out (so the peaks are the record's samples: 160 a period, one at
    each crest)."""
    from ribbonopt.identify import decay as D

    monkeypatch.setattr(D, "bandpass", lambda y, fs, f0, band=None: y)
    f, zeta = 1.25, 0.005
    t = np.arange(0, 24.0, 1 / FS)
    w = 2 * math.pi * f
    y = np.exp(-zeta * w * t) * (1 + 0.01 * np.cos(math.pi * f * t)) * np.cos(w * t)
    est = log_decrement(t, y, f, window=(int(0.5 * FS), int(23.7 * FS)))
    k = np.arange(1, 24 * 1.25 - 0.5)  # the crests at t = k / f inside the window: k = 1 … 29
    k = k[(k / f >= 0.5) & (k / f <= 23.7 - 1 / FS)]
    amp = np.exp(-zeta * w * k / f) * (1 + 0.01 * np.cos(math.pi * k))
    coef, cov = np.polyfit(np.arange(k.size), np.log(amp), 1, w=amp / amp.max(), cov=True)
    assert est.n_cycles == k.size - 1
    assert est.zeta == pytest.approx(-coef[0] / (2 * math.pi), rel=1e-4)
    half = 1.959964 * math.sqrt(cov[0, 0]) / (2 * math.pi)
    assert (est.zeta_ci95[1] - est.zeta_ci95[0]) / 2 == pytest.approx(half, rel=1e-3)
    assert est.frequency_hz == pytest.approx(f, rel=1e-6)
