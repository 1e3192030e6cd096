"""Power study: how wide is the AUROC interval for a given number of units?

    python experiments/power.py [--config leaderboard] [--units 8,16,32,64]
                                [--models threshold:residual_kurtosis,logreg] [--tasks detect,early]
                                [--out docs/leaderboard]

The dataset of the leaderboard config (``--dataset``) is used as it is when the largest number of units
asked for is its own (by default), or built with that many units (units are drawn by index from the
spec's seed, so its first *n* units are those of any smaller build).  For every *n* the first *n* units
form a sub-dataset on which the benchmark protocol runs as in the leaderboard (every fold of
repetition 0, hyper-parameters selected on validation, thresholds deployed from healthy
training/validation recordings), and the half-width of the 95 % unit-bootstrap interval of AUROC is
recorded for each model and task.  Writes ``power.md`` (table) and ``power.png`` (half-width against
units, with the 1/√n law through the largest *n* and the acceptance line at 0.03) into ``--out``; the
records go to ``results/power``.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
from pathlib import Path

import numpy as np

from gearbench._io import write_text
from gearbench.bench import leaderboard, runner, tasks
from gearbench.bench.config import ModelEntry, load_config
from gearbench.bench.featurize import featurize
from gearbench.datasets import Dataset, DatasetSpec, build
from gearbench.dynamics import SIMULATOR_VERSION

TARGET_HALF_WIDTH = 0.03


class UnitSubset:
    """The first ``n`` units of a built dataset, as the runner sees a dataset (meta, spec, digest, folder)."""

    def __init__(self, ds: Dataset, n: int, features):
        keep = ds.meta["unit"].to_numpy() < n
        self.meta = ds.meta[keep].reset_index(drop=True)
        self.features = features[keep].reset_index(drop=True)
        self.spec = ds.spec
        self.folder = ds.folder
        self.digest = hashlib.sha256(f"{ds.digest}:first {n} units".encode()).hexdigest()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--config", default="leaderboard", help="benchmark config of the dataset")
    ap.add_argument("--dataset", default="main", help="dataset of the config")
    ap.add_argument("--units", default="8,16,32,64", help="numbers of units (comma separated); the largest equal to "
                    "the config's units reuses the leaderboard's own dataset")
    ap.add_argument("--models", default="threshold:residual_kurtosis,logreg", help="models (comma separated)")
    ap.add_argument("--tasks", default="detect,early", help="detect-kind tasks (comma separated)")
    ap.add_argument("--n-boot", type=int, default=1000, help="bootstrap resamples")
    ap.add_argument("--results", default="results/power", help="folder of the result records")
    ap.add_argument("--out", default="docs/leaderboard", help="folder of power.md and power.png")
    ap.add_argument("--workers", type=int, default=1, help="processes for building the dataset")
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    if args.dataset not in cfg.datasets:
        raise SystemExit(f"--dataset {args.dataset!r} is not a dataset of {args.config} ({sorted(cfg.datasets)})")
    sizes = sorted({int(x) for x in args.units.split(",")})
    base = cfg.datasets[args.dataset]
    spec = base if max(sizes) == base.units else DatasetSpec(**{**base.model_dump(), "units": max(sizes),
                                                                 "name": f"{base.name}-power"})
    ds = Dataset.open(build(spec, cfg.datasets_dir, workers=args.workers))
    feats = featurize(ds)
    models = [ModelEntry(name=m) for m in args.models.split(",")]
    task_names = args.tasks.split(",")
    half = {}  # (task, model) -> [half-width per size]
    rows = []
    for n in sizes:
        sub = UnitSubset(ds, n, feats)
        recs = [runner.run_one(tasks.get(t), sub, sub.features, m, 0, Path(args.results) / f"units{n}")
                for t in task_names for m in models]
        board = leaderboard.analyse([r for r in recs if r], n_boot=args.n_boot)
        for t in task_names:
            tr = board.tasks[t]
            for m in tr.models:
                p, lo, hi = m.scores["auroc"]
                half.setdefault((t, m.model), []).append((hi - lo) / 2)
                rows.append((t, m.model, n, tr.n_recordings, p, lo, hi))
    per_unit = ds.spec.records_per_shard * len(ds.spec.speeds_rpm) * len(ds.spec.loads_nm)
    lines = [f"AUROC and its 95 % unit-bootstrap interval against the number of units (dataset {spec.name}: the "
             f"leaderboard's per-unit design, {per_unit} recordings per unit; protocol of the leaderboard, "
             f"repetition 0; {args.n_boot} resamples).  With few units the percentile bootstrap "
             "understates the spread (the curve flattens at the left), one more reason for many units.\n",
             "| task | model | units | test recordings | AUROC [95 % CI] | half-width |", "|---|---|---|---|---|---|"]
    for t, model, n, n_rec, p, lo, hi in rows:
        lines.append(f"| {t} | {model} | {n} | {n_rec} | {p:.3f} [{lo:.3f}, {hi:.3f}] | {(hi - lo) / 2:.3f} |")
    lb_units = base.units
    for (t, model), hw in half.items():
        k = hw[-1] * math.sqrt(sizes[-1])
        need = math.ceil((k / TARGET_HALF_WIDTH) ** 2)
        lines.append(f"\n{t}, {model}: half-width × √units ≈ {k:.3f} at {sizes[-1]} units, so a half-width of "
                     f"{TARGET_HALF_WIDTH} needs ≈ {need} units by the 1/√n law; at the leaderboard's {lb_units} "
                     f"units it predicts {k / math.sqrt(lb_units):.3f}.")
    text = (f"<!-- generated by `python experiments/power.py`; simulator_version={SIMULATOR_VERSION} -->\n"
            + "\n".join(lines) + "\n")
    out = Path(args.out)
    write_text(out / "power.md", text)
    _plot(sizes, half, lb_units, out / "power.png")
    print(text)
    return 0


def _plot(sizes, half, lb_units, path):
    from gearbench.plotting import save, subplots

    fig, ax = subplots(figsize=(6.5, 4.2))
    x = np.asarray(sizes, dtype=float)
    for (t, model), hw in half.items():
        (line,) = ax.plot(x, hw, "o-", label=f"{t}: {model}")
        ax.plot(x, hw[-1] * np.sqrt(x[-1] / x), ":", color=line.get_color(), lw=0.8)
    ax.axhline(TARGET_HALF_WIDTH, color="k", ls="--", lw=0.8, label=f"acceptance: half-width {TARGET_HALF_WIDTH}")
    ax.axvline(lb_units, color="grey", lw=0.8, label=f"leaderboard: {lb_units} units")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(x, [str(int(v)) for v in x])
    ax.xaxis.set_minor_formatter("")
    ax.set_xlabel("units (simulated gearboxes)")
    ax.set_ylabel("half-width of the 95 % AUROC interval")
    ax.set_title("Interval width against units (dotted: 1/√n through the largest)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    save(fig, path)


if __name__ == "__main__":
    sys.exit(main())
