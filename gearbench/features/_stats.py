"""Vectorised statistical indicators along the last axis (private; documented in :mod:`.statistical`).

All moments are of the mean-removed record, m_j = (1/N) Σ (x − x̄)^j.
"""

from __future__ import annotations

import numpy as np


def central_moments(x: np.ndarray, orders=(2, 3, 4)) -> dict:
    """{j: m_j} for j in ``orders`` (subset of 2, 3, 4, 6, 8), each of shape x.shape[:-1]."""
    z = x - x.mean(axis=-1, keepdims=True)
    z2 = z * z
    out = {2: z2.mean(axis=-1)}
    if 3 in orders:
        out[3] = (z2 * z).mean(axis=-1)
    if {4, 6, 8} & set(orders):
        z4 = z2 * z2
        out[4] = z4.mean(axis=-1)
        if 6 in orders:
            out[6] = (z4 * z2).mean(axis=-1)
        if 8 in orders:
            out[8] = (z4 * z4).mean(axis=-1)
    return out


def rms(x):
    """sqrt(m2): RMS of the mean-removed record (seed definition)."""
    return np.sqrt(central_moments(x, (2,))[2])


def kurtosis(x):
    """m4 / m2² = N Σ(x−x̄)⁴ / (Σ(x−x̄)²)² (non-excess; Gaussian → 3)."""
    m = central_moments(x, (2, 4))
    return m[4] / m[2] ** 2


def skewness(x):
    """m3 / m2^1.5 (biased estimator, = scipy.stats.skew(bias=True))."""
    m = central_moments(x, (2, 3))
    return m[3] / m[2] ** 1.5


def peak(x):
    """Peak max |x − x̄|."""
    return np.max(np.abs(x - x.mean(axis=-1, keepdims=True)), axis=-1)


def peak_to_peak(x):
    """Peak-to-peak max x − min x."""
    return np.max(x, axis=-1) - np.min(x, axis=-1)


def crest_factor(x):
    """Crest factor peak / RMS = max|x − x̄| / sqrt(m2)."""
    return peak(x) / rms(x)


def m6a(x):
    """N² Σ(d−d̄)⁶ / (Σ(d−d̄)²)³ = m6 / m2³ (Martin 1989)."""
    m = central_moments(x, (2, 6))
    return m[6] / m[2] ** 3


def m8a(x):
    """N³ Σ(d−d̄)⁸ / (Σ(d−d̄)²)⁴ = m8 / m2⁴ (Martin 1989)."""
    m = central_moments(x, (2, 8))
    return m[8] / m[2] ** 4
