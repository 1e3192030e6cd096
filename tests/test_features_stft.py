"""Segment STFT (seed Paper VI): contact blocks, third-peak definition, resolution findings."""

import math

import numpy as np
import pytest

from gearbench import features as F
from gearbench.features.stft import block_peak_frequencies, matrix_pencil, peak_frequency

FS = 200e3
SPR = 5000


def test_contact_segments_set_a():
    seg = F.contact_segments(1.63, 25)
    assert seg.n_blocks == 50
    e = seg.sample_edges(SPR)
    lengths = np.diff(e)
    assert set(lengths[0::2]) == {126}
    assert set(lengths[1::2]) == {74}  # 0.63 ms / 0.37 ms at 200 kHz
    assert e[0] == 0
    assert e[-1] == SPR
    assert seg.kind[:2] == ("double", "single")
    assert list(np.flatnonzero(seg.cracked)) == [0, 1, 2]                # tooth 0 in contact on [0, CR/Z)
    np.testing.assert_allclose(seg.edges[1], 0.63 / 25)
    with pytest.raises(ValueError, match="contact_ratio"):
        F.contact_segments(2.1, 25)
    user = F.segments_from_edges([0, 126, 200, 5000], samples_per_rev=SPR)
    assert user.n_blocks == 3
    with pytest.raises(ValueError, match="edges must increase"):
        F.segments_from_edges([0.0, 0.5, 0.4, 1.0])


def test_third_peak_definition():
    f = np.arange(0, 20001, 100.0)
    amp = np.zeros_like(f)
    for f0, a in [(2000, 1.0), (5000, 0.5), (8000, 0.8), (12000, 0.3), (15000, 0.01)]:
        amp += a * np.exp(-0.5 * ((f - f0) / 300) ** 2)
    assert peak_frequency(f, amp) == 8000                       # third from the low end
    assert peak_frequency(f, amp, band=(3000, 20000), rank=1) == 5000
    assert peak_frequency(f, amp, band=(3000, 20000)) == 12000
    # 15 kHz has prominence 0.01 < 5 % of the band maximum: not a peak; so no 4th peak in that band
    assert math.isnan(peak_frequency(f, amp, band=(3000, 20000), rank=4))
    assert peak_frequency(f, amp, band=(3000, 20000), rank=4, prominence=0.001) == 15000


def tone(f0, n=74, phase=0.3):
    return np.cos(2 * np.pi * f0 * np.arange(n) / FS + phase)


def _one_block(y, method, band=(5000, 20000), rank=1, **kw):
    """Peak of block 0 of a 'revolution' made of y and as many zeros."""
    rev = np.r_[y, np.zeros(y.size)]
    seg = F.segments_from_edges([0, y.size, 2 * y.size], samples_per_rev=2 * y.size)
    return block_peak_frequencies(rev[None], FS, 2 * y.size, seg, method=method, band=band, rank=rank,
                                  **kw)[0, 0]


def test_resolution_fft_grid_hides_small_shifts():
    """Finding: a 74-sample block FFT has a 2703 Hz grid; 8000, 8002 and 8050 Hz all read 8108 Hz."""
    got = {f0: _one_block(tone(f0), "fft") for f0 in (8000.0, 8002.0, 8050.0)}
    assert FS / 74 == pytest.approx(2702.7, abs=0.1)  # noqa: SIM300 — FS is a constant, not a literal; approx goes on the right
    assert np.allclose(list(got.values()), 3 * FS / 74, rtol=1e-12)


def test_resolution_zoom_locates_but_does_not_resolve():
    z = {f0: _one_block(tone(f0), "zoom") for f0 in (8000.0, 8050.0)}
    assert z[8050.0] - z[8000.0] == pytest.approx(50.0, abs=2.0)      # shift recovered by zero padding
    assert abs(z[8000.0] - 8000.0) < 20.0                              # small bias (image leakage)
    # two tones 1 kHz apart (mesh-harmonic spacing): one merged peak between them, not two
    pair = tone(8000.0) + tone(9000.0, phase=1.1)
    f1 = _one_block(pair, "zoom")
    assert 8200 < f1 < 8800
    assert math.isnan(_one_block(pair, "zoom", rank=2, band=(5000, 12000)))


def test_resolution_matrix_pencil_resolves():
    pair = tone(8000.0) + tone(9000.0, phase=1.1)
    f, a, alpha = matrix_pencil(pair, FS, 2)
    np.testing.assert_allclose(f, [8000.0, 9000.0], atol=1e-3)
    np.testing.assert_allclose(a, [1.0, 1.0], atol=1e-6)
    damped = np.exp(-2000 * np.arange(74) / FS) * tone(8050.0)
    f, a, alpha = matrix_pencil(damped, FS, 1)
    assert f[0] == pytest.approx(8050.0, abs=1e-3)
    assert alpha[0] == pytest.approx(2000.0, rel=1e-6)
    assert _one_block(pair, "pencil", rank=2, n_components=2) == pytest.approx(9000.0, abs=1e-3)


def test_pencil_noise_close_to_cramer_rao():
    """20 dB SNR in one 74-sample block: std of the pencil estimate vs the CRLB (17.3 Hz)."""
    rng = np.random.default_rng(1)
    n = 74
    snr = 100.0
    crlb = FS * math.sqrt(12 / ((2 * math.pi) ** 2 * snr * n * (n**2 - 1)))
    est = []
    for _ in range(200):
        y = tone(8000.0, phase=rng.uniform(0, 2 * math.pi)) + math.sqrt(0.5 / snr) * rng.standard_normal(n)
        est.append(matrix_pencil(y, FS, 1)[0][0])
    sd = np.std(est)
    assert crlb == pytest.approx(17.3, abs=0.1)
    assert crlb * 0.7 < sd < crlb * 1.6      # 200 trials: std known to ±10 %; estimator near-efficient


def synthetic_revolutions(n_records, n_revs, shift, noise, seed):
    """Block-wise tones: 9 kHz in double-contact blocks, 8 kHz in single ones, the cracked tooth's blocks
    moved by ``shift`` Hz (the FRF third peak moves down when the mesh stiffness drops)."""
    rng = np.random.default_rng(seed)
    seg = F.contact_segments(1.63, 25)
    e = seg.sample_edges(SPR)
    rev = np.zeros(SPR)
    for b in range(seg.n_blocks):
        f0 = (9000.0 if seg.kind[b] == "double" else 8000.0) + (shift if seg.cracked[b] else 0.0)
        rev[e[b]:e[b + 1]] = tone(f0, e[b + 1] - e[b], phase=0.1 * b)
    x = np.tile(rev, (n_records, n_revs))
    return x + noise * rng.standard_normal(x.shape)


def test_segment_stft_shift_detects_crack_blocks():
    healthy = synthetic_revolutions(2, 3, 0.0, 0.0, 0)
    cracked = synthetic_revolutions(2, 3, -300.0, 0.0, 1)
    kw = {"band": (5000, 20000), "rank": 1}
    pencil = F.get("segment_stft_shift", method="pencil", n_components=1, **kw).fit(healthy)
    s = pencil.transform(cracked)
    assert s.shape == (2, 50)
    np.testing.assert_allclose(s[:, :3], -300.0, atol=1.0)
    np.testing.assert_allclose(s[:, 3:], 0.0, atol=1e-3)
    assert list(pencil.get_feature_names_out()[:2]) == ["shift_b00_double", "shift_b01_single"]
    # the seed's FFT (no padding): a 300 Hz shift stays inside one 1.6 / 2.7 kHz bin -> reads 0
    seed = F.get("segment_stft_shift", method="fft", synchronous_average=False, **kw).fit(healthy)
    assert np.all(seed.transform(cracked) == 0.0)
    zoom = F.get("segment_stft_shift", method="zoom", **kw).fit(healthy)
    np.testing.assert_allclose(zoom.transform(cracked)[:, :3], -300.0, atol=30.0)


def test_synchronous_average_reduces_estimator_noise():
    healthy = synthetic_revolutions(1, 16, 0.0, 0.0, 0)
    noisy = synthetic_revolutions(4, 16, 0.0, 0.07, 5)        # ~20 dB per block
    kw = {"method": "pencil", "n_components": 1, "band": (5000, 20000), "rank": 1}
    one = F.get("segment_stft_shift", synchronous_average=False, **kw).fit(healthy).transform(noisy)
    avg = F.get("segment_stft_shift", synchronous_average=True, **kw).fit(healthy).transform(noisy)
    # std over blocks and records: averaging 16 revolutions should divide it by about 4
    ratio = np.nanstd(one) / np.nanstd(avg)
    assert 2.5 < ratio < 6.5


def test_segment_stft_bad_input():
    x = synthetic_revolutions(1, 1, 0.0, 0.0, 0)
    with pytest.raises(ValueError, match="method"):
        F.get("segment_stft_shift", method="wavelet").fit(x)
    with pytest.raises(ValueError, match="fewer than one revolution"):
        F.get("segment_stft_shift").fit(x[:, :1000])
    with pytest.raises(ValueError, match="band"):
        F.get("segment_stft_shift", band=(9000, 8000)).fit(x)
    with pytest.raises(ValueError, match="too short"):
        matrix_pencil(np.ones(10), FS, 6)
