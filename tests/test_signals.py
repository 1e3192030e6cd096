"""Signal layer: noise, angular resampling and TSA, residual signals, Burg AR model."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from gearbench import signals as S
from gearbench.signals import _kernels

FS = 200e3
FR = 40.0
SPR = 5000
Z = 25


def mesh_signal(n_revs=3, n_records=1, phases=(0.3, 1.1, 2.0, 0.7, 1.9), rng=None, noise=0.0):
    """Synthetic set-A-like record: mesh harmonics 1..5 kHz (+ optional white noise)."""
    t = np.arange(n_revs * SPR) / FS
    x = sum((1.0 / (h + 1)) * np.cos(2 * np.pi * (h + 1) * Z * FR * t + p) for h, p in enumerate(phases))
    x = np.broadcast_to(x, (n_records, t.size)).copy()
    if noise:
        x += noise * rng.standard_normal(x.shape)
    return x


# ------------------------------------------------------------------------------------------- noise

def test_add_noise_snr_per_record():
    x = mesh_signal(n_revs=40, n_records=2) * np.array([[1.0], [5.0]]) + 3.0   # offset is ignored
    y = S.add_noise(x, 20.0, np.random.default_rng(1))
    snr = S.measured_snr_db(x, y)
    # noise power estimated from N = 200 000 samples: relative std sqrt(2/N) = 0.3 % = 0.014 dB
    np.testing.assert_allclose(snr, 20.0, atol=0.1)
    assert abs(np.mean(y - x)) < 0.01  # zero-mean noise


def test_add_noise_deterministic():
    x = mesh_signal()
    a = S.add_noise(x, 20.0, 7)
    b = S.add_noise(x, 20.0, np.random.default_rng(7))
    c = S.add_noise(x, 20.0, 8)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)
    assert S.add_noise(x[0], 30.0, 3).shape == (x.shape[1],)


@pytest.mark.parametrize("snr", [math.nan, math.inf, -math.inf, "20"])
def test_add_noise_bad_snr(snr):
    with pytest.raises(ValueError, match="snr_db"):
        S.add_noise(mesh_signal(), snr, 0)


def test_add_noise_bad_input():
    x = mesh_signal()
    x[0, 10] = np.nan
    with pytest.raises(ValueError, match="x must be finite"):
        S.add_noise(x, 20, 0)
    with pytest.raises(ValueError, match="shape"):
        S.add_noise(np.zeros((2, 3, 4)), 20, 0)
    with pytest.raises(ValueError, match="zero power"):
        S.add_noise(np.ones(100), 20, 0)
    with pytest.raises(TypeError, match="rng"):
        S.add_noise(mesh_signal(), 20, None)


# ------------------------------------------------------------------------------ resampling and TSA

def chirp_angle(n, f0=38.0, f1=42.0):
    """Pinion angle (rad) of a speed ramping from f0 to f1 Hz over the record."""
    t = np.arange(n) / FS
    rate = (f1 - f0) / t[-1]
    return 2 * np.pi * (f0 * t + 0.5 * rate * t**2) + 0.01


def test_angular_resample_varying_speed():
    n = 3 * SPR
    th = chirp_angle(n)
    x = np.cos(12 * th) + 0.5 * np.sin(25 * th)
    ppr = 3600
    r = S.angular_resample(x, th, ppr)
    grid = np.arange(ppr) * 2 * np.pi / ppr
    want = np.cos(12 * grid) + 0.5 * np.sin(25 * grid)
    assert r.shape == (2, ppr)   # revolutions starting at 2π and 4π are complete
    np.testing.assert_allclose(r, np.broadcast_to(want, r.shape), atol=1e-6)  # cubic: O(h^4)
    lin = S.angular_resample(x, th, ppr, method="linear")
    err = np.abs(lin - want).max()
    assert 1e-6 < err < 2e-3   # linear interpolation: (h·ω)²/8 with h = 2π/5000, ω = 25


def test_tsa_suppresses_non_synchronous_sinusoid():
    R = 20
    n = R * SPR
    th = 2 * np.pi * FR * np.arange(n) / FS
    q = 7.3   # non-integer order
    x = np.cos(q * th) + np.cos(3 * th)
    s = S.tsa(x, samples_per_rev=SPR)
    spec = 2 * np.abs(np.fft.rfft(s)) / SPR
    # the order-7.3 line is spread; its TSA amplitude is the comb factor |sin(πRq)/(R sin πq)|
    resid = s - np.cos(3 * np.arange(SPR) * 2 * np.pi / SPR)
    kept = np.sqrt(2 * np.mean(resid**2))
    assert kept == pytest.approx(S.tsa_attenuation(q, R), rel=0.02, abs=2e-3)
    assert kept < 0.06
    assert spec[3] == pytest.approx(1.0, abs=1e-9)
    # same through the tachometer path (cubic resampling to 3600 points)
    s2 = S.tsa(x, th, 3600)
    resid2 = s2 - np.cos(3 * np.arange(3600) * 2 * np.pi / 3600)
    assert np.sqrt(2 * np.mean(resid2**2)) == pytest.approx(kept, abs=2e-3)


def test_tsa_noise_reduction():
    rng = np.random.default_rng(3)
    R = 64
    x = rng.standard_normal((4, R * SPR))
    s = S.tsa(x, samples_per_rev=SPR)
    # white noise averaged over R revolutions: std = 1/sqrt(R); the std is estimated from 20 000 values
    # (relative standard error 1/sqrt(2·20000) = 0.5 %), tolerance 3 %
    assert np.std(s) * math.sqrt(R) == pytest.approx(1.0, rel=0.03)


def test_tsa_bad_input():
    x = np.zeros(3 * SPR)
    th = 2 * np.pi * FR * np.arange(x.size) / FS
    th_bad = th.copy()
    th_bad[100] = th_bad[99]
    with pytest.raises(ValueError, match="angle must be strictly increasing"):
        S.tsa(x, th_bad)
    with pytest.raises(ValueError, match="angle must have shape"):
        S.tsa(x, th[:-1])
    with pytest.raises(ValueError, match="n_revs"):
        S.tsa(x, samples_per_rev=SPR, n_revs=4)
    with pytest.raises(ValueError, match="tsa needs"):
        S.tsa(x)


# ---------------------------------------------------------------------------------------- residuals

def amp_at(x, f, fs=FS):
    n = x.shape[-1]
    return 2 * np.abs(np.fft.rfft(x)[round(float(f * n / fs))]) / n


def test_comb_filter_fft_removes_mesh_harmonics():
    x = mesh_signal()[0]
    t = np.arange(x.size) / FS
    side = 0.05 * np.cos(2 * np.pi * 1040 * t)
    y = S.comb_filter(x + side, FS, 1000.0)
    for h in range(1, 6):
        before = amp_at(x, h * 1000)
        after = amp_at(y, h * 1000)
        assert 20 * np.log10(before / max(after, 1e-300)) > 40
    assert amp_at(y, 1040) == pytest.approx(0.05, rel=1e-9)   # sideband untouched


def test_comb_filter_iir():
    x = mesh_signal(n_revs=4)[0]
    t = np.arange(x.size) / FS
    mid = 0.1 * np.cos(2 * np.pi * 1500 * t)
    y = S.comb_filter(x + mid, FS, 1000.0, method="iir", quality=10)
    # away from the filtfilt transients at the ends: time constant Q/(π f0) = 3.2 ms, margin 25 ms
    core = slice(5000, 15000)
    tc = t[core]
    for h in range(1, 6):
        c = np.abs(2 * np.mean(y[core] * np.exp(-2j * np.pi * h * 1000 * tc)))
        assert 20 * np.log10((1.0 / h) / c) > 40
    c15 = np.abs(2 * np.mean(y[core] * np.exp(-2j * np.pi * 1500 * tc)))
    assert c15 == pytest.approx(0.1, rel=0.02)
    with pytest.raises(ValueError, match="fs / f0 integer"):
        S.comb_filter(x, FS, 1001.0, method="iir")


def test_order_domain_signals():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((3, 2 * SPR))
    reg = S.regular_signal(x, Z, n_revs=2)
    d = S.difference_signal(x, Z, n_revs=2)
    np.testing.assert_allclose(reg + d, x, atol=1e-12)
    spec = np.abs(np.fft.rfft(d, axis=1))
    for b in (0, 2, 50, 48, 52, 100, 98, 102):       # mean, order 1, mesh orders 25/50 ± 1 (2 revs)
        assert spec[:, b].max() < 1e-9
    assert spec[:, 3].min() > 1e-3                   # order 1.5 kept
    r = S.residual_signal(x, Z, n_revs=2)
    sr = np.abs(np.fft.rfft(r, axis=1))
    assert sr[:, 50].max() < 1e-9
    assert sr[:, 52].min() > 1e-3  # sidebands kept in the NA4 residual


def test_subtract_reference_alignment():
    rng = np.random.default_rng(1)
    healthy = S.tsa(mesh_signal(), samples_per_rev=SPR)[0]
    fault = np.zeros(SPR)
    fault[100:110] = 0.2 * rng.standard_normal(10)
    rotated = np.roll(healthy + fault, 7)
    e0 = S.subtract_reference(rotated, healthy)
    e = S.subtract_reference(rotated, healthy, max_shift=20)
    np.testing.assert_allclose(e, np.roll(fault, 7), atol=1e-12)
    assert np.abs(e0).max() > 0.5
    with pytest.raises(ValueError, match="reference must have shape"):
        S.subtract_reference(rotated, healthy[:-1])


# ---------------------------------------------------------------------------------------- Burg / AR

A4 = np.array([1.0, -2.7607, 3.8106, -2.6535, 0.9238])   # Kay's AR(4), poles at radius 0.98 and 0.99


def burg_oracle(x, p):
    """Plain NumPy Burg (one segment), written from the recursion, for the kernel."""
    f = x.astype(float).copy()
    b = x.astype(float).copy()
    a = np.array([1.0])
    e = np.mean(x**2)
    for m in range(1, p + 1):
        fm, bm = f[m:], b[m - 1:-1]
        k = -2 * np.dot(fm, bm) / (np.dot(fm, fm) + np.dot(bm, bm))
        f_new, b_new = fm + k * bm, bm + k * fm
        f[m:], b[m:] = f_new, b_new
        a = np.r_[a, 0.0] + k * np.r_[a, 0.0][::-1]
        e *= 1 - k * k
    return a, e


def test_burg_matches_oracle():
    rng = np.random.default_rng(5)
    x = lfilter([1.0], A4, rng.standard_normal(3000))
    a, e = S.burg(x, 30)
    ao, eo = burg_oracle(x, 30)
    np.testing.assert_allclose(a, ao, rtol=1e-9, atol=1e-11)
    assert e == pytest.approx(eo, rel=1e-9)
    # two segments: the kernel pools the sums; a single-segment call on each gives a different model
    a2, _, _ = _kernels.burg(np.stack([x[:1500], x[1500:]]), 4)
    a1, _ = burg_oracle(x[:1500], 4)
    assert not np.allclose(a2, a1, atol=1e-6)


def test_burg_recovers_ar4():
    rng = np.random.default_rng(11)
    x = lfilter([1.0], A4, rng.standard_normal(40_000))
    a, sigma2 = S.burg(x, 4)
    # asymptotic std of the coefficients is ~ 1/sqrt(N)·(1/(1−r)) for poles of radius r≈0.98: ~0.05 worst
    # case bound, observed ~0.005; tolerance 0.03 on each coefficient
    np.testing.assert_allclose(a, A4, atol=0.03)
    assert sigma2 == pytest.approx(1.0, rel=0.03)
    # an AR(2) fit is clearly worse (the test can fail)
    _a2, s2 = S.burg(x, 2)
    assert s2 > 2 * sigma2


def test_ar_residual_is_white():
    """Criterion: Ljung–Box over 20 lags of the residual of a new healthy record, p > 0.01."""
    rng = np.random.default_rng(2)
    coloured = lambda n: lfilter([1.0], [1.0, -0.9, 0.5], rng.standard_normal((n, 3 * SPR)))  # noqa: E731
    train = mesh_signal(n_records=3) + 0.1 * coloured(3)
    test = mesh_signal(n_records=1) + 0.1 * coloured(1)
    est = S.ARResidual(order=400).fit(train)
    e = est.transform(test)
    assert e.shape == (1, 3 * SPR - 400)
    q, p = S.ljung_box(e[0], lags=20)
    assert p > 0.01, (q, p)
    _q0, p0 = S.ljung_box(test[0], lags=20)
    assert p0 < 1e-10   # the raw signal is far from white


def test_ar_bad_input():
    with pytest.raises(ValueError, match="order = 100 must be smaller"):
        S.burg(np.random.default_rng(0).standard_normal(100), 100)
    with pytest.raises(ValueError, match="a must be"):
        S.ar_residual(np.zeros(100), [2.0, 0.5])
    with pytest.raises(ValueError, match="x must be finite"):
        S.burg(np.array([0.0, 1.0, np.inf, 2.0]), 2)
