"""Envelope analysis: analytic signal of a frequency band and the squared-envelope spectrum.

Band-limited analytic signal by FFT (an ideal, zero-phase band-pass; circular, so exact for a
record of whole periods):  z = IDFT(2·X_b for f_lo <= f_b < f_hi, b > 0; 0 elsewhere), which for
x = A cos(2πft + ϕ) with f on a bin inside the band gives A e^{j(2πft+ϕ)}.

Squared envelope |z|² and its spectrum (SES; Randall, Antoni & Chobsaard 2001; Antoni & Randall
2006): a fault that modulates the band once per revolution puts SES lines at the shaft orders.
``squared_envelope_spectrum`` returns the single-sided amplitude spectrum of |z|² (see
:mod:`.spectrum`): for x = (1 + m cos 2πf_m t) cos 2πf_c t, |z|² = (1 + m²/2) + 2m cos 2πf_m t +
(m²/2) cos 4πf_m t, so the SES reads 1 + m²/2 at DC, 2m at f_m and m²/2 at 2f_m.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as v
from ._checks import as_records, restore
from .spectrum import amplitude_spectrum


def check_frequency_band(band, fs: float, name: str = "band") -> tuple[float, float]:
    """(f_lo, f_hi) in Hz with 0 <= f_lo < f_hi <= fs/2; None → the whole band (0, fs/2)."""
    if band is None:
        return 0.0, fs / 2
    try:
        lo, hi = band
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (f_lo, f_hi) in Hz, got {band!r}") from None
    lo = v.real(f"{name}[0]", lo, lo=0.0)
    hi = v.real(f"{name}[1]", hi, lo=0.0, hi=fs / 2)
    if lo >= hi:
        raise ValueError(f"{name} = ({lo:g}, {hi:g}) Hz: need f_lo < f_hi")
    return lo, hi


def band_mask(n: int, fs: float, lo, hi) -> np.ndarray:
    """Boolean rfft-bin mask (…, n//2+1) of f_lo <= f_b < f_hi.

    f_hi = fs/2 includes Nyquist; DC out; ``lo``/``hi`` may be arrays (one band per record).
    """
    f = np.fft.rfftfreq(n, 1.0 / fs)
    lo = np.asarray(lo, dtype=np.float64)[..., None]
    hi = np.asarray(hi, dtype=np.float64)[..., None]
    m = (f >= lo) & ((f < hi) | ((hi >= fs / 2) & (f <= hi)))
    m[..., 0] = False
    return m


def analytic_from_spectrum(spectrum: np.ndarray, mask: np.ndarray, n: int) -> np.ndarray:
    """Analytic signal (…, n) of the bins ``mask`` of an rfft ``spectrum`` of records of n samples."""
    full = np.zeros((*spectrum.shape[:-1], n), dtype=np.complex128)
    m = spectrum.shape[-1]
    full[..., :m] = np.where(mask, 2.0 * spectrum, 0.0)
    if n % 2 == 0:
        full[..., m - 1] *= 0.5          # the Nyquist bin is its own negative image
    return np.fft.ifft(full, axis=-1)


def band_analytic(x, fs: float, band=None) -> np.ndarray:
    """Analytic signal of ``x`` (n,) or (n_records, n) restricted to ``band`` = (f_lo, f_hi) Hz."""
    xa, one_d = as_records("x", x, min_length=4)
    fs = v.positive("fs", fs)
    lo, hi = check_frequency_band(band, fs)
    n = xa.shape[1]
    return restore(analytic_from_spectrum(np.fft.rfft(xa, axis=1), band_mask(n, fs, lo, hi), n), one_d)


def squared_envelope_spectrum(x, fs: float, band=None) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies (Hz), single-sided amplitude spectrum of |z|²), z = :func:`band_analytic` (x, band)."""
    z = band_analytic(x, fs, band)
    n = z.shape[-1]
    return np.fft.rfftfreq(n, 1.0 / v.positive("fs", fs)), amplitude_spectrum(np.abs(z) ** 2)


__all__ = ["analytic_from_spectrum", "band_analytic", "band_mask", "check_frequency_band",
           "squared_envelope_spectrum"]
