"""The benchmark's feature table: one row per recording, each a function of that recording only.

Columns:

* :class:`gearbench.features.StandardFeatures` (raw, TSA, difference and residual statistics,
  sidebands) — NA4 left out: its normaliser is the residual variance of a healthy baseline of the
  same machine, which a recording alone does not have (fitting it on other recordings would make a
  row depend on them);
* :class:`gearbench.features.DiagnosticFeatures`: narrowband AM/PM demodulation of the TSA around
  its dominant mesh harmonic (``demod_dom_*``; McFadden 1986), the energy operator (``*_energy_operator_kurtosis``),
  wavelet-packet energies of the residual (``residual_wp_energy_b*``), the fast kurtogram of the
  raw record (``sk_*``) and the squared envelope spectrum of its best band (``ses_order*``), and
  the raw moments ``residual_m2``, ``residual_m4`` and ``demod_dom_am_m2``, ``demod_dom_am_m4`` from
  which NA4* and NB4 are formed with a baseline fitted on healthy *training* recordings of the
  same operating point (by a detector, not here).  ``demod_dom_pm_peak_tooth`` is converted to
  the tachometer frame: the tooth position of the phase-modulation peak counted from the pinion
  angle 0, where the cracked tooth 0 enters mesh (0 ≤ · < Z);
* self-referenced segment-STFT shifts (``stft_seed_drop_*``, ``stft_zoom_drop_*``): the recording
  is aligned to the tachometer (it is cut to start at pinion angle 0, where the cracked tooth
  enters mesh), the frequency of the mode-3 peak (the first peak by frequency in ``STFT_BAND``
  whose prominence reaches 5 % of the band's maximum; the band of the third FRF peak of set A's
  6-DOF model, 12.6 kHz at the double-zone Km and 10.1 kHz at the single-zone Km) is estimated in
  every contact block of a revolution, and the feature is the largest *drop* of a block's peak
  below the median of the blocks of the same kind (single or double contact) in the same
  revolution, in Hz.  A cracked tooth softens its own blocks, so the drop needs no healthy
  reference from elsewhere — the other teeth of the same revolution are the reference.
  ``seed``: the seed's plain block FFT on one revolution; ``zoom``: Hann window, zero padding to
  a 24.4 Hz grid (:func:`zoom_nfft`) and an interpolated peak on the synchronous average of every
  aligned revolution.  All recordings
  of one speed are processed together (one FFT per block for all of them);
* ``op_speed_rpm``, ``op_load_nm``: the operating point (known from tachometer and torque sensor).

The table is cached in the dataset folder (:mod:`gearbench.bench.cache`: keyed by the dataset's
content digest, ``SIMULATOR_VERSION``, ``FEATURES_VERSION`` and ``TABLE_PARAMS``; checked on
read).  A recording whose features are not finite (non-finite samples, a constant record) makes
:func:`featurize` refuse, naming each such recording and the reason.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np

from ..features import FEATURES_VERSION  # the version lives with the features; re-exported here
from . import cache

FEATURE_EXCLUDE = re.compile(r"na4")
#: band of the third FRF peak (Hz), see the module docstring
STFT_BAND = (8000.0, 16000.0)
#: parameters of the table's transformers (fs, shaft frequency and teeth come from the dataset)
TABLE_PARAMS = {
    "standard": {"n_harmonics": 3, "n_sidebands": 3, "n_sidebands_regular": 1, "shaft_orders": [1]},
    "diagnostic": {"harmonic": "dominant", "half_band": None, "wavelet": "db4", "wp_level": 3, "n_levels": 4,
                   "n_orders": 3},
    "stft": {"band": list(STFT_BAND), "rank": 1, "prominence": 0.05, "seed": "fft, first aligned revolution",
             "zoom": "zoom, synchronous average of the aligned revolutions", "zoom_grid_hz": 200e3 / 8192},
    "exclude": FEATURE_EXCLUDE.pattern,
}


def align_to_tachometer(x: np.ndarray, start_angle: float, samples_per_rev: int) -> np.ndarray:
    """Revolutions of ``x`` starting at pinion angle 0 (mod 2π).

    The complete aligned revolutions are cut out; a record too short for one (a single revolution
    that does not start at angle 0) is rotated instead: its steady-state part is periodic in the
    revolution, so the seam joins smoothly up to noise.
    """
    frac = (start_angle / (2 * math.pi)) % 1.0
    offset = round(float((1.0 - frac) * samples_per_rev)) % samples_per_rev
    n_rev = (x.size - offset) // samples_per_rev
    if n_rev >= 1:
        return x[offset:offset + n_rev * samples_per_rev]
    if x.size < samples_per_rev:
        raise ValueError(f"recording of {x.size} samples is shorter than one revolution ({samples_per_rev})")
    return np.roll(x[:samples_per_rev], -offset)


def aligned_revolutions(x: np.ndarray, start_angles, samples_per_rev: int) -> tuple[np.ndarray, np.ndarray]:
    """First aligned revolution and synchronous average of the aligned revolutions of records x.

    (first aligned revolution, synchronous average of the aligned revolutions), each
    (n_records, samples_per_rev), of the records x (n_records, n) (:func:`align_to_tachometer`).
    """
    first = np.empty((x.shape[0], samples_per_rev))
    mean = np.empty((x.shape[0], samples_per_rev))
    for i, (xi, a) in enumerate(zip(x, np.asarray(start_angles, dtype=np.float64), strict=True)):
        al = align_to_tachometer(xi, float(a), samples_per_rev)
        r = al.size // samples_per_rev
        first[i] = al[:samples_per_rev]
        mean[i] = al[None, : r * samples_per_rev].reshape(1, r, samples_per_rev).mean(axis=1)[0]
    return first, mean


def _largest_drop(f: np.ndarray) -> np.ndarray:
    """max(median − f) over the finite entries of each row, 0 where a row has fewer than 3."""
    ok = np.isfinite(f)
    out = np.zeros(f.shape[0])
    for i in np.flatnonzero(ok.sum(axis=1) >= 3):
        fk = f[i, ok[i]]
        out[i] = float(np.max(np.median(fk) - fk))
    return out


def zoom_nfft(fs: float) -> int:
    """Zero-padded length of the zoomed block spectra (a power of two).

    The power of two giving a frequency grid of at most ``TABLE_PARAMS["stft"]["zoom_grid_hz"]`` (24.4
    Hz: 8192 points at 200 kHz, 2048 at 50 kHz).
    """
    return int(2 ** math.ceil(math.log2(fs / TABLE_PARAMS["stft"]["zoom_grid_hz"] - 1e-9)))


def stft_drop_table(first: np.ndarray, mean: np.ndarray, fs: float, samples_per_rev: int, contact_ratio: float,
                    n_teeth: int, *, nfft: int | None = None) -> dict:
    """STFT drop features (Hz) of the aligned revolutions.

    {"stft_{seed,zoom}_drop_{single,double}": (n_records,)} (Hz) from the aligned revolutions of
    :func:`aligned_revolutions`: the largest drop of a block's mode-3 peak below the median of its
    kind.  ``nfft`` of the zoomed spectra: :func:`zoom_nfft` by default.
    """
    from ..features.stft import block_peak_frequencies, contact_segments

    seg = contact_segments(contact_ratio, n_teeth)
    kinds = np.array(seg.kind)
    out = {}
    for name, method, rev in (("seed", "fft", first), ("zoom", "zoom", mean)):
        f = block_peak_frequencies(rev, fs, samples_per_rev, seg, method=method, band=STFT_BAND, rank=1,
                                   prominence=TABLE_PARAMS["stft"]["prominence"], synchronous_average=False,
                                   nfft=None if method == "fft" else (zoom_nfft(fs) if nfft is None else nfft))
        for kind in ("single", "double"):
            out[f"stft_{name}_drop_{kind}"] = _largest_drop(f[:, kinds == kind])
    return out


def feature_rows(x: np.ndarray, start_angles, fs: float, shaft_frequency: float, n_teeth: int,
                 contact_ratio: float):
    """Feature table of records x (n_records, n) of one speed, one row per record.

    Feature table (pandas.DataFrame, one row per record, columns of the module docstring except
    the operating point) of records x (n_records, n) of one speed, each starting at pinion angle
    ``start_angles[i]`` (rad).  Records that cannot give features give NaN rows (a
    :class:`gearbench.features.FeatureWarning` names them).
    """
    import pandas as pd

    from ..features import DiagnosticFeatures, StandardFeatures
    from ..features.demodulation_indicators import harmonic_label

    spr = round(float(fs / shaft_frequency))
    std = StandardFeatures(fs=fs, shaft_frequency=shaft_frequency, n_teeth=n_teeth,
                           **{k: tuple(v) if isinstance(v, list) else v for k, v in TABLE_PARAMS["standard"].items()})
    diag = DiagnosticFeatures(fs=fs, shaft_frequency=shaft_frequency, n_teeth=n_teeth, **TABLE_PARAMS["diagnostic"])
    cols = {}
    for est in (std, diag):
        vals = est.fit(x).transform(x)
        cols.update(zip((str(n) for n in est.get_feature_names_out()), vals.T, strict=True))
    tooth = f"demod_{harmonic_label(TABLE_PARAMS['diagnostic']['harmonic'])}_pm_peak_tooth"
    angles = np.asarray(start_angles, dtype=np.float64)
    cols[tooth] = np.mod(cols[tooth] + n_teeth * angles / (2 * math.pi), n_teeth)
    first, mean = aligned_revolutions(x, angles, spr)
    cols.update(stft_drop_table(first, mean, fs, spr, contact_ratio, n_teeth))
    table = pd.DataFrame(cols)
    return table[[c for c in table.columns if not FEATURE_EXCLUDE.search(c)]]


def refuse_recordings(ds, problems: dict, what: str = "features") -> None:
    """Raise a ``ValueError`` naming the recordings (rows of ``ds.meta``: reason) that cannot give ``what``."""
    rows = sorted(problems)
    reasons = []
    for row in rows[:20]:
        m = ds.meta.loc[row]
        reasons.append(f"recording {int(m['recording'])} (unit {int(m['unit'])}, {m['speed_rpm']:g} rpm, "
                       f"{m['load_nm']:g} N m, depth {m['depth_mm']:g} mm): {problems[row]}")
    more = f"; and {len(rows) - 20} more" if len(rows) > 20 else ""
    raise ValueError(f"dataset {ds.spec.name} ({ds.folder}): {len(rows)} recording(s) give non-finite {what}, "
                     f"so none are written: {'; '.join(reasons)}{more}.  Check the data with "
                     "`gearbench dataset verify` and rebuild it with `gearbench dataset build`")


def _refuse(ds, table, problems: dict) -> None:
    bad = ~np.isfinite(table.to_numpy()).all(axis=1)
    named = {}
    for row in table.index[bad]:
        why = problems.get(int(row))
        if why is None:
            cols = table.columns[~np.isfinite(table.loc[row].to_numpy())].tolist()
            why = f"features {', '.join(cols[:6])}{' …' if len(cols) > 6 else ''} not finite"
        named[int(row)] = why
    refuse_recordings(ds, named)


def finish_table(ds, table, problems: dict):
    """``table`` (rows of ``ds.meta``) with the set points ``op_speed_rpm``, ``op_load_nm`` appended.

    Refuses (:func:`refuse_recordings`, naming each row and why: ``problems`` or its non-finite
    columns) when any value is not finite.
    """
    table["op_speed_rpm"] = ds.meta["speed_rpm"].to_numpy()
    table["op_load_nm"] = ds.meta["load_nm"].to_numpy()
    if not np.all(np.isfinite(table.to_numpy())):
        _refuse(ds, table, problems)
    return table


def table_key(ds) -> dict:
    """Cache key of the feature table of ``ds``."""
    return cache.cache_key(ds, "features", TABLE_PARAMS, FEATURES_VERSION)


def featurize(ds, *, progress: bool = True):
    """Feature table of every recording of a :class:`gearbench.datasets.Dataset` (cached).

    A field-tier dataset is order-tracked from its tachometer first (:mod:`.field_features`).
    """
    if getattr(ds.spec, "tier", "ideal") == "field":
        from .field_features import field_featurize

        return field_featurize(ds, progress=progress)
    return cache.cached(ds.folder, "features", table_key(ds), ".parquet", lambda: _build(ds, progress))


def _build(ds, progress: bool):
    import pandas as pd
    from tqdm import tqdm

    from ..features import FeatureWarning, check_records
    from ..presets import get

    system = get(ds.spec.preset)
    n_teeth, cr = system.pinion.n_teeth, system.pair.contact_ratio
    parts, problems = [], {}
    groups = list(ds.meta.groupby("speed_rpm", sort=True))
    for speed, g in tqdm(groups, desc=f"features {ds.spec.name}", disable=not progress):
        x = ds.signals(g["recording"].to_numpy()).astype(np.float64)
        problems.update({int(g.index[i]): why for i, why in check_records(x).items()})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FeatureWarning)     # named in the refusal below
            part = feature_rows(x, g["start_angle"].to_numpy(), ds.spec.fs, speed / 60.0, n_teeth, cr)
        parts.append(part.set_axis(g.index))
    return finish_table(ds, pd.concat(parts).sort_index(), problems)
