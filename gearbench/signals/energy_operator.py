"""Teager–Kaiser energy operator.

ψ[x](n) = x(n)² − x(n−1)·x(n+1)   (Kaiser, "On a simple algorithm to calculate the 'energy' of a
signal", ICASSP 1990).  For x(n) = A cos(Ωn + ϕ) it is the constant A²·sin²Ω, so it tracks the
product of amplitude and frequency; a short impact (a cracked tooth entering mesh) makes it spike.
The gear-diagnostic indicator built on it (Ma 1995; Lebold et al. 2000 review) is the kurtosis of
ψ of the synchronous signal.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_records, restore


def teager_kaiser(x, *, circular: bool = False) -> np.ndarray:
    """ψ[x](n) = x(n)² − x(n−1)·x(n+1) along the last axis.

    ``circular``: the record is one period (a TSA): neighbours wrap around and the output has the
    record's length N; otherwise n = 1..N−2 (length N − 2).
    """
    xa, one_d = as_records("x", x, min_length=3)
    if circular:
        out = xa * xa - np.roll(xa, 1, axis=1) * np.roll(xa, -1, axis=1)
    else:
        out = xa[:, 1:-1] ** 2 - xa[:, :-2] * xa[:, 2:]
    return restore(out, one_d)


__all__ = ["teager_kaiser"]
