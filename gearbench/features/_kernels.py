"""numba kernels of the feature layer (private).  float64 arrays, scalar loop bounds."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def band_peak(amp, lo, hi, rank, prominence):
    """Index of the ``rank``-th spectral peak of every row of ``amp`` (n_rows, m) in bins lo..hi.

    Same definition as :func:`gearbench.features.stft.peak_frequency`: local maxima as
    ``scipy.signal.find_peaks`` finds them (a sample higher than its left neighbour, followed by a
    possibly flat run and then a lower sample; the peak is the middle (left + right) // 2 of the
    run), kept when the peak lies in [lo, hi] and its prominence (``scipy.signal.peak_prominences``
    without a window: height above the higher of the two lowest points reached on each side before
    a higher sample or the end) is at least ``prominence`` × max(amp[lo..hi]); ordered by index.
    Returns (n_rows,) int64, −1 where a row has fewer such peaks or the band is empty.
    """
    n, m = amp.shape
    out = np.full(n, -1, dtype=np.int64)
    if lo > hi or m < 3:
        return out
    for r in range(n):
        x = amp[r]
        ref = x[lo]
        for i in range(lo + 1, hi + 1):
            if x[i] > ref:
                ref = x[i]
        thr = prominence * ref
        found = 0
        i = 1
        while i < m - 1:
            if x[i - 1] < x[i]:
                ahead = i + 1
                while ahead < m - 1 and x[ahead] == x[i]:
                    ahead += 1
                if x[ahead] < x[i]:
                    peak = (i + ahead - 1) // 2
                    if peak > hi:
                        break
                    if peak >= lo:
                        h = x[peak]
                        left_min = h
                        j = peak
                        while j >= 0 and x[j] <= h:
                            if x[j] < left_min:
                                left_min = x[j]
                            j -= 1
                        right_min = h
                        j = peak
                        while j <= m - 1 and x[j] <= h:
                            if x[j] < right_min:
                                right_min = x[j]
                            j += 1
                        if h - max(left_min, right_min) >= thr:
                            found += 1
                            if found == rank:
                                out[r] = peak
                                break
                    i = ahead
            i += 1
    return out
