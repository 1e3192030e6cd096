"""Commands of the recordings layer: ``gearbench score`` and ``gearbench features --recordings``.

``gearbench features`` is defined in :mod:`gearbench.features.cli`; its ``--recordings`` path (per-window
features of a recording-set file) needs this layer, so the command is registered here, wrapping the
features command's function.  Top-level imports are the standard library only.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    """Add the ``score`` command to ``subparsers``."""
    p = subparsers.add_parser("score", help="score your own recordings (a recording-set file)",
                              description="fit a window detector on simulated data (or load one) and score "
                                          "the recordings of a recording-set file",
                              formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--set", dest="recording_set", required=True, help="recording-set file (.toml)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--train", help="dataset spec or benchmark config (.toml, built if needed), a built-in config's "
                                     "name (quick), or a built dataset folder to fit on")
    src.add_argument("--model", help="saved detector (<name>.npz + <name>.json) to load instead of fitting")
    p.add_argument("--root", default=None,
                   help="dataset cache folder (with --train SPEC.toml; None: <cache folder>/datasets)")
    p.add_argument("--out", default="results/score", help="output folder")
    p.add_argument("--save-model", default=None, help="write the fitted detector here (default: OUT/model)")
    p.add_argument("--revolutions", type=int, default=1, help="revolutions of the monitored shaft per window")
    p.add_argument("--points-per-rev", type=int, default=None,
                   help="angle-domain points per revolution; default: the power of two >= fs / shaft speed")
    p.add_argument("--false-alarm-rate", type=float, default=0.05,
                   help="deployed threshold: this quantile of healthy validation windows is exceeded")
    p.add_argument("--normalisation", choices=("global", "machine"), default="global",
                   help="centre features on the training healthy mean, or on each machine's baseline")
    p.add_argument("--stft-band", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="structural-mode band (Hz) of the segment-STFT features; none is assumed")
    p.add_argument("--format", choices=("csv", "parquet"), default="csv", help="format of the scores table")
    p.add_argument("--no-figures", action="store_true", help="write no PNG figures")
    p.add_argument("--evaluate", action="store_true", help="the sim→real task: AUROC with its interval over "
                   "machines and FPR/TPR at the threshold, from the set's labels (OUT/sim_to_real.json)")
    p.set_defaults(func=run_score)


    features = subparsers.choices.get("features")
    if features is None:
        from ..features import cli as features_cli
        features_cli.register(subparsers)
        features = subparsers.choices["features"]
    features.set_defaults(func=run_features)


def run_features(args) -> int:
    """``gearbench features``: the recording-set path here, the ``--in`` path in :mod:`gearbench.features.cli`."""
    if args.recordings is None:
        from ..features.cli import run_features as run_npz
        return run_npz(args)
    return _run_recordings(args)


def _run_recordings(args) -> int:
    """``gearbench features --recordings SET``: per-window features of every recording and channel."""
    import json

    import pandas as pd

    from .._io import atomic_path
    from .recording_set import load_recording_set
    from .score import _track, recording_windows

    rs = load_recording_set(args.recordings)
    for e in rs.entries:
        e.recording.require_gear_train("gearbench features")
    parts, reasons = [], {}
    for e in rs.entries:
        try:
            track = _track(e)
        except ValueError as exc:
            raise ValueError(f"recording {e.recording.name!r} ({e.recording.provenance.get('path')}): speed "
                             f"({e.speed}): {exc}") from None
        for ch, wf in recording_windows(e.recording, track, revolutions=args.revolutions,
                                        points_per_rev=args.points_per_rev, stft_band=args.stft_band):
            if isinstance(wf, str):
                reasons[f"{e.recording.name}/{ch}"] = wf
                continue
            parts.append(wf.table.assign(recording=e.recording.name, channel=ch))
            reasons.update({f"{e.recording.name}/{ch}: {k}": r for k, r in wf.reasons.items()})
    if not parts:
        raise ValueError(f"no recording of {args.recordings} gives features: {reasons}")
    table = pd.concat(parts, ignore_index=True)
    cols = ["recording", "channel"] + [c for c in table.columns if c not in ("recording", "channel")]
    with atomic_path(args.out) as tmp:
        table[cols].to_csv(tmp, index=False)
    with atomic_path(str(args.out) + ".reasons.json") as tmp, open(tmp, "w") as fh:
        json.dump(reasons, fh, indent=1)
    for k, r in reasons.items():
        log.warning("%s: %s", k, r)
    print(f"wrote {len(table)} windows × {len(cols) - 2} columns to {args.out}")
    return 0


def run_score(args) -> int:
    """Run ``gearbench score`` (module docstring)."""
    from .._io import atomic_path, write_json
    from .detector import WindowDetector
    from .recording_set import load_recording_set
    from .score import _figures, _training_recordings, fit_detector, score_set

    rs = load_recording_set(args.recording_set)
    for e in rs.entries:                       # refuse before any long work
        e.recording.require_gear_train("gearbench score")
    out = Path(args.out)
    if args.model:
        det = WindowDetector.load(args.model)
        if args.normalisation != det.normalisation and args.normalisation != "global":
            raise ValueError(f"--normalisation {args.normalisation}: the model was fitted with {det.normalisation!r}")
        model_path = args.model
    else:
        recs = _training_recordings(args.train, args.root)
        det = fit_detector(recs, revolutions=args.revolutions, false_alarm_rate=args.false_alarm_rate,
                           normalisation=args.normalisation, points_per_rev=args.points_per_rev)
        out.mkdir(parents=True, exist_ok=True)
        model_path = str(det.save(args.save_model or out / "model")[1])
    scores, details, reasons = score_set(rs, det, points_per_rev=args.points_per_rev, stft_band=args.stft_band)
    out.mkdir(parents=True, exist_ok=True)
    table = out / f"scores.{args.format}"
    with atomic_path(table) as tmp:
        scores.to_parquet(tmp, index=False) if args.format == "parquet" else scores.to_csv(tmp, index=False)
    alarms = scores[scores["alarm"]]
    with atomic_path(out / "alarms.csv") as tmp:
        alarms.to_csv(tmp, index=False)
    figures = [] if args.no_figures else _figures(out, scores, details, det, rs)
    per_rec = {name: {"max_score": float(g["score"].max()) if g["valid"].any() else None,
                      "alarms": int(g["alarm"].sum()), "invalid_windows": int((~g["valid"]).sum()),
                      "windows": len(g)} for name, g in scores.groupby("recording", sort=False)}
    write_json(out / "summary.json", {"threshold": det.threshold_, "false_alarm_rate": det.false_alarm_rate,
                                      "calibration": det.calibration_, "normalisation": det.normalisation,
                                      "model": model_path, "recordings": per_rec, "feature_reasons": reasons,
                                      "figures": figures}, indent=1, default=str)
    if args.evaluate:
        from .simreal import evaluate
        rec = evaluate(scores, det)
        rec["recording_set"] = {"path": str(rs.path), "files": {e.recording.name: e.recording.provenance.get("sha256")
                                                                 for e in rs.entries}}
        write_json(out / "sim_to_real.json", rec, indent=1, default=str)
        print(f"sim_to_real: AUROC {rec['auroc']:.3f} [{rec['auroc_interval'][0]:.3f}, "
              f"{rec['auroc_interval'][1]:.3f}] over {rec['n_machines']} machine(s); "
              f"FPR {rec['fpr']:.2f}, TPR {rec['tpr']:.2f} at the deployed threshold")
    n_inv = int((~scores["valid"]).sum())
    log.info("scored %d windows of %d recordings: %d alarm(s), %d invalid; wrote %s", len(scores),
             len(rs.entries), len(alarms), n_inv, out)
    print(f"wrote {table} ({len(scores)} windows, {len(alarms)} alarm(s), {n_inv} invalid) "
          f"and {len(figures)} figure(s)")
    return 0
