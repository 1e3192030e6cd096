"""Segment STFT of seed Paper VI: block spectra on the contact segments and the third-peak shift.

Blocks
------
One pinion revolution is cut into non-overlapping blocks whose edges are the changes in the
number of tooth pairs in contact.  With contact ratio CR (1 < CR < 2) and Z pinion teeth, mesh
cycle i (i = 0..Z−1, of length 1/Z revolution; the simulator's tooth i enters mesh at 2π·i/Z) holds

    double contact on [i, i + CR − 1)/Z   then   single contact on [i + CR − 1, i + 1)/Z

(:func:`contact_segments`).  Set A (CR = 1.63, Z = 25, 5000 samples per revolution at 200 kHz):
126-sample double blocks (0.63 ms) and 74-sample single blocks (0.37 ms), 50 blocks.  The cracked
tooth 0 is in contact during [0, CR/Z) revolution: blocks 0, 1 and 2.  Edges may also be given
directly (fractions of a revolution, or sample indices) to follow a computed mesh-stiffness pattern.

Third peak
----------
:func:`peak_frequency` defines it: among the local maxima of the amplitude spectrum (a sample, or the
middle of a flat plateau, higher than both neighbours: ``scipy.signal.find_peaks``),
keep those inside the band [f_lo, f_hi] (Hz, inclusive) whose prominence is at least
``prominence`` × the largest amplitude in the band; order them by increasing frequency; the
``rank``-th (1-based, default 3) is "the third peak".  NaN when the band holds fewer peaks.  The
seed's third peak is the third FRF peak (it holds the sixth mode, the one Km moves most); since
those frequencies come from the simulator, the band is a parameter (default: 0 to fs/2).

Frequency resolution (measured at fs = 200 kHz, N = 74; held by tests/test_features_stft.py)
--------------------------------------------------------------------------------------------
- FFT of the block ("fft", the seed): bin spacing fs/N = 2703 Hz (74 samples; 1587 Hz for the
  126-sample double blocks).  The peak frequency can only take those values: a tone at 8000,
  8002 or 8050 Hz reads 8108 Hz every time, so a 2 Hz or a 50 Hz shift is invisible; only a shift
  that moves the peak to another bin (about a bin, ~2.7 kHz) shows.
- Zero padding ("zoom", nfft = 8192 → 24.4 Hz grid, Hann window, parabolic interpolation)
  samples the *same* DTFT more finely.  It removes the grid quantisation (8000 / 8002 / 8050 Hz
  read 7987 / 7989 / 8038 Hz: the shifts are recovered to ~1 Hz, with a −13 Hz bias from the
  leakage of the negative-frequency image this close to DC) but does **not** improve the
  resolution: two equal tones 1 kHz apart (the mesh-harmonic spacing) give one peak midway;
  4 kHz apart still one peak (Hann main lobe ±2·fs/N = ±5.4 kHz); 5.4 kHz apart two peaks,
  each ~500 Hz off.  With the rectangular window the zero-padded sidelobes (−13 dB) are
  local maxima and would be counted as "peaks", hence Hann by default.
- Matrix pencil ("pencil", Hua & Sarkar 1990, ``n_components`` real damped modes) resolves all
  of those pairs exactly when noise-free, and a damped tone too.
- Noise, 20 dB SNR in the block, one 8 kHz tone: std of the estimate 29.5 Hz (zoom), 18 Hz
  (pencil with the right model order; outliers appear when the order is overestimated), against
  a Cramér–Rao bound of 17 Hz.  Averaging the same block over R revolutions divides it by √R, so
  resolving a 2 Hz shift at 1 Hz standard deviation needs R ≈ 300 revolutions at 20 dB (the
  seed's single revolution cannot): ``synchronous_average=True`` averages all complete
  revolutions of a record before the block spectra (the TSA, which also removes non-synchronous
  content).  Bias, not noise, then limits "fft" and "zoom" (the neighbouring components).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from sklearn.utils.validation import check_is_fitted

from .. import _validate as v
from ..signals._checks import as_records
from ..signals._checks import samples_per_rev as _spr
from .base import SignalFeature

METHODS = ("fft", "zoom", "pencil")


@dataclass(frozen=True)
class ContactSegments:
    """Blocks of one revolution.

    ``edges`` (n_blocks+1,) fractions of a revolution from 0 to 1; ``kind[i]`` "double"/"single" (or
    "block" for user edges); ``cycle[i]`` the mesh cycle index (the tooth that entered mesh at its
    start); ``cracked[i]`` True if pinion tooth 0 is in contact.
    """

    edges: np.ndarray
    kind: tuple
    cycle: np.ndarray
    cracked: np.ndarray

    @property
    def n_blocks(self) -> int:
        """Number of blocks."""
        return len(self.kind)

    def sample_edges(self, samples_per_rev: int) -> np.ndarray:
        """Edges as sample indices round(edge · samples_per_rev), strictly increasing."""
        e = np.rint(self.edges * samples_per_rev).astype(np.int64)
        if np.any(np.diff(e) < 2):
            raise ValueError(f"samples_per_rev = {samples_per_rev} leaves a block shorter than 2 samples")
        return e


def contact_segments(contact_ratio: float = 1.63, n_teeth: int = 25) -> ContactSegments:
    """Double/single contact blocks of one revolution for 1 < CR < 2 (see the module docstring)."""
    cr = v.real("contact_ratio", contact_ratio, lo=1.0, hi=2.0, lo_open=True, hi_open=True)
    z = v.integer("n_teeth", n_teeth, lo=1)
    edges = np.empty(2 * z + 1)
    edges[0:-1:2] = np.arange(z) / z
    edges[1::2] = (np.arange(z) + cr - 1.0) / z
    edges[-1] = 1.0
    kind = tuple(("double", "single")[i % 2] for i in range(2 * z))
    cycle = np.repeat(np.arange(z), 2)
    cracked = edges[:-1] < cr / z - 1e-12
    return ContactSegments(edges, kind, cycle, cracked)


def segments_from_edges(edges, samples_per_rev: int | None = None) -> ContactSegments:
    """User block edges, validated.

    User block edges: fractions of a revolution in [0, 1] (floats), or, with ``samples_per_rev``,
    sample indices; strictly increasing.
    """
    e = np.asarray(edges, dtype=np.float64)
    if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)):
        raise ValueError(f"edges must be a finite 1-D array of at least 2 block edges, got shape {e.shape}")
    if samples_per_rev is not None:
        e = e / v.integer("samples_per_rev", samples_per_rev, lo=2)
    if np.any(np.diff(e) <= 0) or e[0] < 0 or e[-1] > 1 + 1e-12:
        raise ValueError(f"edges must increase strictly within one revolution [0, 1], got {e}")
    n = e.size - 1
    return ContactSegments(e, ("block",) * n, np.full(n, -1), np.zeros(n, dtype=bool))


# ------------------------------------------------------------------------------------------ peaks


def _select(freqs, amp, peaks, band, rank, prominence):
    from scipy.signal import peak_prominences
    lo, hi = band
    inband = (freqs >= lo) & (freqs <= hi)
    if not inband.any() or peaks.size == 0:
        return -1
    ref = amp[inband].max()
    prom = peak_prominences(amp, peaks)[0]
    sel = peaks[inband[peaks] & (prom >= prominence * ref)]
    return int(sel[rank - 1]) if sel.size >= rank else -1


def peak_frequency(freqs, amp, band=None, rank: int = 3, prominence: float = 0.05,
                   interpolate: bool = False) -> float:
    """Frequency (Hz) of the ``rank``-th spectral peak in ``band`` (definition: module docstring).

    With ``interpolate`` the maximum is refined by the vertex of the parabola through the peak
    sample and its two neighbours (on the amplitude), δ = ½(a₋ − a₊)/(a₋ − 2a₀ + a₊) bins.
    """
    from scipy.signal import find_peaks
    freqs = np.asarray(freqs, dtype=np.float64)
    amp = np.asarray(amp, dtype=np.float64)
    band = (0.0, math.inf) if band is None else band
    peaks, _ = find_peaks(amp)
    i = _select(freqs, amp, peaks, band, rank, prominence)
    if i < 0:
        return math.nan
    if not interpolate:
        return float(freqs[i])
    am, a0, ap = amp[i - 1], amp[i], amp[i + 1]
    den = am - 2 * a0 + ap
    d = 0.5 * (am - ap) / den if den < 0 else 0.0
    return float(freqs[i] + d * (freqs[1] - freqs[0]))


def matrix_pencil(y, fs: float, n_components: int = 6, pencil: int | None = None, dc: bool = False):
    """Matrix-pencil estimate of y[n] ≈ Σ_i c_i z_i^n with z_i = exp((−α_i + j2πf_i)/fs).

    Real signal: 2·``n_components`` exponentials (conjugate pairs), plus one real one for an offset
    or slow trend when ``dc``; pencil parameter L = N/3 by default.  Returns (f (Hz), amplitude,
    damping α (1/s)) of the components with f > 0, sorted by
    frequency; amplitude = 2|c_i|.
    """
    y = np.asarray(y, dtype=np.float64)
    n = y.size
    m = 2 * v.integer("n_components", n_components, lo=1) + (1 if dc else 0)
    L = pencil if pencil is not None else max(m, n // 3)
    if n - L < m or m > L:
        raise ValueError(f"block of {n} samples too short for n_components = {n_components} "
                         f"(needs n - pencil >= {m} and pencil >= {m})")
    idx = np.arange(n - L)[:, None] + np.arange(L + 1)[None, :]
    _, _, vh = np.linalg.svd(y[idx], full_matrices=False)
    V = vh[:m].T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])
    c = np.linalg.lstsq(z[None, :] ** np.arange(n)[:, None], y.astype(complex), rcond=None)[0]
    f = np.angle(z) * fs / (2 * math.pi)
    keep = f > fs / n / 100 if dc else f > 0     # with dc: drop the (near-)real offset term
    order = np.argsort(f[keep])
    return f[keep][order], 2 * np.abs(c[keep][order]), (-np.log(np.abs(z[keep])) * fs)[order]


def block_peak_frequencies(x, fs: float, samples_per_rev: int, segments: ContactSegments, *,
                           method: str = "fft", band=None, rank: int = 3, prominence: float = 0.05,
                           nfft: int | None = None, n_components: int = 6, window: str | None = None,
                           synchronous_average: bool = True, detrend: bool = True) -> np.ndarray:
    """Third-peak frequency (Hz) of every block: (n_records, n_blocks) (NaN where undefined).

    x (n_records, n_samples) holds >= 1 revolution starting at the tachometer pulse; with
    ``synchronous_average`` the complete revolutions are averaged first (the same block over R
    revolutions), else the first revolution is used (the seed).  Each block is mean-removed
    (``detrend``) for "fft"/"zoom"; "pencil" instead models the offset as one extra real
    exponential (mean removal of a short tone block leaves a step that biases the fit).
    Methods: "fft" (seed: rectangular window, FFT of the block length, no
    interpolation), "zoom" (Hann window, zero padded to ``nfft`` = 8192 by default, parabolic
    interpolation; the rectangular window's zero-padded sidelobes, −13 dB, would count as peaks),
    "pencil" (matrix pencil with ``n_components`` real modes; the peaks are the components with
    amplitude >= prominence × the largest one in band, ordered by frequency).  ``window`` (a
    ``scipy.signal.get_window`` name) overrides the window of "fft"/"zoom".
    """
    from scipy.signal import get_window
    fs = v.positive("fs", fs)
    xa, _ = as_records("x", x, min_length=samples_per_rev)
    v.choice("method", method, METHODS)
    rank = v.integer("rank", rank, lo=1)
    v.non_negative("prominence", prominence)
    if band is None:
        band = (0.0, fs / 2)
    else:
        if len(band) != 2:
            raise ValueError(f"band must be (f_lo, f_hi) in Hz, got {band!r}")
        band = (v.non_negative("band[0]", band[0]), v.positive("band[1]", band[1]))
        if band[0] >= band[1]:
            raise ValueError(f"band = {band}: need f_lo < f_hi")
    R = xa.shape[1] // samples_per_rev if synchronous_average else 1
    rev = xa[:, : R * samples_per_rev].reshape(xa.shape[0], R, samples_per_rev).mean(axis=1)
    e = segments.sample_edges(samples_per_rev)
    out = np.full((xa.shape[0], segments.n_blocks), np.nan)
    windows = {}
    for b in range(segments.n_blocks):
        blk = rev[:, e[b]: e[b + 1]]
        nb = blk.shape[1]
        if method == "pencil":
            for r in range(blk.shape[0]):
                f, a, _ = matrix_pencil(blk[r], fs, n_components, dc=detrend)
                inb = (f >= band[0]) & (f <= band[1])
                if inb.any():
                    fk = f[inb & (a >= prominence * a[inb].max())]
                    if fk.size >= rank:
                        out[r, b] = fk[rank - 1]
            continue
        if detrend:
            blk = blk - blk.mean(axis=1, keepdims=True)
        n_fft = nb if method == "fft" else (8192 if nfft is None else v.integer("nfft", nfft, lo=nb))
        if nb not in windows:
            win = window if window is not None else ("boxcar" if method == "fft" else "hann")
            windows[nb] = np.ones(nb) if win == "boxcar" else get_window(win, nb, fftbins=False)
        amp = np.abs(np.fft.rfft(blk * windows[nb], n=n_fft, axis=1))
        freqs = np.fft.rfftfreq(n_fft, 1.0 / fs)
        out[:, b] = _band_peak_frequencies(freqs, amp, band, rank, prominence, interpolate=method == "zoom")
    return out


def _band_peak_frequencies(freqs, amp, band, rank, prominence, interpolate):
    """:func:`peak_frequency` of every row of ``amp`` at once (numba kernel; same definition)."""
    from ._kernels import band_peak

    lo = int(np.searchsorted(freqs, band[0], side="left"))
    hi = int(np.searchsorted(freqs, band[1], side="right")) - 1
    idx = band_peak(np.ascontiguousarray(amp), lo, hi, int(rank), float(prominence))
    ok = idx >= 0
    f = np.full(amp.shape[0], np.nan)
    i = idx[ok]
    f[ok] = freqs[i]
    if interpolate and i.size:
        rows = np.flatnonzero(ok)
        am, a0, ap = amp[rows, i - 1], amp[rows, i], amp[rows, i + 1]
        den = am - 2 * a0 + ap
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.where(den < 0, 0.5 * (am - ap) / np.where(den < 0, den, 1.0), 0.0)
        f[ok] += d * (freqs[1] - freqs[0])
    return f


class SegmentSTFTShift(SignalFeature):
    """Shift of the third-peak frequency of every contact block against the healthy case (Hz).

    ``fit(X_healthy)`` stores ``reference_`` (n_blocks,), the mean healthy third-peak frequency of
    each block; ``transform(X)`` returns f_peak(X) − reference_ (n_records, n_blocks).  Blocks from
    ``edges`` (fractions of a revolution) if given, else :func:`contact_segments` (contact_ratio,
    n_teeth).  The other parameters are those of :func:`block_peak_frequencies`; ``method="fft"``
    with ``synchronous_average=False`` is the seed's version.
    """

    def __init__(self, fs=200e3, shaft_frequency=40.0, *, contact_ratio=1.63, n_teeth=25, edges=None,
                 method="fft", band=None, rank=3, prominence=0.05, nfft=None, n_components=6,
                 window=None, synchronous_average=True):
        self.fs = fs
        self.shaft_frequency = shaft_frequency
        self.contact_ratio = contact_ratio
        self.n_teeth = n_teeth
        self.edges = edges
        self.method = method
        self.band = band
        self.rank = rank
        self.prominence = prominence
        self.nfft = nfft
        self.n_components = n_components
        self.window = window
        self.synchronous_average = synchronous_average

    def _segments(self):
        if self.edges is not None:
            return segments_from_edges(self.edges)
        return contact_segments(self.contact_ratio, self.n_teeth)

    def _check_params(self, X):
        spr = _spr(self.fs, self.shaft_frequency)
        if X.shape[1] < spr:
            raise ValueError(f"X has {X.shape[1]} samples per record, fewer than one revolution ({spr})")
        v.choice("method", self.method, METHODS)
        self._segments().sample_edges(spr)

    def peak_frequencies(self, X):
        """Absolute third-peak frequencies (Hz), (n_records, n_blocks)."""
        return block_peak_frequencies(X, self.fs, _spr(self.fs, self.shaft_frequency), self._segments(),
                                      method=self.method, band=self.band, rank=self.rank,
                                      prominence=self.prominence, nfft=self.nfft,
                                      n_components=self.n_components, window=self.window,
                                      synchronous_average=self.synchronous_average)

    def _fit(self, X):
        f = self.peak_frequencies(X)
        ok = np.isfinite(f)
        cnt = ok.sum(axis=0)
        self.reference_ = np.where(cnt > 0, np.where(ok, f, 0.0).sum(axis=0) / np.maximum(cnt, 1), np.nan)

    def _compute(self, X):
        check_is_fitted(self, "reference_")
        return self.peak_frequencies(X) - self.reference_

    def _names(self):
        return [f"shift_b{i:02d}_{k}" for i, k in enumerate(self._segments().kind)]
