"""Array checks shared by the signal and feature code (private).

Every check raises ``ValueError`` naming the field, what was received and what is allowed, so that
a wrong shape or a NaN never travels downstream silently.
"""

from __future__ import annotations

import numpy as np


def as_records(name: str, x, *, min_length: int = 2) -> tuple[np.ndarray, bool]:
    """Return ``x`` as a float64 array of shape (n_records, n_samples) and whether it was 1-D.

    Accepts (n_samples,) or (n_records, n_samples); rejects other shapes, non-numeric data,
    NaN/inf, and records shorter than ``min_length`` samples.
    """
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(x).__name__}: {exc}") from None
    if a.ndim not in (1, 2):
        raise ValueError(f"{name} must have shape (n_samples,) or (n_records, n_samples), "
                         f"got shape {a.shape}")
    one_d = a.ndim == 1
    a2 = a[None, :] if one_d else a
    if a2.shape[0] < 1:
        raise ValueError(f"{name} must hold at least one record, got shape {a.shape}")
    if a2.shape[1] < min_length:
        raise ValueError(f"{name} must have at least {min_length} samples per record, "
                         f"got {a2.shape[1]} (shape {a.shape})")
    bad = ~np.isfinite(a2)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name} must be finite, got {a2[idx]!r} at index {idx if not one_d else idx[1]}")
    return a2, one_d


def restore(a: np.ndarray, one_d: bool) -> np.ndarray:
    """Undo the leading record axis added by :func:`as_records` for 1-D input."""
    return a[0] if one_d else a


def samples_per_rev(fs: float, shaft_frequency: float, *, tol: float = 1e-6) -> int:
    """Samples per revolution fs / shaft_frequency as an integer, or ``ValueError`` if it is not (nearly) one."""
    from .. import _validate as v
    fs = v.positive("fs", fs)
    fr = v.positive("shaft_frequency", shaft_frequency)
    r = fs / fr
    n = round(float(r))
    if n < 2 or abs(r - n) > tol * max(r, 1.0):
        raise ValueError(f"fs / shaft_frequency = {r!r} must be an integer >= 2 for synchronous "
                         "processing without a tachometer; resample to the angle domain first "
                         "(gearbench.signals.angular_resample)")
    return n
