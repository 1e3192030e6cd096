"""Narrowband amplitude and phase demodulation of a synchronous signal (McFadden 1986).

A time-synchronous average s of P points per revolution is periodic, so its DFT bin k is shaft
order k.  Around the mesh harmonic of order c = h·Z (Z teeth) the meshing vibration is modelled as

    s_c(θ) = A (1 + a(θ)) cos(c·θ + φ0 + φ(θ)),

the tooth-to-tooth amplitude modulation a and phase modulation φ (rad) of a localised fault
(McFadden, "Detecting fatigue cracks in gears by amplitude and phase demodulation of the meshing
vibration", J. Vib. Acoust. Stress Reliab. Des. 108 (1986) 165–170).  Demodulation:

1. band-pass: keep orders c − B .. c + B (``half_band`` B < Z/2 excludes the neighbouring mesh
   harmonics) and form the analytic signal z(θ) = (2/P) Σ_{k=c−B}^{c+B} S_k e^{jkθ}, S the DFT
   of s (positive orders doubled, negative ones dropped; a component A cos(kθ + ϕ) gives
   A e^{j(kθ+ϕ)});
2. complex envelope e(θ) = z(θ)·e^{−jcθ} (orders −B..B);
3. amplitude |e| = A(1 + a), phase arg e = φ0 + φ (unwrapped; the mean and the whole turns that
   a record may wind over one revolution removed), phase derivative dφ/dθ = Im(ē·e′)/|e|² with e′
   the exact spectral derivative of the band-limited envelope (rad/rad: the instantaneous
   deviation from order c).

The envelope |z| of the band-passed signal is also the input of NB4 (Zakrajsek et al. 1993).
Exact for modulations band-limited to ±B orders (a crack's modulation spread over about one
tooth has most of its content below Z/2 orders).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ._checks import as_records, restore


@dataclass(frozen=True)
class Demodulated:
    """Narrowband demodulation of records of P points per revolution (each (n_records, P), or (P,)).

    amplitude : |e|, the envelope of the band-passed signal (unit of the signal)
    phase : φ (rad), mean removed
    phase_rate : dφ/dθ (rad/rad)
    envelope : e, the complex envelope (orders −B..B)
    carrier_order, half_band : c = h·Z and B (orders)
    """

    amplitude: np.ndarray
    phase: np.ndarray
    phase_rate: np.ndarray
    envelope: np.ndarray
    carrier_order: int
    half_band: int


def check_band(points_per_rev: int, carrier_order: int, half_band: int) -> tuple[int, int]:
    """Validate carrier order c and half band B for P points: 1 <= B < c and c + B < P/2."""
    c = v.integer("carrier_order", carrier_order, lo=1)
    b = v.integer("half_band", half_band, lo=1)
    if b >= c:
        raise ValueError(f"half_band = {b} must be smaller than carrier_order = {c}")
    if c + b >= points_per_rev / 2:
        raise ValueError(f"carrier_order + half_band = {c + b} must be below the Nyquist order "
                         f"{points_per_rev / 2:g} of {points_per_rev} points per revolution")
    return c, b


def complex_envelope(spectrum: np.ndarray, n: int, carrier_order: int, half_band: int) -> np.ndarray:
    """Complex envelope e (…, n) from an rfft ``spectrum`` (…, n//2+1) of records of n points.

    Orders c−B..c+B shifted to −B..B, positive orders doubled (step 2 of the module docstring).
    """
    c, b = carrier_order, half_band
    full = np.zeros((*spectrum.shape[:-1], n), dtype=np.complex128)
    band = 2.0 * spectrum[..., c - b: c + b + 1]
    full[..., : b + 1] = band[..., b:]          # orders 0..B
    full[..., n - b:] = band[..., :b]           # orders −B..−1
    return np.fft.ifft(full, axis=-1)


def demodulate_envelope(e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(|e|, φ, dφ/dθ) of complex envelopes e (…, P), one revolution each (steps 3 of the docstring)."""
    n = e.shape[-1]
    amp = np.abs(e)
    ph = np.unwrap(np.angle(e), axis=-1)
    closing = np.angle(np.exp(1j * (ph[..., :1] - ph[..., -1:])))       # step back to the start
    turns = (ph[..., -1:] - ph[..., :1] + closing) / (2 * np.pi)        # whole turns over the revolution
    ph = ph - np.rint(turns) * (2 * np.pi) * np.arange(n) / n
    ph = ph - ph.mean(axis=-1, keepdims=True)
    k = np.fft.fftfreq(n, 1.0 / n)                                      # integer orders
    de = np.fft.ifft(1j * k * np.fft.fft(e, axis=-1), axis=-1)          # de/dθ
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.imag(np.conj(e) * de) / (amp * amp)
    return amp, ph, rate


def narrowband_demodulation(s, carrier_order: int, half_band: int) -> Demodulated:
    """Amplitude and phase modulation of the synchronous record(s) ``s`` around order ``carrier_order``.

    ``s`` is (n_records, P) or (P,); the carrier order is h·Z, the band ±``half_band`` orders (see
    the module docstring).

    ``s`` holds exactly one revolution per row (a TSA); orders are DFT bins.
    """
    sa, one_d = as_records("s", s, min_length=8)
    n = sa.shape[1]
    c, b = check_band(n, carrier_order, half_band)
    e = complex_envelope(np.fft.rfft(sa, axis=1), n, c, b)
    amp, ph, rate = demodulate_envelope(e)
    return Demodulated(restore(amp, one_d), restore(ph, one_d), restore(rate, one_d), restore(e, one_d), c, b)


__all__ = ["Demodulated", "check_band", "complex_envelope", "demodulate_envelope", "narrowband_demodulation"]
