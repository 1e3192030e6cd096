"""``gearbench features``: condition indicators of the records of a run file, written as CSV.

    gearbench features --in run.npz --out results/features.csv [--set standard|diagnostic|all]
                       [--preset A] [--shaft-frequency HZ] [--n-teeth Z] [--points-per-rev P]

run.npz holds ``yp`` (n_records, n_samples) or (n_samples,), ``fs`` (Hz) and optionally ``angle``
(rad, pinion angle per sample, shared (n_samples,) or per record) and ``cases`` (the case number
of each record, as ``gearbench simulate --out`` writes it).  The CSV has one row per record; its
first column is ``case`` (the case numbers) when the file has them, else ``record`` (the row of
``yp``, from 0).  With an angle the records are resampled to ``points_per_rev`` points per
revolution (default round(fs / shaft_frequency)) and the features computed in the angle domain
(equivalent rate points_per_rev·shaft_frequency).  Shaft frequency and number of teeth default to
the preset's pinion (set A: 40 Hz, 25 teeth); with an angle and no --shaft-frequency, the mean
speed of the tachometer angle is used.  NA4 and NB4 are normalised by the records of the file.
"""

from __future__ import annotations

import argparse

SETS = ("standard", "diagnostic", "all")


def register(subparsers) -> None:
    """Add the ``features`` command to ``subparsers``."""
    p = subparsers.add_parser("features", help="condition indicators of the records of a run (.npz → .csv)",
                              description=__doc__.splitlines()[0],
                              formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--in", dest="inp", required=True,
                   help="input .npz with yp and fs (optionally angle and cases), e.g. from gearbench simulate --out")
    p.add_argument("--out", default="results/features.csv", help="output .csv (one row per record)")
    p.add_argument("--set", dest="feature_set", choices=SETS, default="standard",
                   help="standard: 29 statistical and sideband features; diagnostic: demodulation, energy "
                        "operator, wavelet packets, kurtogram, envelope spectrum; all: both")
    p.add_argument("--preset", default="A", help="gear-set preset giving the default shaft frequency and teeth")
    p.add_argument("--shaft-frequency", type=float, default=None,
                   help="pinion shaft frequency (Hz); default: the preset's, or the tachometer's mean speed")
    p.add_argument("--n-teeth", type=int, default=None, help="pinion teeth; default: the preset's")
    p.add_argument("--points-per-rev", type=int, default=None,
                   help="angle-domain points per revolution (needs 'angle'); default: round(fs / shaft frequency)")
    p.set_defaults(func=run_features)


def _transformers(name: str, fs: float, fr: float, z: int):
    from . import DiagnosticFeatures, StandardFeatures

    out = []
    if name in ("standard", "all"):
        out.append(StandardFeatures(fs=fs, shaft_frequency=fr, n_teeth=z))
    if name in ("diagnostic", "all"):
        out.append(DiagnosticFeatures(fs=fs, shaft_frequency=fr, n_teeth=z))
    return out


def run_features(args) -> int:
    """Run ``gearbench features``: condition indicators of the records of an .npz, written as .csv."""
    import csv
    import math

    import numpy as np

    from .. import presets
    from .._io import atomic_path
    from ..signals.tsa import angular_resample

    with np.load(args.inp, allow_pickle=False) as data:
        if "yp" not in data or "fs" not in data:
            raise ValueError(f"--in {args.inp}: needs arrays 'yp' and 'fs', has {sorted(data.files)}")
        yp = np.atleast_2d(np.asarray(data["yp"], dtype=np.float64))
        fs = float(np.asarray(data["fs"]).reshape(-1)[0])
        angle = np.asarray(data["angle"], dtype=np.float64) if "angle" in data else None
        cases = np.asarray(data["cases"]).reshape(-1) if "cases" in data else None
    if cases is not None and cases.size != yp.shape[0]:
        raise ValueError(f"--in {args.inp}: 'cases' has {cases.size} entries for {yp.shape[0]} records in 'yp'")
    system = presets.get(args.preset)
    z = args.n_teeth if args.n_teeth is not None else system.pinion.n_teeth
    fr = args.shaft_frequency
    if angle is not None:
        if fr is None:
            a = np.atleast_2d(angle)
            fr = float(np.mean((a[:, -1] - a[:, 0]) / ((a.shape[1] - 1) / fs)) / (2 * math.pi))
        ppr = args.points_per_rev or round(float(fs / fr))
        x = angular_resample(yp, angle, ppr)
        x = x.reshape(x.shape[0], -1)
        fs_eff = ppr * fr
    else:
        fr = fr if fr is not None else system.pinion_frequency
        x, fs_eff = yp, fs
        if args.points_per_rev is not None:
            raise ValueError("--points-per-rev needs an 'angle' array in the input")
    names, cols = [], []
    for est in _transformers(args.feature_set, fs_eff, fr, z):
        cols.append(est.fit(x).transform(x))
        names += [str(n) for n in est.get_feature_names_out()]
    feats = np.hstack(cols)
    label, ids = ("case", cases.tolist()) if cases is not None else ("record", list(range(x.shape[0])))
    with atomic_path(args.out) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([label, *names])
        for i, row in zip(ids, feats, strict=True):
            w.writerow([i, *(repr(float(val)) for val in row)])
    print(f"wrote {feats.shape[0]} records × {feats.shape[1]} features to {args.out}")
    return 0
