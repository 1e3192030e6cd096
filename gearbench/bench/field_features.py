"""Model inputs of field-tier datasets: order tracking from the tachometer, then the benchmark's features.

A field recording (housing acceleration in m/s² and a once-per-revolution tachometer, at a speed
that fluctuates: :mod:`gearbench.sensors`) has no exact speed or start angle.  Each stored row is
wrapped as a :class:`gearbench.recordings.Recording` (:func:`gearbench.recordings.simulated.recordings_from_dataset`)
and goes through the path ``gearbench score`` uses for measured recordings:

1. the pinion angle from the tachometer (:func:`gearbench.recordings.speed.track_of`, "tachometer":
   Schmitt-trigger pulse times, not-a-knot cubic spline of the angle through them);
2. angular resampling of the first sensor channel to ``POINTS_PER_REV`` samples per pinion revolution
   (cubic spline; :func:`gearbench.recordings.speed.resample_channel`), revolutions starting at the
   tachometer mark (θ = 0 mod 2π, where tooth 0, the cracked one, enters mesh);
3. one window of the first ``revolutions − 4`` whole revolutions.  The record holds ``revolutions``
   at the nominal speed; the angle is known from the first to the last pulse only, and a whole
   revolution starts at a mark: up to one revolution is lost before the first mark inside the
   track, one after the last pulse, one because the last grid revolution must end inside the track,
   and one to a speed a few percent below nominal (slip, drift).
   :func:`gearbench.recordings.features.window_features` gives the standard statistics of
   the raw signal, its TSA over those whole revolutions, difference and residual signals, the
   sidebands and the segment-STFT drops (band :data:`.featurize.STFT_BAND`), all in orders;
4. the diagnostic features of the ideal table (:class:`gearbench.features.DiagnosticFeatures`) on
   the same angle-domain window (fs = points per revolution, shaft frequency 1: orders).

The columns are those of the ideal tier's table (:func:`.featurize.featurize`), so every model runs
on both tiers; ``op_speed_rpm`` / ``op_load_nm`` are the declared set points (the drive's speed
setting and the torque sensor), as in the ideal table.  As there, an STFT drop is 0 where fewer than
3 contact blocks of a kind show a peak in the band.  The synchronous residual for ``input_kind =
"tsa"`` models is the TSA of the same whole revolutions on ``points_per_rev`` angles with the mean and
the mesh harmonics removed (:func:`field_tsa_matrix`).  A recording whose tachometer is refused or
whose features are not finite makes the table refuse, naming it (:func:`.featurize.refuse_recordings`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from . import cache

#: samples per pinion revolution of the order-tracked features (the power of two above the 1,280 samples
#: per revolution of 51.2 kHz at 2400 rpm)
POINTS_PER_REV = 2048
#: revolutions of a record beyond the whole revolutions it is sure to hold between its first and last pulses
EDGE_REVOLUTIONS = 4
_NO_PEAK = "block(s) with a peak"


def window_revolutions(spec) -> int:
    """Whole revolutions of the TSA window of a field spec: ``revolutions − EDGE_REVOLUTIONS`` (>= 2)."""
    r = int(spec.revolutions) - EDGE_REVOLUTIONS
    if r < 2:
        raise ValueError(f"dataset {spec.name}: revolutions = {spec.revolutions} is too short for the field tier's "
                         f"order tracking: it needs >= {2 + EDGE_REVOLUTIONS} (>= 4 tachometer pulses, "
                         f"{EDGE_REVOLUTIONS} revolutions lost to the pulses' places and the speed)")
    return r


def params(spec) -> dict:
    """What determines the field table besides the dataset (its cache key)."""
    from .featurize import STFT_BAND, TABLE_PARAMS

    return {"tier": "field", "speed": "tachometer", "points_per_rev": POINTS_PER_REV, "channel": 0,
            "window_revolutions": window_revolutions(spec), "stft_band": list(STFT_BAND),
            "diagnostic": TABLE_PARAMS["diagnostic"], "exclude": TABLE_PARAMS["exclude"],
            "no_peak_drop": 0.0}


def recording_features(rec, revolutions: int, points_per_rev: int = POINTS_PER_REV):
    """(feature dict, angle-domain window (revolutions·points_per_rev,)) of one field :class:`Recording`."""
    from ..recordings.features import STFT_NAMES, window_features
    from ..recordings.speed import track_of
    from .featurize import STFT_BAND

    track = track_of(rec, "tachometer")
    wf = window_features(rec, track, channel=0, revolutions=revolutions, points_per_rev=points_per_rev,
                         stft_band=STFT_BAND)
    row = wf.table.iloc[0]
    out = {k: float(v) for k, v in row.items() if k not in ("window", "t_start_s", "t_stop_s", "speed_hz")}
    for n in STFT_NAMES:
        if not math.isfinite(out[n]) and _NO_PEAK in wf.reasons.get(n, ""):
            out[n] = 0.0
    return out, wf.windows[0], wf.reasons


def _diagnostic(windows: np.ndarray, points_per_rev: int, n_teeth: int) -> dict:
    from ..features import DiagnosticFeatures
    from .featurize import TABLE_PARAMS

    diag = DiagnosticFeatures(fs=float(points_per_rev), shaft_frequency=1.0, n_teeth=n_teeth,
                              **TABLE_PARAMS["diagnostic"])
    vals = diag.fit(windows).transform(windows)
    return dict(zip((str(n) for n in diag.get_feature_names_out()), vals.T, strict=True))


def field_feature_rows(recs: list, revolutions: int, n_teeth: int, points_per_rev: int = POINTS_PER_REV):
    """(table, problems): feature rows of field recordings (NaN rows for refused ones, {index: why})."""
    import pandas as pd

    from ..features import FeatureWarning

    rows, windows, problems = [], [], {}
    for i, rec in enumerate(recs):
        try:
            f, w, _ = recording_features(rec, revolutions, points_per_rev)
        except ValueError as exc:
            problems[i] = str(exc)
            f, w = {}, np.zeros(revolutions * points_per_rev)
        rows.append(f)
        windows.append(w)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FeatureWarning)
        diag = _diagnostic(np.asarray(windows), points_per_rev, n_teeth)
    from ..recordings.features import STFT_NAMES

    table = pd.DataFrame(rows)
    for k, v in diag.items():
        table[k] = v
    # the ideal table's order: standard statistics, diagnostic features, STFT drops
    first = [c for c in table.columns if c not in diag and c not in STFT_NAMES]
    table = table[first + list(diag) + [c for c in STFT_NAMES if c in table.columns]]
    for i in problems:
        table.loc[i] = math.nan
    return table, problems


def table_key(ds) -> dict:
    """Cache key of the field feature table of ``ds``."""
    from ..features import FEATURES_VERSION

    return cache.cache_key(ds, "features_field", params(ds.spec), FEATURES_VERSION)


def field_featurize(ds, *, progress: bool = True):
    """Feature table of every recording of a field-tier dataset (cached; columns of the ideal table)."""
    return cache.cached(ds.folder, "features_field", table_key(ds), ".parquet", lambda: _build_table(ds, progress))


def _build_table(ds, progress: bool):
    import pandas as pd
    from tqdm import tqdm

    from ..presets import get
    from ..recordings.simulated import recordings_from_dataset
    from .featurize import FEATURE_EXCLUDE, finish_table

    revolutions = window_revolutions(ds.spec)
    n_teeth = get(ds.spec.preset).pinion.n_teeth
    parts, problems = [], {}
    for _shard, g in tqdm(list(ds.meta.groupby("shard", sort=True)), desc=f"features {ds.spec.name}",
                          disable=not progress):
        recs = recordings_from_dataset(ds, g.index.to_numpy())
        part, bad = field_feature_rows(recs, revolutions, n_teeth)
        problems.update({int(g.index[i]): why for i, why in bad.items()})
        parts.append(part.set_axis(g.index))
    table = pd.concat(parts).sort_index()
    return finish_table(ds, table[[c for c in table.columns if not FEATURE_EXCLUDE.search(c)]], problems)


def field_residual(rec, revolutions: int, points_per_rev: int, n_teeth: int) -> np.ndarray:
    """TSA of the first ``revolutions`` whole revolutions on ``points_per_rev`` angles, mean and mesh orders removed."""
    from ..recordings.recording import channel_quality
    from ..recordings.speed import resample_channel, track_of

    why = channel_quality(rec.data[0])
    if why is not None:
        raise ValueError(f"recording {rec.name!r}: {why}")
    track = track_of(rec, "tachometer")
    revs = resample_channel(rec.data[0], track, points_per_rev)
    if revs.shape[0] < revolutions:
        raise ValueError(f"recording {rec.name!r}: {revs.shape[0]} whole revolution(s) between the tachometer "
                         f"pulses, fewer than {revolutions}")
    spec = np.fft.rfft(revs[:revolutions].mean(axis=0))
    spec[0] = 0.0
    spec[n_teeth::n_teeth] = 0.0
    return np.fft.irfft(spec, n=points_per_rev)


def field_tsa_matrix(ds, points_per_rev: int) -> np.ndarray:
    """Synchronous residuals (float32, rows in ``ds.meta`` order) of a field-tier dataset, cached on disk."""
    from ..features import FEATURES_VERSION

    revolutions = window_revolutions(ds.spec)
    key = cache.cache_key(ds, "tsa_residual_field", {"points_per_rev": points_per_rev, "interpolation": "cubic spline",
                                                      "speed": "tachometer", "window_revolutions": revolutions,
                                                      "removed": "mean and mesh harmonics"}, FEATURES_VERSION)
    return cache.cached(ds.folder, "tsa_residual_field", key, ".npz",
                        lambda: _build_tsa(ds, points_per_rev, revolutions))


def _build_tsa(ds, points_per_rev: int, revolutions: int) -> np.ndarray:
    from ..presets import get
    from ..recordings.simulated import recordings_from_dataset
    from .featurize import refuse_recordings

    n_teeth = get(ds.spec.preset).pinion.n_teeth
    out = np.empty((len(ds.meta), points_per_rev), dtype=np.float32)
    problems = {}
    for _shard, g in ds.meta.groupby("shard", sort=True):
        for row, rec in zip(g.index, recordings_from_dataset(ds, g.index.to_numpy()), strict=True):
            try:
                out[row] = field_residual(rec, revolutions, points_per_rev, n_teeth)
            except ValueError as exc:
                problems[int(row)] = str(exc)
    if problems:
        refuse_recordings(ds, problems, "synchronous residuals")
    return out
