"""Angular resampling from a tachometer angle and time-synchronous averaging (TSA).

Angle convention: ``angle`` is the pinion angle (rad) at each sample, strictly increasing (the
tachometer reading, unwrapped).  Revolution r is the angle interval [2π(k0 + r), 2π(k0 + r + 1)),
k0 = ceil(angle[0] / 2π), so every revolution starts at a multiple of 2π: the once-per-revolution
tachometer pulse, at which (simulator convention) the cracked tooth 0 enters mesh.  Only complete
revolutions are kept.

TSA over R revolutions (McFadden 1987):  s[j] = (1/R) Σ_r x(θ = 2π(k0 + r) + 2π j / P),
j = 0..P−1, P points per revolution (3600 by default, seed experimental chapter).

Suppression: a component at a non-integer order q (cycles per revolution) keeps the factor
|sin(πRq) / (R·sin(πq))| of its amplitude (→ 0 when Rq is an integer); uncorrelated noise keeps
a standard deviation σ/√R.  Resampling is by interpolation (cubic spline by default); it is
accurate for content well below the Nyquist order P/2 of the target grid and below fs/2: a
component above P/2 orders (72 kHz at 3600 points and 40 Hz) is aliased, so keep P·f_shaft/2
above the signal band or low-pass first.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as v
from ._checks import as_records, restore

TWO_PI = 2.0 * math.pi
METHODS = ("linear", "cubic")


def check_angle(angle, n_samples: int, n_records: int) -> tuple[np.ndarray, bool]:
    """Validate a tachometer angle: shape (n_samples,) shared or (n_records, n_samples), finite, strictly increasing.

    Returns it as a 2-D float64 array and whether it is shared.
    """
    a, shared = as_records("angle", angle)
    if a.shape[1] != n_samples or (not shared and a.shape[0] != n_records):
        raise ValueError(f"angle must have shape ({n_samples},) or ({n_records}, {n_samples}) to match x, "
                         f"got {np.shape(angle)}")
    d = np.diff(a, axis=1)
    if np.any(d <= 0):
        r, i = (int(j) for j in np.argwhere(d <= 0)[0])
        raise ValueError(f"angle must be strictly increasing (a monotone tachometer angle, rad); "
                         f"angle[{'' if shared else f'{r}, '}{i + 1}] = {a[r, i + 1]!r} <= previous "
                         f"{a[r, i]!r}")
    return a, shared


def _n_revs(theta0: float, theta_last: float, k0: int, points_per_rev: int) -> int:
    span = (theta_last - TWO_PI * k0) / TWO_PI + 1.0 / points_per_rev
    return math.floor(span + 1e-9)


def _resolve_n_revs(n_revs, avail: int, why: str) -> int:
    """``n_revs`` (all available revolutions when None), checked against the ``avail`` ones."""
    n_revs = avail if n_revs is None else n_revs
    n_revs = v.integer("n_revs", n_revs, lo=1)
    if avail < 1 or n_revs > avail:
        raise ValueError(f"n_revs = {n_revs}: {why}")
    return n_revs


def angular_resample(x, angle, points_per_rev: int = 3600, *, method: str = "cubic",
                     n_revs: int | None = None) -> np.ndarray:
    """Resample ``x`` onto a uniform pinion-angle grid of ``points_per_rev`` points per revolution.

    Parameters
    ----------
    x : array (n,) or (n_records, n)
    angle : array (n,) shared by all records, or (n_records, n); pinion angle (rad), strictly increasing.
    points_per_rev : int, >= 8
    method : "cubic" (not-a-knot cubic spline, default) or "linear".
    n_revs : int, optional
        Number of complete revolutions to return (default: all complete ones, the minimum over records).

    Returns
    -------
    array (n_revs, points_per_rev) for 1-D x, else (n_records, n_revs, points_per_rev); sample j of
    revolution r is at angle 2π(k0 + r) + 2π j / points_per_rev.
    """
    points_per_rev = v.integer("points_per_rev", points_per_rev, lo=8)
    v.choice("method", method, METHODS)
    xa, one_d = as_records("x", x, min_length=4)
    th, shared = check_angle(angle, xa.shape[1], xa.shape[0])
    k0 = np.ceil(th[:, 0] / TWO_PI - 1e-12).astype(np.int64)
    avail = min(_n_revs(th[i, 0], th[i, -1], int(k0[i]), points_per_rev) for i in range(th.shape[0]))
    n_revs = _resolve_n_revs(n_revs, avail, f"the tachometer angle covers only {avail} complete revolution(s) "
                             f"(from {th[:, 0].max():.6g} to {th[:, -1].min():.6g} rad)")
    grid = np.arange(n_revs * points_per_rev) * (TWO_PI / points_per_rev)
    out = np.empty((xa.shape[0], n_revs * points_per_rev))
    if method == "cubic":
        from scipy.interpolate import make_interp_spline
        if shared:
            out[:] = make_interp_spline(th[0], xa, k=3, axis=1)(grid + TWO_PI * k0[0])
        else:
            for i in range(xa.shape[0]):
                out[i] = make_interp_spline(th[i], xa[i], k=3)(grid + TWO_PI * k0[i])
    else:
        if shared:
            t = grid + TWO_PI * k0[0]
            j = np.clip(np.searchsorted(th[0], t, side="right") - 1, 0, th.shape[1] - 2)
            w = (t - th[0, j]) / (th[0, j + 1] - th[0, j])
            out[:] = xa[:, j] * (1.0 - w) + xa[:, j + 1] * w
        else:
            for i in range(xa.shape[0]):
                out[i] = np.interp(grid + TWO_PI * k0[i], th[i], xa[i])
    out = out.reshape(xa.shape[0], n_revs, points_per_rev)
    return restore(out, one_d)


def tsa(x, angle=None, points_per_rev: int = 3600, *, samples_per_rev: int | None = None,
        n_revs: int | None = None, method: str = "cubic") -> np.ndarray:
    """Time-synchronous average over complete revolutions.

    Either give the tachometer ``angle`` (then ``x`` is resampled to ``points_per_rev`` points per
    revolution, see :func:`angular_resample`), or, for a constant speed with an integer number of
    samples per revolution (set A: 200 kHz / 40 Hz = 5000), give ``samples_per_rev`` and no angle:
    the record is cut into consecutive blocks of that length from sample 0 (no interpolation).

    Returns (points,) for 1-D x, else (n_records, points).
    """
    xa, one_d = as_records("x", x, min_length=4)
    if angle is not None:
        if samples_per_rev is not None:
            raise ValueError("give either angle or samples_per_rev, not both")
        revs = angular_resample(xa, angle, points_per_rev, method=method, n_revs=n_revs)
    else:
        if samples_per_rev is None:
            raise ValueError("tsa needs the tachometer angle or samples_per_rev")
        spr = v.integer("samples_per_rev", samples_per_rev, lo=4)
        avail = xa.shape[1] // spr
        n_revs = _resolve_n_revs(n_revs, avail, f"x holds {avail} complete revolution(s) of "
                                 f"samples_per_rev = {spr} samples ({xa.shape[1]} samples)")
        revs = xa[:, : n_revs * spr].reshape(xa.shape[0], n_revs, spr)
    return restore(revs.mean(axis=1), one_d)


def tsa_attenuation(order: float, n_revs: int) -> float:
    """Amplitude factor |sin(πRq) / (R sin(πq))| kept by a TSA of R revolutions for order q."""
    s = math.sin(math.pi * order)
    if abs(s) < 1e-15:
        return 1.0
    return abs(math.sin(math.pi * n_revs * order) / (n_revs * s))
