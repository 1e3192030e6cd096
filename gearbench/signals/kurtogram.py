"""Spectral kurtosis and the fast kurtogram (Antoni 2006, 2007).

Spectral kurtosis of the complex envelope c of a frequency band (Antoni, "The spectral kurtosis:
a useful tool for characterising non-stationary signals", MSSP 20 (2006) 282–307):

    SK = ⟨|c|⁴⟩ / ⟨|c|²⟩² − 2,

0 for stationary Gaussian noise, −1 for a pure tone (constant envelope), 2/d − 2 for Gaussian
noise switched on a fraction d of the time, large for a train of short transients (a cracked
tooth's impacts exciting a resonance).

:func:`spectral_kurtosis` estimates SK(f) from a short-time Fourier transform (c(t) = the STFT at
frequency f, Hann window of ``nperseg`` samples).

:func:`kurtogram` evaluates SK on Antoni's 1/3-binary grid of bands ("Fast computation of the
kurtogram for the detection of transient faults", MSSP 21 (2007) 108–124): level k splits
[0, fs/2] into 2^k equal bands, the intermediate level k + 0.6 (k >= 1) into 3·2^(k−1), levels
0, 1, 1.6, 2, 2.6, …, n_levels.  Antoni computes the band envelopes with a tree of quasi-analytic
FIR filters and decimation; here each band is an ideal band-pass by FFT on the whole record (DFT
bins f_lo <= f_b < f_hi, DC excluded): the band's bins are shifted to baseband and transformed
back on L >= 2·m points (an FFT-friendly length) for a band of m bins, which is the envelope
sampled finely enough that the mean of |c|⁴ (a trigonometric polynomial of degree 2(m−1)) is
exact.  Same grid, same estimator,
sharper filters, circular ends (exact for records of whole periods).  The band with the largest
SK is the one to demodulate (Antoni & Randall 2006).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ._checks import as_records

#: smallest number of DFT bins per band at the finest level
MIN_BINS = 4
#: a band holding less than this fraction of the power of its level is empty (round-off): SK NaN
EMPTY_BAND = 1e-20


def spectral_kurtosis(x, fs: float, nperseg: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Spectral kurtosis from the STFT: (frequencies (Hz), SK).

    (frequencies (Hz), SK (n_records, n_freq) or (n_freq,)) from the STFT (Hann window, 3/4
    overlap, ``nperseg`` samples): SK(f) = ⟨|X(t,f)|⁴⟩_t / ⟨|X(t,f)|²⟩_t² − 2 (Antoni 2006, eq. 9
    without the finite-sample correction).  NaN at frequencies with no energy (DC after the mean).
    """
    from scipy.signal import stft

    xa, one_d = as_records("x", x, min_length=8)
    fs = v.positive("fs", fs)
    nperseg = v.integer("nperseg", nperseg, lo=8, hi=xa.shape[1] // 2)
    f, _, z = stft(xa - xa.mean(axis=1, keepdims=True), fs=fs, window="hann", nperseg=nperseg,
                   noverlap=3 * nperseg // 4, boundary=None, padded=False, axis=1)
    p = np.abs(z) ** 2
    m2 = p.mean(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        sk = np.where(m2 > 0, (p * p).mean(axis=-1) / np.where(m2 > 0, m2, 1.0) ** 2 - 2.0, np.nan)
    return f, (sk[0] if one_d else sk)


def kurtogram_grid(n_levels: int) -> list[tuple[float, int]]:
    """(level, number of bands) of the 1/3-binary grid: (0, 1), (1, 2), (1.6, 3), (2, 4), (2.6, 6) and so on."""
    n_levels = v.integer("n_levels", n_levels, lo=0)
    grid = [(0.0, 1)]
    for k in range(1, n_levels + 1):
        if k >= 2:
            grid.append((k - 0.4, 3 * 2 ** (k - 2)))
        grid.append((float(k), 2**k))
    return grid


@dataclass(frozen=True)
class Kurtogram:
    """SK of every band of the grid.

    ``kurtosis`` (n_records, n_rows, max_bands), NaN past a row's bands and in an empty band (power
    below ``EMPTY_BAND`` × that of its level); ``levels`` and ``n_bands`` (n_rows,); ``fs`` (Hz).
    """

    kurtosis: np.ndarray
    levels: np.ndarray
    n_bands: np.ndarray
    fs: float

    def band_edges(self, row, band) -> tuple[np.ndarray, np.ndarray]:
        """(f_lo, f_hi) in Hz of band ``band`` of grid row ``row`` (arrays broadcast)."""
        width = (self.fs / 2) / self.n_bands[np.asarray(row)]
        return np.asarray(band) * width, (np.asarray(band) + 1) * width

    def best(self) -> dict:
        """Band of the largest SK of each record.

        {"kurtosis", "level", "f_lo", "f_hi", "centre"} (arrays (n_records,); NaN for a record
        without a finite SK).
        """
        k = self.kurtosis.reshape(self.kurtosis.shape[0], -1)
        ok = np.isfinite(k).any(axis=1)
        flat = np.argmax(np.where(np.isfinite(k), k, -np.inf), axis=1)
        row, band = np.divmod(flat, self.kurtosis.shape[2])
        lo, hi = self.band_edges(row, band)
        nan = np.where(ok, 1.0, np.nan)
        return {"kurtosis": k[np.arange(k.shape[0]), flat] * nan, "level": self.levels[row] * nan,
                "f_lo": lo * nan, "f_hi": hi * nan, "centre": 0.5 * (lo + hi) * nan}


def max_levels(n_samples: int) -> int:
    """Largest ``n_levels`` leaving at least ``MIN_BINS`` DFT bins in each finest band."""
    return max(0, int(np.floor(np.log2(max(n_samples // 2, 1) / MIN_BINS))))


def kurtogram(x, fs: float, n_levels: int = 4, *, spectrum: np.ndarray | None = None) -> Kurtogram:
    """Fast kurtogram of x (n,) or (n_records, n) on levels 0 … ``n_levels`` (module docstring).

    ``spectrum``: rfft of the records, if already computed (the mean is ignored either way).
    """
    from scipy.fft import next_fast_len

    xa, _ = as_records("x", x, min_length=8)
    fs = v.positive("fs", fs)
    n = xa.shape[1]
    n_levels = v.integer("n_levels", n_levels, lo=0, hi=max_levels(n))
    spec = np.fft.rfft(xa, axis=1) if spectrum is None else spectrum
    if n % 2 == 0:                        # analytic signal: the Nyquist bin is not doubled like the others
        spec = spec.copy()
        spec[:, -1] *= 0.5
    grid = kurtogram_grid(n_levels)
    bins = np.arange(n // 2 + 1)
    max_b = max(nb for _, nb in grid)
    out = np.full((xa.shape[0], len(grid), max_b), np.nan)
    for r, (_, nb) in enumerate(grid):
        band = np.minimum(bins * 2 * nb // n, nb - 1)                # f_b / width, exact; Nyquist in the last
        band[0] = -1                                                  # DC excluded
        counts = np.bincount(band[1:], minlength=nb)
        first = np.searchsorted(band, np.arange(nb))                 # first bin of each band (bins sorted)
        m = int(counts.max())
        padded = np.zeros((xa.shape[0], nb, next_fast_len(2 * m)), dtype=np.complex128)
        for j in range(nb):
            padded[:, j, : counts[j]] = spec[:, first[j]: first[j] + counts[j]]
        c2 = np.abs(np.fft.ifft(padded, axis=-1)) ** 2
        m2 = c2.mean(axis=-1)
        live = m2 > EMPTY_BAND * m2.sum(axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[:, r, :nb] = np.where(live, (c2 * c2).mean(axis=-1) / np.where(live, m2, 1.0) ** 2 - 2.0, np.nan)
    return Kurtogram(out, np.array([lv for lv, _ in grid]), np.array([nb for _, nb in grid]), fs)


__all__ = ["EMPTY_BAND", "MIN_BINS", "Kurtogram", "kurtogram", "kurtogram_grid", "max_levels", "spectral_kurtosis"]
