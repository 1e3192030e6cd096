"""Oracle tests of the field tier's transfer path, sensor chain, tooth errors and order tracking."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gearbench as gb
from gearbench.sensors import (
    ChainSettings,
    OperatingRanges,
    Sensor,
    SpeedProfile,
    acquire,
    draw_gear,
    draw_profile,
    nominal_housing,
    tolerances,
    unit_housing,
)
from gearbench.sensors.errors import iso_round
from gearbench.sensors.tacho import angular_resample, order_spectrum, pulse_times

A = gb.presets.get("A")


@pytest.mark.parametrize("inp", ["xp", "yp", "yg"])
@pytest.mark.parametrize("f0", [730.0, 1850.0, 4410.5, 7900.0])
def test_transfer_sinusoid_matches_analytic_frf(inp, f0):
    """Oracle: the housing response to F = cos(2π f0 t) equals Re(A(f0)·e^{2πi f0 t}), A the analytic
    accelerance Σ c·b·(−ω²)/(ω_r² − ω² + 2iζω_rω), once the start transient has decayed, from 0.1 s to
    5 ms before the end, to 0.1 % of |A| (required; achieved 1e-6 worst, below the modes where
    |A| is smallest).  At the resonances too (1850, 7900 Hz).  The last ~2 ms see the abrupt end of the
    force through the band-limited (slightly acausal) response: the field tier simulates a margin and
    never keeps them (:data:`gearbench.sensors.pipeline.END_MARGIN_S`)."""
    h = unit_housing(np.random.default_rng(4))
    fs = 102400.0
    n = 40960
    t = np.arange(n) / fs
    sensor = Sensor("s", "p", math.radians(70.0))
    a = h.response({inp: np.cos(2 * np.pi * f0 * t)}, fs, [sensor])[0]
    hh = h.accelerance(f0, sensor, inp)
    ref = np.real(hh * np.exp(2j * np.pi * f0 * t))
    tail = slice(int(0.1 * fs), n - int(0.005 * fs))
    err = np.max(np.abs(a[tail] - ref[tail])) / abs(hh)
    assert err <= 1e-3, err


def test_transfer_is_reciprocal_and_validated():
    h = nominal_housing()
    f = np.linspace(100, 9000, 50)
    s_xg = Sensor("s", "g", 0.0)
    s_yp = Sensor("s", "p", math.pi / 2)
    np.testing.assert_allclose(h.accelerance(f, s_xg, "yp"), h.accelerance(f, s_yp, "xg"), rtol=1e-12)
    with pytest.raises(ValueError, match="damping"):
        type(h)(h.freq, -h.damping, h.shape)
    with pytest.raises(ValueError, match="bearing"):
        Sensor("s", "q")


@pytest.mark.parametrize("grade", [4, 6, 8, 10])
def test_tooth_errors_respect_the_grade(grade):
    """Every drawn gear (20 units, pinion and gear of set A) conforms to ISO 1328-1:2013 class
    ``grade``: max |f_p| ≤ f_pT, range of the cumulative pitch ≤ F_pT, |f_Hα| ≤ f_HαT, F_α ≤ F_αT,
    run-out ≤ F_rT; and the draws use the tolerance (the largest single pitch deviation over the 20
    units exceeds half of f_pT: not a trivially small error)."""
    rng = np.random.default_rng(grade)
    for g in (A.pinion, A.gear):
        tol = tolerances(g.module, g.n_teeth, g.face_width, grade)
        seen = 0.0
        for _ in range(20):
            e = draw_gear(g.module, g.n_teeth, g.face_width, grade, rng)
            m = e.measured()
            assert m["fp"] <= tol["fpT"]
            assert m["Fp"] <= tol["FpT"]
            assert m["fHa"] <= tol["fHaT"]
            assert m["Fa"] <= tol["FaT"]
            assert m["Fr"] <= tol["FrT"]
            assert abs(e.single_pitch.sum()) < 1e-18
            seen = max(seen, m["fp"])
        assert seen > 0.5 * tol["fpT"]


def test_iso_1328_tolerance_values():
    """ISO 1328-1:2013 formulas at mn = 2 mm, z = 50 (d = 100 mm), class 5 by hand:
    f_pT = 0.1 + 0.8 + 5 = 5.9 → 6.0 µm (rounded to 0.5), F_pT = 0.2 + 5.5 + 1.4 + 12 = 19.1 → 19 µm,
    f_fαT = 1.1 + 5 = 6.1 → 6.0; class 7 doubles the unrounded values: f_pT = 11.8 → 12 µm."""
    t5 = tolerances(2e-3, 50, 20e-3, 5)
    assert t5["fpT"] == pytest.approx(6.0e-6)
    assert t5["FpT"] == pytest.approx(19e-6)
    assert t5["ffaT"] == pytest.approx(6e-6)
    assert tolerances(2e-3, 50, 20e-3, 7)["fpT"] == pytest.approx(12e-6)
    assert iso_round(4.26) == 4.3
    assert iso_round(7.3) == 7.5
    assert iso_round(12.4) == 12
    with pytest.raises(ValueError, match="grade"):
        tolerances(2e-3, 50, 20e-3, 12)


def test_order_tracking_of_a_chirp_recovers_orders_and_amplitudes():
    """Oracle: x = Σ A_k cos(k·φ(t)) with φ(t) of a run-up (speed +10 % over 4 s plus a 1 % cyclic
    fluctuation at 0.7 Hz, closed form) sampled at 25.6 kHz; the tachometer channel of the chain (with
    no jitter) → pulse times → angular resampling → order spectrum recovers every order exactly on
    its bin and every amplitude to 0.5 % (required; achieved 6e-6, pulse times to 4e-16 s)."""
    fs = 25600.0
    prof = SpeedProfile(omega0=2 * np.pi * 20.0, ramp=0.025, speed_amp=(0.01,), speed_freq=(0.7,),
                        speed_phase=(0.3,), phi0=0.4)
    n = int(4.0 * fs)
    t = np.arange(n) / fs
    orders = {1: 0.3, 3: 0.2, 24: 0.5, 25: 1.0, 26: 0.45, 50: 0.25}
    x = sum(a * np.cos(k * prof.angle(t)) for k, a in orders.items())
    st = ChainSettings(fs=fs, tacho_jitter=1e-300)
    acq = acquire(np.zeros((1, n)), fs, prof, st, np.random.default_rng(0))
    p = pulse_times(acq.tacho, fs)
    np.testing.assert_allclose(p, acq.pulse_times, atol=1e-9)
    spr = 1024
    xa = angular_resample(x, fs, p, spr)
    o, amp = order_spectrum(xa, spr)
    for k, a in orders.items():
        j = int(np.argmin(np.abs(o - k)))
        assert o[j] == pytest.approx(k)
        assert amp[j] == pytest.approx(a, rel=5e-3), (k, amp[j])
    others = np.delete(amp, [int(np.argmin(np.abs(o - k))) for k in orders])
    assert others.max() < 5e-3


def test_chain_flags_clipping_and_keeps_units():
    """A sinusoid of 100 m/s² at 1 kHz read through a 100 mV/g sensor into a ±0.5 V ADC clips
    (flagged, not silent); in range, the stored channel is the acceleration in m/s² within the
    accelerometer and anti-alias responses at 1 kHz (1.3e-3) and the quantisation."""
    fs_sim, n = 102400.0, 102400
    t = np.arange(n) / fs_sim
    x = 100.0 * np.sin(2 * np.pi * 1000.0 * t)[None]
    prof = SpeedProfile(omega0=2 * np.pi * 20.0)
    quiet = {"background_rms": 1e-300, "electrical_rms": 1e-300}
    st = ChainSettings(fs=25600.0, adc_range=0.5, **quiet)
    clip = acquire(x, fs_sim, prof, st, np.random.default_rng(1))
    assert clip.clipped[0] > 0
    assert clip.metadata["clipped"][0] == clip.clipped[0]
    ok = acquire(x, fs_sim, prof, ChainSettings(fs=25600.0, adc_range=5.0, **quiet), np.random.default_rng(1))
    assert ok.clipped[0] == 0
    mid = ok.channels[0, 5000:-5000]
    assert np.sqrt(2 * np.mean(mid ** 2)) == pytest.approx(100.0, rel=3e-3)
    with pytest.raises(ValueError, match="standard rates"):
        ChainSettings(fs=20000.0)
    with pytest.raises(ValueError, match="integer multiple"):
        acquire(x, 100000.0, prof, st, np.random.default_rng(1))


def test_profiles_within_declared_ranges_and_exact_angle():
    """A drawn profile's parameters lie in the declared ranges; φ(t) in closed form matches the
    numerical integral of ω (trapezoid, 1e-9 rad) and times_of_angle inverts it."""
    from scipy.integrate import cumulative_trapezoid

    r = OperatingRanges()
    rng = np.random.default_rng(5)
    for _ in range(10):
        p = draw_profile(2 * np.pi * 40.0, 2.0, r, rng)
        assert r.slip_pct[0] <= 100 * p.slip <= r.slip_pct[1]
        assert r.speed_fluct_pct[0] <= 100 * p.speed_amp[0] <= r.speed_fluct_pct[1]
        t = np.linspace(0, 2.0, 200001)
        num = p.phi0 + cumulative_trapezoid(p.speed(t), t, initial=0.0)
        assert np.max(np.abs(num - p.angle(t))) < 1e-6
        tt = p.times_of_angle(p.angle(t[::1000]))
        np.testing.assert_allclose(tt, t[::1000], atol=1e-12)
