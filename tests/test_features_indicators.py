"""Gear-diagnostic indicators against independent oracles.

Oracles: analytic signals with known answers (a phase-modulated tooth of known excursion, an AM
tone, a tone, Gaussian and gated Gaussian noise), SciPy reference implementations
(``scipy.signal.hilbert`` on a band-passed signal computed with a full complex FFT, ``scipy.stats``),
PyWavelets' own ``WaveletPacket`` tree, and plain per-record loops.  Tolerances: about 10× the
error achieved (stated at each assertion), except where the issue sets a stricter one (the PM
peak: 2 %).
"""

import warnings

import numpy as np
import pytest
import pywt
import scipy.signal
import scipy.stats

from gearbench import features as F
from gearbench import signals as S
from gearbench.signals.kurtogram import kurtogram_grid

from .test_features import FR, FS, SPR, SYNC, Z, gear_records, oracle_residual, oracle_tsa

P = 5000
TH = 2 * np.pi * np.arange(P) / P


def tooth_bump(tooth, width_teeth=1.0):
    """Gaussian bump in pinion angle centred on ``tooth`` (std ``width_teeth`` tooth pitches) and
    the wrapped angle from its centre."""
    d = np.angle(np.exp(1j * (TH - 2 * np.pi * tooth / Z)))
    w = 2 * np.pi / Z * width_teeth
    return np.exp(-0.5 * (d / w) ** 2), d, w


def modulated_tsa(beta=0.2, alpha=0.15, amplitude=2.0, tooth=7.0, width=1.0):
    """A TSA whose mesh fundamental carries PM β·g and AM α·g of one tooth, plus the second mesh
    harmonic, shaft orders 1 and 7 (outside the demodulation band)."""
    g, d, w = tooth_bump(tooth, width)
    s = (amplitude * (1 + alpha * g) * np.cos(Z * TH + 0.7 + beta * g) + 0.5 * np.cos(2 * Z * TH + 0.1)
         + 0.3 * np.cos(TH) + 0.05 * np.cos(7 * TH))
    return s, g, d, w


def hilbert_envelope(s, carrier, half_band):
    """Oracle: band-pass by zeroing a full complex FFT, scipy.signal.hilbert, shift to baseband."""
    n = s.shape[-1]
    k = np.abs(np.rint(np.fft.fftfreq(n, 1.0 / n)))
    keep = (k >= carrier - half_band) & (k <= carrier + half_band)
    bp = np.real(np.fft.ifft(np.where(keep, np.fft.fft(s, axis=-1), 0), axis=-1))
    return scipy.signal.hilbert(bp, axis=-1) * np.exp(-1j * carrier * 2 * np.pi * np.arange(n) / n)


# ------------------------------------------------------------------------------ demodulation

def test_pm_demodulation_recovers_known_phase_modulation():
    """Acceptance: a synthetic phase-modulated tooth of known excursion β = 0.2 rad.

    Achieved: PM peak 0.52 % (the AM of the same tooth and the band limit ±12 orders of a bump one
    tooth pitch wide), tolerance 2 % (the one required); AM 3e-4 of A (tol 3e-3); dφ/dθ 2.7 % of its
    peak (tol 0.2 would hide nothing: 10 % taken); tooth of the peak exact on the grid (tol 0.01).
    """
    beta, alpha, amp = 0.2, 0.15, 2.0
    s, g, d, w = modulated_tsa(beta, alpha, amp)
    dm = S.narrowband_demodulation(s, Z, 12)
    true_pm = beta * (g - g.mean())
    assert dm.phase.max() == pytest.approx(true_pm.max(), rel=0.02)
    assert np.max(np.abs(dm.phase - true_pm)) < 0.02 * beta
    assert np.max(np.abs(dm.amplitude - amp * (1 + alpha * g))) < 3e-3 * amp
    rate = -beta * g * d / w**2                                     # d(βg)/dθ
    assert np.max(np.abs(dm.phase_rate - rate)) < 0.1 * np.max(np.abs(rate))
    est = F.NarrowbandDemodulation(samples_per_rev=P, n_teeth=Z, harmonic=1).fit(s[None])
    out = dict(zip(est.get_feature_names_out(), est.transform(s[None])[0], strict=True))
    assert out["demod_h1_pm_peak_tooth"] == pytest.approx(7.0, abs=0.01)
    assert out["demod_h1_pm_peak"] == pytest.approx(np.max(np.abs(true_pm)), rel=0.02)


def test_demodulation_matches_scipy_hilbert():
    """Oracle: scipy.signal.hilbert on the FFT-band-passed TSA (achieved 3e-14; tol 1e-10)."""
    s, *_ = modulated_tsa()
    for h, b in ((1, 12), (2, 10)):
        dm = S.narrowband_demodulation(s, h * Z, b)
        e = hilbert_envelope(s, h * Z, b)
        np.testing.assert_allclose(dm.envelope, e, atol=1e-10)
        ph = np.unwrap(np.angle(e))
        np.testing.assert_allclose(dm.phase, ph - ph.mean(), atol=1e-10)
    with pytest.raises(ValueError, match="half_band = 25 must be smaller than carrier_order = 25"):
        S.narrowband_demodulation(s, Z, 25)
    with pytest.raises(ValueError, match="Nyquist"):
        S.narrowband_demodulation(s, 100 * Z, 12)


def test_demodulation_features_against_oracle_and_nb4_baseline():
    """Every demod_h1_* output and NB4 from the scipy-hilbert envelope of the oracle TSA (tol 1e-9);
    NB4's baseline is the mean envelope variance of the healthy (label 0) fit records only."""
    cracked = gear_records(3, crack=1.0, seed=2)
    healthy = gear_records(3, crack=0.0, seed=5)
    est = F.get("demodulation", harmonic=1, **SYNC).fit(cracked)
    out = dict(zip(est.get_feature_names_out(), est.transform(cracked).T, strict=True))
    env = np.array([hilbert_envelope(oracle_tsa(r), Z, 12) for r in cracked])
    a = np.abs(env)
    ph = np.unwrap(np.angle(env), axis=1)
    ph -= ph.mean(axis=1, keepdims=True)
    k = scipy.stats.kurtosis
    want = {"demod_h1_am_kurtosis": k(a, axis=1, fisher=False), "demod_h1_pm_kurtosis": k(ph, axis=1, fisher=False),
            "demod_h1_pm_peak": np.abs(ph).max(axis=1), "demod_h1_am_m2": a.var(axis=1),
            "demod_h1_am_peak": np.abs(a / a.mean(axis=1, keepdims=True) - 1).max(axis=1),
            "demod_h1_am_m4": ((a - a.mean(axis=1, keepdims=True)) ** 4).mean(axis=1)}
    for name, w in want.items():
        np.testing.assert_allclose(out[name], w, rtol=1e-9, err_msg=name)
    base = np.mean([np.abs(hilbert_envelope(oracle_tsa(r), Z, 12)).var() for r in healthy])
    X = np.vstack([cracked, healthy])
    y = np.r_[np.ones(3), np.zeros(3)]
    nb4 = F.get("nb4", harmonic=1, **SYNC).fit(X, y)
    assert nb4.baseline_m2_ == pytest.approx(base, rel=1e-10)
    np.testing.assert_allclose(nb4.transform(cracked)[:, 0], want["demod_h1_am_m4"] / base**2, rtol=1e-9)
    assert np.all(nb4.transform(cracked)[:, 0] > 10 * nb4.transform(healthy)[:, 0])
    with pytest.raises(ValueError, match="no healthy record"):
        F.get("nb4", harmonic=1, **SYNC).fit(cracked, np.ones(3))


def test_dominant_harmonic_is_chosen_per_record():
    """McFadden demodulates the dominant mesh harmonic: a record whose third harmonic is the largest
    gives exactly the harmonic-3 outputs, its neighbour with a dominant fundamental the harmonic-1 ones."""
    s1, *_ = modulated_tsa()
    g, *_ = tooth_bump(3.0)
    s3 = 3.0 * np.cos(3 * Z * TH + 0.1 * g) + 0.4 * np.cos(Z * TH)
    X = np.vstack([s1, s3])
    kw = {"samples_per_rev": P, "n_teeth": Z}
    dom = F.NarrowbandDemodulation(**kw).fit(X).transform(X)
    np.testing.assert_array_equal(dom[0], F.NarrowbandDemodulation(harmonic=1, **kw).fit(X).transform(X)[0])
    np.testing.assert_array_equal(dom[1], F.NarrowbandDemodulation(harmonic=3, **kw).fit(X).transform(X)[1])
    assert next(iter(F.NarrowbandDemodulation(**kw).fit(X).get_feature_names_out())) == "demod_dom_am_kurtosis"
    with pytest.raises(ValueError, match="harmonic"):
        F.NarrowbandDemodulation(harmonic="largest", **kw).fit(X)


def test_na4_star_uses_healthy_training_records_only():
    """NA4* = m4(r) / M̃2², M̃2 from the label-0 records (oracle residual by full FFT; tol 1e-8)."""
    cracked = gear_records(3, crack=1.0, seed=2)
    healthy = gear_records(4, crack=0.0, seed=6)
    X = np.vstack([healthy[:2], cracked, healthy[2:]])
    y = np.r_[0, 0, 1, 1, 1, 0, 0]
    base = np.mean([np.var(oracle_residual(oracle_tsa(r))) for r in healthy])
    est = F.get("na4_star", **SYNC).fit(X, y)
    assert est.baseline_m2_ == pytest.approx(base, rel=1e-10)
    r = [oracle_residual(oracle_tsa(v)) for v in cracked]
    np.testing.assert_allclose(est.transform(cracked)[:, 0], [np.mean((v - v.mean()) ** 4) / base**2 for v in r],
                               rtol=1e-8)
    # NA4 fitted on everything (cracked included) has a larger baseline, hence a smaller value
    na4 = F.get("na4", **SYNC).fit(X).transform(cracked)[:, 0]
    assert np.all(est.transform(cracked)[:, 0] > 1.2 * na4)


# ------------------------------------------------------------------------------ energy operator

def test_teager_kaiser_tone_and_loop():
    """ψ[A cos(Ωn + ϕ)] = A² sin²Ω exactly (tol 1e-12 relative); the circular and plain forms
    against a Python loop; EOP = scipy kurtosis of the looped ψ (tol 1e-12)."""
    n = np.arange(1000)
    for amp, om in ((1.0, 0.3), (2.5, 1.1)):
        psi = S.teager_kaiser(amp * np.cos(om * n + 0.4))
        np.testing.assert_allclose(psi, amp**2 * np.sin(om) ** 2, rtol=1e-12)
    x = np.random.default_rng(0).standard_normal((2, 300))
    loop = np.array([[r[i] ** 2 - r[i - 1] * r[(i + 1) % r.size] for i in range(r.size)] for r in x])
    np.testing.assert_allclose(S.teager_kaiser(x, circular=True), loop, rtol=1e-12)
    np.testing.assert_allclose(S.teager_kaiser(x), loop[:, 1:-1], rtol=1e-12)
    X = gear_records(2, crack=1.0)
    s = [oracle_tsa(r) for r in X]
    got = F.get("energy_operator", **SYNC).fit(X).transform(X)[:, 0]
    want = [scipy.stats.kurtosis([v[i] ** 2 - v[i - 1] * v[(i + 1) % v.size] for i in range(v.size)], fisher=False)
            for v in s]
    np.testing.assert_allclose(got, want, rtol=1e-10)


# ------------------------------------------------------------------------------ wavelet packets

def test_wavelet_packet_energies_against_pywavelets_tree():
    """Against pywt.WaveletPacket(...).get_level(L, "freq") record by record (tol 1e-12); Parseval
    for a length divisible by 2^L (tol 1e-12); a tone lands in its band (frequency order)."""
    x = np.random.default_rng(1).standard_normal((3, 1024))
    for wavelet, level in (("db4", 3), ("sym5", 2)):
        e = S.wavelet_packet_energies(x, wavelet, level, relative=False)
        for i, r in enumerate(x):
            wp = pywt.WaveletPacket(r, wavelet, mode="periodization", maxlevel=level)
            np.testing.assert_allclose(e[i], [np.sum(nd.data**2) for nd in wp.get_level(level, "freq")], rtol=1e-12)
        np.testing.assert_allclose(e.sum(axis=1), np.sum(x**2, axis=1), rtol=1e-12)
    t = np.arange(1024)
    for band in range(8):       # centre of band k of level 3: (k + 0.5)/16 cycles per sample
        tone = np.cos(2 * np.pi * (band + 0.5) / 16 * t)
        rel = S.wavelet_packet_energies(tone, "db8", 3)
        assert np.argmax(rel) == band
        assert rel[band] > 0.5  # non-ideal filters: achieved >= 0.78
    est = F.get("wavelet_packets", **SYNC)
    X = gear_records(2)
    r = np.array([oracle_residual(oracle_tsa(v)) for v in X])
    np.testing.assert_allclose(est.fit(X).transform(X), S.wavelet_packet_energies(r), rtol=1e-10)
    assert list(est.get_feature_names_out()[:2]) == ["residual_wp_energy_b0", "residual_wp_energy_b1"]


# ------------------------------------------------------------------------------ envelope, kurtogram

def test_squared_envelope_spectrum_of_an_am_tone():
    """x = (1 + m cos 2πf_m t) cos 2πf_c t: SES = 1 + m²/2 at DC, 2m at f_m, m²/2 at 2f_m (exact
    on bins; tol 1e-12); band analytic signal = scipy.signal.hilbert of the band-passed x (1e-12)."""
    fs, n, m = 50e3, 5000, 0.3
    t = np.arange(n) / fs
    fm, fc = 40.0, 6000.0
    x = (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t + 0.2) + 0.5 * np.cos(2 * np.pi * 15e3 * t)
    _f, ses = S.squared_envelope_spectrum(x, fs, (4000.0, 8000.0))
    for freq, want in ((0.0, 1 + m * m / 2), (fm, 2 * m), (2 * fm, m * m / 2), (3 * fm, 0.0)):
        assert ses[round(float(freq * n / fs))] == pytest.approx(want, abs=1e-12)
    k = np.abs(np.fft.fftfreq(n, 1 / fs))
    bp = np.real(np.fft.ifft(np.where((k >= 4000) & (k < 8000), np.fft.fft(x), 0)))
    np.testing.assert_allclose(S.band_analytic(x, fs, (4000.0, 8000.0)), scipy.signal.hilbert(bp), atol=1e-12)
    est = F.get("envelope_spectrum", fs=fs, shaft_frequency=fm, band=(4000.0, 8000.0))
    got = est.fit(x[None]).transform(x[None])[0]
    np.testing.assert_allclose(got, [2 * m / (1 + m * m / 2), (m * m / 2) / (1 + m * m / 2), 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="band"):
        S.band_analytic(x, fs, (8000.0, 4000.0))


def _hilbert_sk(x, nb, j):
    """Oracle SK of band j of nb: integer band edges on the full FFT, scipy.signal.hilbert at full rate."""
    n = x.size
    k = np.abs(np.rint(np.fft.fftfreq(n, 1.0 / n))).astype(int)
    sel = (2 * nb * k >= j * n) & ((2 * nb * k < (j + 1) * n) | (j == nb - 1)) & (k != 0)
    c2 = np.abs(scipy.signal.hilbert(np.real(np.fft.ifft(np.where(sel, np.fft.fft(x), 0))))) ** 2
    return np.mean(c2**2) / np.mean(c2) ** 2 - 2


@pytest.mark.parametrize("n", [4096, 2501])
def test_kurtogram_matches_full_rate_hilbert_oracle(n):
    """Every band of the 1/3-binary grid against the full-rate scipy-hilbert envelope: the decimated
    envelope on 2m points is exact (achieved 3e-15; tol 1e-10), even and odd record lengths."""
    rng = np.random.default_rng(3)
    fs = 50e3
    x = rng.standard_normal(n) + 3 * np.sin(2 * np.pi * 9000 * np.arange(n) / fs) * (np.arange(n) % 512 < 40)
    kg = S.kurtogram(x, fs, 4)
    grid = kurtogram_grid(4)
    assert [lv for lv, _ in grid] == [0, 1, 1.6, 2, 2.6, 3, 3.6, 4]            # Antoni's levels
    assert [nb for _, nb in grid] == [1, 2, 3, 4, 6, 8, 12, 16]
    for r, (_, nb) in enumerate(grid):
        got = kg.kurtosis[0, r, :nb]
        want = [_hilbert_sk(x, nb, j) for j in range(nb)]
        np.testing.assert_allclose(got, want, atol=1e-10)
        assert np.all(np.isnan(kg.kurtosis[0, r, nb:]))


def test_spectral_kurtosis_known_values():
    """Known answers: Gaussian noise → 0 (the estimator's standard deviation is 2/√M for M
    independent envelope samples: kurtogram bands of >= 4096 bins, every one within 0.3, achieved
    0.07; STFT bins, M ≈ 1000 frames, within 0.5, achieved 0.31; means achieved 0.004–0.006, tol
    0.05); a tone → −1 (exact: tol 1e-9); Gaussian band
    noise gated by g → 2⟨g⁴⟩/⟨g²⟩² − 2 with a floor (achieved 1.4 %, tol 5 %), and the best band
    holds the gated band."""
    fs = 50e3
    rng = np.random.default_rng(0)
    noise = rng.standard_normal((8, 2**16))
    kg = S.kurtogram(noise, fs, 3)
    assert abs(np.nanmean(kg.kurtosis)) < 0.05
    assert np.nanmax(np.abs(kg.kurtosis)) < 0.3
    _f, sk = S.spectral_kurtosis(noise, fs, 256)
    inner = sk[:, 5:-5]
    assert abs(np.mean(inner)) < 0.05
    assert np.max(np.abs(inner)) < 0.5
    t = np.arange(2**14) / fs
    tone = np.cos(2 * np.pi * (fs / 256 * 40) * t + 0.3)
    _, sk_tone = S.spectral_kurtosis(tone, fs, 256)
    np.testing.assert_allclose(sk_tone[39:42], -1.0, atol=1e-9)
    kt = S.kurtogram(tone, fs, 4)
    assert np.nanmax(np.abs(kt.kurtosis + 1)) < 1e-9          # only the tone's bands are not empty
    n = 2**16
    ph = (np.arange(n) % 4096) / 4096
    g = np.where(ph < 0.5, np.sin(np.pi * ph / 0.5) ** 2, 0.0)
    X = np.fft.rfft(np.random.default_rng(5).standard_normal((16, n)), axis=1)
    fb = np.fft.rfftfreq(n, 1 / fs)
    X[:, (fb < 9375) | (fb >= 12500)] = 0                    # level 3, band 3
    band = np.fft.irfft(X, n, axis=1)
    s2 = np.mean(band**2)
    y = band * g + np.sqrt(0.01 * s2) * np.random.default_rng(6).standard_normal((16, n))
    w2 = 0.01 * s2 / 8                                        # the floor's power inside one band of 8
    theory = 2 * np.mean((g**2 * s2 + w2) ** 2) / (np.mean(g**2) * s2 + w2) ** 2 - 2
    kg = S.kurtogram(y, fs, 3)
    assert np.mean(kg.kurtosis[:, -1, 3]) == pytest.approx(theory, rel=0.05)
    best = kg.best()
    assert np.all((best["f_lo"] < 12500) & (best["f_hi"] > 9375))


def test_kurtogram_features_find_the_resonance_of_the_cracked_tooth():
    """The 9 kHz ringing once per revolution (gear_records): best band holds 9 kHz, SK >> 0, the
    envelope spectrum shows the shaft order; healthy records: SK near 0, no shaft-order line."""
    cracked, healthy = gear_records(3, crack=1.0, seed=1), gear_records(3, crack=0.0, seed=2)
    kf = F.get("kurtogram", fs=FS).fit(cracked)
    kc = dict(zip(kf.get_feature_names_out(), kf.transform(cracked).T, strict=True))
    kh = dict(zip(kf.get_feature_names_out(), kf.transform(healthy).T, strict=True))
    lo, hi = kc["sk_centre_hz"] - kc["sk_bandwidth_hz"] / 2, kc["sk_centre_hz"] + kc["sk_bandwidth_hz"] / 2
    assert np.all((lo <= 9000) & (hi > 9000))
    assert np.all(kc["sk_max"] > 10)
    assert np.all(kh["sk_max"] < 1)
    es = F.get("envelope_spectrum", fs=FS, shaft_frequency=FR).fit(cracked)
    assert np.all(es.transform(cracked)[:, 0] > 10 * es.transform(healthy)[:, 0])


# ------------------------------------------------------------------------------ one pass, crack, NaN

def test_diagnostic_features_equal_the_single_transformers():
    X = gear_records(5, crack=0.5)
    est = F.get("diagnostic", fs=FS, shaft_frequency=FR, n_teeth=Z, chunk_size=2).fit(X)
    col = dict(zip(est.get_feature_names_out(), est.transform(X).T, strict=True))
    assert len(col) == 26
    parts = [F.get("demodulation", **SYNC), F.get("energy_operator", **SYNC),
             F.get("energy_operator", signal="residual", **SYNC), F.get("wavelet_packets", **SYNC),
             F.get("kurtogram", fs=FS), F.get("envelope_spectrum", fs=FS, shaft_frequency=FR)]
    for p in parts:
        vals = p.fit(X).transform(X)
        for name, v in zip(p.get_feature_names_out(), vals.T, strict=True):
            np.testing.assert_allclose(col[name], v, rtol=1e-12, err_msg=name)
    std = F.get("standard", **SYNC).fit(X)
    scol = dict(zip(std.get_feature_names_out(), std.transform(X).T, strict=True))
    np.testing.assert_allclose(col["residual_m2"], scol["residual_rms"] ** 2, rtol=1e-12)
    np.testing.assert_allclose(col["residual_m4"] / col["residual_m2"] ** 2, scol["residual_kurtosis"], rtol=1e-12)


def test_crack_raises_the_diagnostic_indicators():
    """Not a tautology: modulated (cracked) records score far above healthy ones."""
    healthy, cracked = gear_records(3, crack=0.0), gear_records(3, crack=1.0, seed=1)
    est = F.get("diagnostic", fs=FS, shaft_frequency=FR, n_teeth=Z).fit(healthy)
    h = dict(zip(est.get_feature_names_out(), est.transform(healthy).T, strict=True))
    c = dict(zip(est.get_feature_names_out(), est.transform(cracked).T, strict=True))
    for name in ("demod_dom_am_kurtosis", "demod_dom_pm_peak", "demod_dom_fm_peak", "residual_energy_operator_kurtosis",
                 "sk_max", "ses_order1", "residual_m4"):
        assert np.min(c[name]) > 3 * np.max(h[name]), name
    # the modulation is centred at θ = 0.2 rad: tooth 0.8 from the record start
    np.testing.assert_allclose(c["demod_dom_pm_peak_tooth"], 0.2 * Z / (2 * np.pi), atol=0.2)


def test_bad_records_give_flagged_nan_rows_and_no_division_warning():
    """Issue 11 item 7: a constant record, a NaN record, an inf record and a record whose revolutions
    cancel (its TSA is exactly zero) → NaN rows, one FeatureWarning naming each record and its
    reason, no RuntimeWarning."""
    X = gear_records(6, crack=0.5)
    X[1] = 3.0
    X[2, 100] = np.nan
    X[4, 7] = np.inf
    r = np.random.default_rng(9).standard_normal(SPR)
    X[5] = np.r_[r, -r, np.zeros(SPR)]
    for name in ("standard", "diagnostic", "rms", "kurtosis"):
        kw = {} if name in ("rms", "kurtosis") else SYNC
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            out = F.get(name, **kw).fit(X).transform(X)
        runtime = [w for w in rec if issubclass(w.category, RuntimeWarning)]
        assert not runtime, [str(w.message) for w in runtime]
        msgs = [str(w.message) for w in rec if issubclass(w.category, F.FeatureWarning)]
        text = " ".join(msgs)
        assert "record 1: constant record" in text
        assert "record 2: 1 non-finite sample(s) (first nan at sample 100)" in text
        assert "record 4: 1 non-finite sample(s) (first inf at sample 7)" in text
        assert np.all(np.isnan(out[[1, 2, 4]]))
        assert np.all(np.isfinite(out[[0, 3]]))
        if name in ("standard", "diagnostic"):
            assert "record 5: " in text
            assert "not finite" in text
            assert np.isnan(out[5]).any()
    assert F.check_records(X[:1]) == {}
    with pytest.raises(ValueError, match="no usable record"), pytest.warns(F.FeatureWarning):
        F.get("na4", **SYNC).fit(X[1:3])
