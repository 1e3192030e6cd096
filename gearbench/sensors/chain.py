"""Sensor and acquisition chain: accelerometer, anti-alias filter, ADC, tachometer, background noise.

From the housing acceleration a(t) (m/s², :mod:`.transfer`) to what an acquisition system stores:

1. background vibration: coloured noise added to a (other machines, flow, the test bed), a
   1/f^β spectrum of declared RMS (m/s²) over the analysis band;
2. accelerometer: sensitivity S (V per m/s²) and its mounted resonance, a second-order
   response H = S / (1 − (f/f_r)² + i·f/(Q·f_r)) (piezoelectric accelerometers: e.g. the
   Brüel & Kjær *Piezoelectric Accelerometers and Vibration Preamplifiers* handbook, ch. 2 and 4);
3. anti-alias filter: an analogue Butterworth low-pass of order n at ``cutoff``·fs (before the ADC);
4. electrical noise: white voltage noise of declared RMS (V) at the ADC input, and an optional
   pick-up of the electrical line frequency (amplitude in V, random phase);
5. ADC: decimation from the simulation rate to one of the standard rates (12.8, 25.6, 51.2 kHz;
   the ideal digital decimation filter of a sigma-delta converter: the bins below its Nyquist frequency),
   range ±V_max and b bits (round to the nearest code); samples beyond the range are held at the
   range and **flagged** (``clipped`` counts them per channel), as an acquisition system does;
6. tachometer: a once-per-revolution pulse channel (TTL, 0/5 V) whose rising edges are at the
   times where the pinion angle crosses 2π·k + φ_tach, displaced by a normal pulse jitter of
   declared RMS (s); the edge is a linear ramp of ``rise_time`` (so that a threshold crossing
   interpolated between samples recovers the edge time).

The stored channels are in m/s² (the ADC codes divided by the nominal sensitivity, as acquisition
software does), with the chain's description in ``metadata``.  Steps 1–4 are applied in the frequency
domain of the zero-padded record (exact responses at every frequency bin).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import numpy as np

#: standard sampling rates of vibration acquisition systems (Hz)
STANDARD_RATES = (12800.0, 25600.0, 51200.0)
TACHO_HIGH = 5.0


@dataclass(frozen=True)
class ChainSettings:
    """Declared sensor and acquisition parameters (SI); ``fs`` the ADC rate (Hz, one of :data:`STANDARD_RATES`).

    The ADC rate has no default here: it is the recorded rate of the dataset (the settings table's
    ``dataset.fs``), passed by :meth:`gearbench.datasets.spec.FieldSettings.config`.
    """

    fs: float
    sensitivity: float = 0.0102           # V/(m/s²): 100 mV/g
    mounted_resonance: float = 28e3       # Hz (stud mount)
    resonance_q: float = 30.0
    aa_order: int = 8
    aa_cutoff: float = 0.4                # × fs
    adc_range: float = 5.0                # ± V
    adc_bits: int = 24
    background_rms: float = 0.5           # m/s² in [20 Hz, fs/2]
    background_slope: float = 1.0         # β of 1/f^β
    electrical_rms: float = 20e-6         # V
    tacho_jitter: float = 2e-6            # s RMS
    tacho_angle: float = 0.0              # rad
    tacho_width: float = 0.05             # fraction of a revolution at high
    rise_time: float = 4.0                # in samples of fs
    line_hz: float = 50.0                 # Hz, electrical line frequency
    line_amplitude: float = 0.0           # V at the ADC input (0: none)

    def __post_init__(self):
        if self.fs not in STANDARD_RATES:
            raise ValueError(f"fs = {self.fs!r} Hz must be one of the standard rates {list(STANDARD_RATES)}")
        for name, lo, hi in (("sensitivity", 0.0, 10.0), ("mounted_resonance", 0.0, 1e6), ("resonance_q", 0.5, 1e4),
                             ("aa_cutoff", 0.05, 0.5), ("adc_range", 0.0, 1e3), ("background_rms", -1e-300, 1e4),
                             ("background_slope", -1e-300, 3.0), ("electrical_rms", -1e-300, 1.0),
                             ("tacho_jitter", -1e-300, 1e-2), ("tacho_width", 0.0, 0.5), ("rise_time", 2.0, 100.0),
                             ("line_hz", 0.0, 1000.0), ("line_amplitude", -1e-300, 10.0)):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and lo < val <= hi):
                raise ValueError(f"{name} = {val!r} must lie in ({max(lo, 0.0):g}, {hi:g}]")
        for name, lo, hi in (("aa_order", 1, 16), ("adc_bits", 8, 32)):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or not lo <= val <= hi:
                raise ValueError(f"{name} = {val!r} must be an integer in [{lo}, {hi}]")


@dataclass(frozen=True)
class Acquired:
    """What the acquisition stores: channels (n_sensors, n) in m/s², tachometer (n,) in V, fs (Hz).

    ``pulse_times``: the tachometer's true (jittered) edge times (s); ``clipped``: samples held at the
    ADC range per channel; ``metadata``: sensors, units, chain settings.
    """

    channels: np.ndarray
    tacho: np.ndarray
    fs: float
    pulse_times: np.ndarray
    clipped: np.ndarray
    metadata: dict = field(default_factory=dict)


def accelerometer_response(f, st: ChainSettings) -> np.ndarray:
    """V per m/s² of the mounted accelerometer at frequencies ``f`` (Hz)."""
    r = np.asarray(f, dtype=float) / st.mounted_resonance
    return st.sensitivity / (1.0 - r * r + 1j * r / st.resonance_q)


def antialias_response(f, st: ChainSettings) -> np.ndarray:
    """Analogue Butterworth low-pass of order ``aa_order`` at ``aa_cutoff``·fs, at ``f`` (Hz)."""
    from scipy.signal import butter, freqs

    b, a = butter(st.aa_order, 2 * np.pi * st.aa_cutoff * st.fs, analog=True)
    return freqs(b, a, 2 * np.pi * np.asarray(f, dtype=float))[1]


def tacho_channel(times: np.ndarray, n: int, fs: float, period: np.ndarray, st: ChainSettings) -> np.ndarray:
    """Pulse train (V): high for ``tacho_width`` of the local revolution ``period`` after each edge time.

    Rising and falling edges are linear ramps of ``rise_time`` samples centred on the edge times.
    """
    t = np.arange(n) / fs
    out = np.zeros(n)
    tr = st.rise_time / fs
    for te, per in zip(times, period, strict=True):
        tf = te + st.tacho_width * per
        lo, hi = np.searchsorted(t, [te - tr, tf + tr])
        seg = t[lo:hi]
        up = np.clip((seg - te) / tr + 0.5, 0.0, 1.0)
        down = np.clip((tf - seg) / tr + 0.5, 0.0, 1.0)
        out[lo:hi] = np.maximum(out[lo:hi], TACHO_HIGH * np.minimum(up, down))
    return out


@lru_cache(maxsize=16)
def _chain_response(nfft: int, fs_sim: float, st: ChainSettings) -> np.ndarray:
    """Accelerometer × anti-alias response at the rfft bins of ``nfft`` samples at ``fs_sim`` (read-only)."""
    from scipy.fft import rfftfreq

    f = rfftfreq(nfft, 1.0 / fs_sim)
    h = accelerometer_response(f, st) * antialias_response(f, st)
    h.setflags(write=False)
    return h


def _background_spectrum(nfft: int, fs: float, rms: float, slope: float, f_hi: float, rng, n_ch: int,
                         f_lo: float = 20.0) -> np.ndarray:
    """The rfft spectra (n_ch, nfft//2 + 1) of Gaussian noise ∝ 1/f^slope on [f_lo, f_hi], expected RMS ``rms``."""
    from scipy.fft import rfftfreq

    f = rfftfreq(nfft, 1.0 / fs)
    amp = np.where((f >= f_lo) & (f <= f_hi), np.maximum(f, f_lo) ** (-0.5 * slope), 0.0)
    w = np.full(f.size, 2.0)
    w[0] = 1.0
    if nfft % 2 == 0:
        w[-1] = 1.0
    power = float(np.sum(w * 2.0 * amp * amp)) / nfft ** 2     # E[mean x²] of irfft, Parseval
    scale = rms / math.sqrt(power) if power > 0 else 0.0
    return scale * amp * (rng.standard_normal((n_ch, f.size)) + 1j * rng.standard_normal((n_ch, f.size)))


def fft_length(n_sim: int, fs_sim: float, st: ChainSettings) -> int:
    """Length m (at the ADC rate) of the chain's transforms of ``n_sim`` samples at ``fs_sim``: 10 ms padded."""
    from scipy.fft import next_fast_len

    dec = round(fs_sim / st.fs)
    return next_fast_len(-(-(n_sim + int(fs_sim * 0.01)) // dec), real=True)


def acquire(accel: np.ndarray, fs_sim: float, profile, st: ChainSettings, rng: np.random.Generator,
            sensors=(), t0: float = 0.0, background_rms: float | None = None, spectrum=None) -> Acquired:
    """Run the chain on the housing acceleration ``accel`` (n_sensors, n) (m/s²) sampled at ``fs_sim``.

    ``fs_sim`` must be an integer multiple of ``st.fs``; ``profile`` (:class:`.operating.SpeedProfile`)
    gives the pinion angle for the tachometer; the first sample of ``accel`` is at its time ``t0`` (s),
    the stored times count from there.  ``background_rms`` overrides ``st.background_rms`` (m/s²);
    ``spectrum``: ``rfft(accel, fft_length(...)·decimation)`` when already computed (shared by recordings).
    """
    from scipy.fft import irfft, rfft

    accel = np.atleast_2d(np.asarray(accel, dtype=float))
    ratio = fs_sim / st.fs
    dec = round(ratio)
    if dec < 1 or abs(ratio - dec) > 1e-9 * ratio:
        raise ValueError(f"fs_sim = {fs_sim!r} Hz must be an integer multiple of the ADC rate fs = {st.fs!r} Hz")
    if not np.all(np.isfinite(accel)):
        raise ValueError("accel has non-finite values")
    n_sim = accel.shape[1]
    m = fft_length(n_sim, fs_sim, st)
    nfft = m * dec
    h = _chain_response(nfft, float(fs_sim), st)[:m // 2 + 1]
    if spectrum is None:
        spectrum = rfft(accel, nfft, axis=-1)
    elif spectrum.shape != (accel.shape[0], nfft // 2 + 1):
        raise ValueError(f"spectrum has shape {spectrum.shape}, expected {(accel.shape[0], nfft // 2 + 1)}")
    bg_rms = st.background_rms if background_rms is None else float(background_rms)
    if not (math.isfinite(bg_rms) and bg_rms >= 0):
        raise ValueError(f"background_rms = {bg_rms!r} m/s² must be finite and >= 0")
    # the background RMS is declared over [20 Hz, fs/2] of the ADC rate; the decimation keeps the bins below
    # the ADC's Nyquist frequency (the digital decimation filter of a sigma-delta converter, ideal)
    bg = _background_spectrum(m, st.fs, bg_rms, st.background_slope, st.fs / 2, rng, accel.shape[0])
    volts = irfft(h * (spectrum[:, :m // 2 + 1] / dec + bg), m, axis=-1)[:, :-(-n_sim // dec)]
    volts = volts + st.electrical_rms * rng.standard_normal(volts.shape)
    if st.line_amplitude > 0:
        tt = np.arange(volts.shape[1]) / st.fs
        volts = volts + st.line_amplitude * np.sin(2 * np.pi * st.line_hz * tt + rng.uniform(0, 2 * np.pi))
    lsb = 2.0 * st.adc_range / 2 ** st.adc_bits
    codes = np.round(volts / lsb)
    top = 2 ** (st.adc_bits - 1) - 1
    clipped = np.sum((codes > top) | (codes < -top - 1), axis=1)
    codes = np.minimum(np.maximum(codes, -top - 1), top)   # held at the range, flagged in ``clipped``
    channels = codes * lsb / st.sensitivity
    n = channels.shape[1]
    t_end = (n - 1) / st.fs
    k0 = math.ceil((float(profile.angle(t0)) - st.tacho_angle) / (2 * np.pi))
    k1 = math.floor((float(profile.angle(t0 + t_end)) - st.tacho_angle) / (2 * np.pi))
    true = profile.times_of_angle(2 * np.pi * np.arange(k0, k1 + 1) + st.tacho_angle)
    period = 2 * np.pi / profile.speed(true)
    true = true - t0
    times = true + st.tacho_jitter * rng.standard_normal(true.size)
    tacho = tacho_channel(times, n, st.fs, period, st)
    meta = {"units": "m/s^2", "tacho_units": "V", "fs": st.fs, "chain": asdict(st),
            "sensors": [{"name": s.name, "bearing": s.bearing, "direction_rad": s.direction} for s in sensors],
            "tacho_pulses_per_rev": 1, "clipped": [int(c) for c in clipped]}
    return Acquired(channels=channels, tacho=tacho, fs=st.fs, pulse_times=times, clipped=clipped, metadata=meta)
