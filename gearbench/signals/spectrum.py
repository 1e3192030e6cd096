"""Single-sided amplitude spectrum of records (rectangular window).

A(f_b) = 2|X_b| / N for 0 < b < N/2 (A(0) = |X_0|/N, and the Nyquist bin of an even N not doubled),
f_b = b·fs/N: a sinusoid of amplitude c whose frequency falls on a bin reads exactly c.
"""

from __future__ import annotations

import numpy as np


def amplitude_spectrum(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """2|rfft(x)|/N along ``axis`` (DC and Nyquist bins not doubled)."""
    n = x.shape[axis]
    a = np.moveaxis(np.abs(np.fft.rfft(x, axis=axis)) * (2.0 / n), axis, -1)
    a[..., 0] *= 0.5
    if n % 2 == 0:
        a[..., -1] *= 0.5
    return np.moveaxis(a, -1, axis)
