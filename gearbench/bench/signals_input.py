"""Synchronous-signal input for models with ``input_kind = "tsa"`` (the CNN).

Each recording is resampled to the pinion-angle domain from its tachometer (the recording starts
at pinion angle ``start_angle`` and turns at constant speed, ``samples_per_rev`` samples per
revolution), averaged over its revolutions on ``points_per_rev`` angles aligned to the
tachometer's zero (time-synchronous average), and the mesh harmonics are removed in the order
domain (the classical residual: what remains is the once-per-revolution pattern of a damaged
tooth plus noise).  Angle 0 is where the cracked tooth enters mesh, so recordings of every speed
and random phase line up.  Like the feature table, each row depends on its own recording only.
A field-tier dataset's rows are order-tracked from their tachometer instead
(:func:`gearbench.bench.field_features.field_tsa_matrix`).
"""

from __future__ import annotations

import numpy as np

from .. import _validate as v
from ..datasets import Dataset
from . import cache


def synchronous_residual(x: np.ndarray, start_angle: float, samples_per_rev: int, points_per_rev: int,
                         n_teeth: int) -> np.ndarray:
    """TSA of one recording on ``points_per_rev`` angles, with the mesh harmonics removed."""
    n = x.size
    two_pi = 2 * np.pi
    theta = two_pi * np.arange(points_per_rev) / points_per_rev
    first = int(np.ceil((start_angle) / two_pi))  # revolutions whose angle grid lies in the record
    acc = np.zeros(points_per_rev)
    count = 0
    r = first
    while True:
        pos = (theta + two_pi * r - start_angle) * samples_per_rev / two_pi
        if pos[0] < 0:
            r += 1
            continue
        if pos[-1] > n - 1:
            break
        acc += np.interp(pos, np.arange(n), x)
        count += 1
        r += 1
    if count == 0:
        raise ValueError("recording shorter than one revolution on the synchronous grid")
    tsa = acc / count
    spec = np.fft.rfft(tsa)
    spec[0] = 0.0
    spec[n_teeth::n_teeth] = 0.0
    return np.fft.irfft(spec, n=points_per_rev)


def tsa_matrix(ds: Dataset, points_per_rev: int = 512) -> np.ndarray:
    """Synchronous residuals of every recording, cached on disk.

    Rows in ``ds.meta`` order; cached by :mod:`gearbench.bench.cache` (keyed by the dataset digest,
    the versions and ``points_per_rev``; checked on read, rebuilt when stale or corrupt).  Refuses
    (``ValueError`` naming them) when recordings hold non-finite samples or are constant.
    """
    from .featurize import FEATURES_VERSION

    points_per_rev = v.integer("points_per_rev", points_per_rev, lo=8)
    if getattr(ds.spec, "tier", "ideal") == "field":   # order-tracked from the tachometer
        from .field_features import field_tsa_matrix

        return field_tsa_matrix(ds, points_per_rev)
    key = cache.cache_key(ds, "tsa_residual", {"points_per_rev": points_per_rev, "interpolation": "linear",
                                               "removed": "mean and mesh harmonics"}, FEATURES_VERSION)
    return cache.cached(ds.folder, "tsa_residual", key, ".npz", lambda: _build(ds, points_per_rev))


def _build(ds: Dataset, points_per_rev: int) -> np.ndarray:
    from ..features import check_records
    from ..presets import get
    from .featurize import refuse_recordings

    n_teeth = get(ds.spec.preset).pinion.n_teeth
    out = np.empty((len(ds.meta), points_per_rev), dtype=np.float32)
    problems = {}
    for _speed, g in ds.meta.groupby("speed_rpm", sort=True):
        x = ds.signals(g["recording"].to_numpy()).astype(np.float64)
        problems.update({int(g.index[i]): why for i, why in check_records(x).items()})
        for row, rec, xi in zip(g.index, g.itertuples(), x, strict=True):
            if int(row) not in problems:
                out[row] = synchronous_residual(xi, float(rec.start_angle), int(rec.samples_per_rev),
                                                points_per_rev, n_teeth)
    if problems:
        refuse_recordings(ds, problems, "synchronous residuals")
    return out
