"""What ``gearbench score`` does: fit a window detector on simulated data (or load one) and score a recording set.

    gearbench score --set recordings.toml (--train DATASET.toml | --train DATASET_FOLDER | --model NAME)
                    --out results/score [--save-model NAME] [--revolutions 1] [--false-alarm-rate 0.05]
                    [--normalisation global|machine] [--stft-band LO HI] [--format csv|parquet] [--no-figures]

Every recording of the set needs a gear train (refused before any work otherwise).  Per channel,
the recording is put in the angle domain (:mod:`.speed`: tachometer, virtual tachometer or declared
speed, as the set says), cut into windows of ``revolutions`` revolutions of the monitored gear's
shaft, and each window gets features (:mod:`.features`) and a score (:mod:`.detector`).  Output in
``--out``:

* ``scores.csv`` (or ``.parquet``): one row per window — recording, machine, channel, window, times,
  speed, ``valid``, ``reason`` (why a window is not scored: an invalid channel, a refused speed
  estimate, a needed feature that is NaN and why), ``score``, ``alarm`` (score > threshold, valid
  windows only: an invalid window is never "healthy"), and the known labels;
* ``alarms.csv``: the alarmed windows; ``summary.json``: the threshold and where it came from, the
  model, the per-recording maximum score, alarm and invalid counts, the feature reasons;
* ``figures/``: score over time (per recording, threshold line), spectrum and order spectrum of the
  worst window, its TSA and residual.

``--normalisation machine`` centres the features on the baseline recordings of each machine
(``baseline = true`` in the set); a machine without one is then not scored (its windows say why).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)


def _track(entry):
    from .speed import track_of

    v = entry.virtual
    kw = {} if v is None else {"stage": v.stage if v.shaft is None else None, "shaft": v.shaft,
                                "harmonic": v.harmonic, "check_harmonic": v.check_harmonic,
                                "nominal_speed": v.nominal_speed}
    return track_of(entry.recording, entry.speed, **kw) if entry.speed == "virtual" else \
        track_of(entry.recording, entry.speed)


def recording_windows(rec, track, *, revolutions: int, points_per_rev=None, stft_band=None) -> list:
    """[(channel name, :class:`.features.WindowFeatures` or the reason it is invalid)] of every channel."""
    from .features import InvalidChannel, window_features

    out = []
    for c, ch in enumerate(rec.channels):
        try:
            out.append((ch.name, window_features(rec, track, channel=c, revolutions=revolutions,
                                                 points_per_rev=points_per_rev, stft_band=stft_band)))
        except InvalidChannel as exc:
            out.append((ch.name, str(exc)))
    return out


def fit_detector(recordings, *, revolutions: int = 1, false_alarm_rate: float = 0.05,
                 normalisation: str = "global", points_per_rev=None):
    """A :class:`.detector.WindowDetector` fitted on (simulated) recordings with a declared speed."""
    from .detector import WindowDetector
    from .speed import track_of

    tables, labels, machines = [], [], []
    for rec in recordings:
        if "cracked" not in rec.labels:
            raise ValueError(f"training recording {rec.name!r} has no 'cracked' label")
        track = track_of(rec, "declared" if rec.tachometer is None else "tachometer")
        for _name, wf in recording_windows(rec, track, revolutions=revolutions, points_per_rev=points_per_rev):
            if isinstance(wf, str):
                raise ValueError(f"training recording {rec.name!r}: {wf}")
            tables.append(wf.table)
            labels.append(bool(rec.labels["cracked"]))
            machines.append(rec.machine)
    det = WindowDetector(revolutions=revolutions, false_alarm_rate=false_alarm_rate, normalisation=normalisation)
    return det.fit(tables, labels, machines)


def score_set(rs, det, *, points_per_rev=None, stft_band=None):
    """(scores DataFrame, {(recording, channel): WindowFeatures}, {feature: reason}) of a recording set."""
    import pandas as pd

    for e in rs.entries:
        e.recording.require_gear_train("gearbench score")
    per = {}
    for e in rs.entries:
        rec = e.recording
        try:
            track = _track(e)
        except ValueError as exc:
            per[rec.name] = (e, [(ch.name, f"speed ({e.speed}): {exc}") for ch in rec.channels])
            continue
        per[rec.name] = (e, recording_windows(rec, track, revolutions=det.revolutions,
                                              points_per_rev=points_per_rev, stft_band=stft_band))
    centres, no_base = {}, {}
    if det.normalisation == "machine":
        for m in rs.machines():
            tabs = [wf.table for e, chans in per.values() if e.baseline and e.recording.machine == m
                    for _n, wf in chans if not isinstance(wf, str)]
            if tabs:
                centres[m] = det.baseline_centre(tabs)
            else:
                no_base[m] = f"machine {m!r} has no usable baseline recording (normalisation = 'machine')"
    rows, details, reasons = [], {}, {}
    for name, (e, chans) in per.items():
        rec = e.recording
        lab = {f"label_{k}": v for k, v in rec.labels.items()}
        for ch, wf in chans:
            base = {"recording": name, "machine": rec.machine, "channel": ch, "baseline": e.baseline}
            if isinstance(wf, str) or rec.machine in no_base:
                rows.append({**base, "window": -1, "valid": False,
                             "reason": wf if isinstance(wf, str) else no_base[rec.machine],
                             "score": math.nan, "alarm": False, **lab})
                continue
            details[(name, ch)] = wf
            for k, r in wf.reasons.items():
                reasons.setdefault(k, r)
            t = wf.table
            s = det.score(t, centres.get(rec.machine))
            F = t[list(det.features)].to_numpy()
            for i in range(len(t)):
                bad = [f for f, ok in zip(det.features, np.isfinite(F[i]), strict=True) if not ok]
                why = "; ".join(f"{f} NaN: {wf.reasons.get(f, wf.reasons.get('standard', 'not finite'))}"
                                for f in bad)
                valid = not bad
                rows.append({**base, "window": int(t["window"].iloc[i]), "t_start_s": float(t["t_start_s"].iloc[i]),
                             "t_stop_s": float(t["t_stop_s"].iloc[i]), "speed_hz": float(t["speed_hz"].iloc[i]),
                             "valid": valid, "reason": why, "score": float(s[i]) if valid else math.nan,
                             "alarm": bool(valid and s[i] > det.threshold_), **lab})
    return pd.DataFrame(rows), details, reasons


def _figures(out: Path, scores, details, det, rs) -> list[str]:
    from ..features.base import synchronous_signals
    from ..plotting import save, subplots

    paths = []
    fig, ax = subplots(figsize=(8, 3.5))
    for (rec, ch), g in scores[scores["valid"]].groupby(["recording", "channel"], sort=False):
        ax.plot(0.5 * (g["t_start_s"] + g["t_stop_s"]), g["score"], "o-", ms=3, label=f"{rec} / {ch}")
    ax.axhline(det.threshold_, color="k", ls="--", lw=1, label=f"threshold (FAR {det.false_alarm_rate:g})")
    ax.set(xlabel="time (s)", ylabel="score", title="window scores")
    ax.legend(fontsize=6, loc="best")
    fig.tight_layout()
    paths.append(save(fig, out / "score_over_time.png", dpi=110))
    valid = scores[scores["valid"]]
    if valid.empty:
        return [str(p) for p in paths]
    worst = valid.loc[valid["score"].idxmax()]
    wf = details[(worst["recording"], worst["channel"])]
    rec = next(e.recording for e in rs.entries if e.recording.name == worst["recording"])
    x = rec.data[rec.channel(worst["channel"])]
    i0, i1 = (round(float(worst[k]) * rec.fs) for k in ("t_start_s", "t_stop_s"))
    seg = x[max(i0, 0): max(i1, i0 + 2)]
    fig, (a1, a2) = subplots(2, 1, figsize=(8, 5))
    f = np.fft.rfftfreq(seg.size, 1 / rec.fs)
    a1.semilogy(f, np.abs(np.fft.rfft((seg - seg.mean()) * np.hanning(seg.size))) + 1e-300, lw=0.7)
    a1.set(xlabel="frequency (Hz)", ylabel="amplitude", title=f"spectrum, worst window ({worst['recording']}, "
           f"window {int(worst['window'])})")
    w = wf.windows[int(worst["window"])]
    o = np.fft.rfftfreq(w.size, 1 / wf.points_per_rev)
    a2.semilogy(o, np.abs(np.fft.rfft((w - w.mean()) * np.hanning(w.size))) + 1e-300, lw=0.7)
    a2.set(xlabel=f"order of shaft {wf.shaft}", ylabel="amplitude",
           xlim=(0, min(wf.nyquist_order, 4 * wf.n_teeth)), title="order spectrum (angle domain)")
    fig.tight_layout()
    paths.append(save(fig, out / "spectrum_worst_window.png", dpi=110))
    sig = synchronous_signals(w[None, :], wf.points_per_rev, wf.n_teeth, ("tsa", "residual"))
    fig, ax = subplots(2, 1, figsize=(8, 4.5), sharex=True)
    deg = np.arange(wf.points_per_rev) * 360.0 / wf.points_per_rev
    ax[0].plot(deg, sig["tsa"][0], lw=0.8)
    ax[0].set(ylabel=f"TSA ({rec.channels[rec.channel(worst['channel'])].unit})", title="worst window")
    ax[1].plot(deg, sig["residual"][0], lw=0.8, color="C3")
    ax[1].set(xlabel=f"angle of shaft {wf.shaft} (deg)", ylabel="residual")
    fig.tight_layout()
    paths.append(save(fig, out / "tsa_residual_worst_window.png", dpi=110))
    return [str(p) for p in paths]


def _training_recordings(train: str, root: str):
    """Recordings of the simulated dataset named by ``--train``.

    A built dataset folder; a dataset spec (.toml, ``[dataset]`` or top level); or a benchmark config
    (.toml with ``[datasets.NAME]``, ``CONFIG.toml:NAME`` picks one, default the first; or the name of a
    built-in config, :func:`gearbench.paths.builtin_configs`).  Specs are built under ``root`` if needed
    (None: ``<cache folder>/datasets``).
    """
    import tomllib

    from .. import datasets as D
    from .. import paths
    from .simulated import recordings_from_dataset

    path, _, name = train.partition(".toml:")
    p = Path(path + ".toml" if name else train)
    if not name and not p.exists() and train in paths.builtin_configs():
        p = paths.builtin_configs()[train]
    if p.is_dir():
        ds = D.Dataset.open(p)
    elif p.suffix == ".toml":
        raw = tomllib.loads(p.read_text())
        if isinstance(raw.get("datasets"), dict):
            tables = raw["datasets"]
            if not tables:
                raise ValueError(f"--train {train!r}: [datasets] is empty")
            name = name or next(iter(tables))
            if name not in tables:
                raise ValueError(f"--train {train!r}: dataset {name!r} is not one of {sorted(tables)}")
            spec = D.DatasetSpec(name=name, **tables[name])
        else:
            spec = D.load_spec(p)
        ds = D.Dataset.open(D.build(spec, paths.DEFAULT_CACHE if root is None else root))
    else:
        raise ValueError(f"--train {train!r}: needs a dataset spec or benchmark config (.toml) or a built "
                         "dataset folder")
    return recordings_from_dataset(ds)
