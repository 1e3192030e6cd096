"""Speed of the unit bootstrap: the vectorised one against the plain loops.

    python experiments/perf/bench_bootstrap.py [--units 64] [--per-unit 192] [--n-boot 1000] [--out FILE]

Synthetic detection scores of a leaderboard-sized task (``units`` × ``per-unit`` recordings, 5 folds,
ties) are bootstrapped three ways:

* ``before`` — the implementation of the previous release (``metrics.bootstrap_ci``): per resample,
  ``rng.choice`` of units, concatenation of their rows and a rank-based AUROC (one sort per resample);
* ``loop`` — the explicit-pairs oracle :func:`gearbench.testing.resampled_auroc_loop` on the
  resamples of :class:`gearbench.bench.metrics.UnitBootstrap` (timed on the first ``--loop-resamples``
  and scaled): the reference the vectorised code must equal;
* ``vectorised`` — :class:`~gearbench.bench.metrics.StratifiedAUROC`: pair counts between units computed
  once (one sort per unit and fold), then a quadratic form in the unit counts per resample (timed
  including that set-up).

Prints the times, the speed-ups and whether the vectorised replicates equal the loop's bit for bit.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from gearbench import testing
from gearbench.bench import metrics


def before_bootstrap_ci(metric, arrays: dict, units, *, n_boot: int = 1000, seed: int = 0, alpha: float = 0.05):
    """The previous release's ``metrics.bootstrap_ci``, verbatim (the baseline of the speed-up)."""
    units = np.asarray(units)
    uniq = np.unique(units)
    idx_of = {u: np.flatnonzero(units == u) for u in uniq}
    rng = np.random.default_rng(seed)
    vals = []
    for _ in range(n_boot):
        pick = rng.choice(uniq, size=uniq.size, replace=True)
        ix = np.concatenate([idx_of[u] for u in pick])
        v = metric(**{k: np.asarray(a)[ix] for k, a in arrays.items()})
        if v is not None and math.isfinite(v):
            vals.append(v)
    lo, hi = np.quantile(vals, [alpha / 2, 1 - alpha / 2])
    return (float(lo), float(hi))


def plain_loop(boot: metrics.UnitBootstrap, y, score, fold, unit) -> np.ndarray:
    """The same resamples by explicit pairs (:func:`gearbench.testing.resampled_auroc_loop`)."""
    out = np.empty(boot.n_boot)
    for b in range(boot.n_boot):
        out[b] = testing.resampled_auroc_loop(y, score, fold, unit, boot.units[boot.picks[b]])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--units", type=int, default=64, help="test units")
    ap.add_argument("--per-unit", type=int, default=192, help="test recordings per unit")
    ap.add_argument("--n-boot", type=int, default=1000, help="bootstrap resamples")
    ap.add_argument("--loop-resamples", type=int, default=20,
                    help="resamples the explicit-pairs loop runs (its time is scaled to n-boot)")
    ap.add_argument("--out", default=None, help="also write the report to this file")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    unit = np.repeat(np.arange(args.units), args.per_unit)
    fold = unit % 5
    y = rng.random(unit.size) < 0.8
    score = np.round(rng.normal(size=unit.size) + 0.8 * y + 0.3 * rng.normal(size=args.units)[unit], 2)  # ties

    t0 = time.perf_counter()
    before = before_bootstrap_ci(metrics.auroc, {"y": y, "score": score}, unit, n_boot=args.n_boot)
    t_before = time.perf_counter() - t0
    boot = metrics.UnitBootstrap(unit, n_boot=args.n_boot, seed=0)
    n_loop = min(args.loop_resamples, args.n_boot)
    sub = metrics.UnitBootstrap(unit, n_boot=args.n_boot, seed=0)
    sub.picks = boot.picks[:n_loop]  # the first resamples of the same draws
    t0 = time.perf_counter()
    loop = plain_loop(sub, y, score, fold, unit)
    t_loop = (time.perf_counter() - t0) * args.n_boot / n_loop
    t0 = time.perf_counter()
    _, vec = boot.replicates(metrics.StratifiedAUROC(y, score, fold, boot.columns(unit), boot.units.size))
    t_vec = time.perf_counter() - t0
    same = bool(np.array_equal(loop, vec[:n_loop]))
    lines = [f"unit bootstrap of AUROC: {args.units} units x {args.per_unit} recordings, 5 folds, "
             f"{args.n_boot} resamples",
             f"before (previous release, one sort per resample): {t_before:8.3f} s  interval {before[0]:.4f} "
             f"{before[1]:.4f}",
             f"explicit-pairs loop, same resamples:               {t_loop:8.3f} s  (timed on the first {n_loop}, "
             f"scaled to {args.n_boot})",
             f"vectorised (pair counts per unit, once):           {t_vec:8.3f} s  interval "
             f"{metrics.interval(vec)[0]:.4f} {metrics.interval(vec)[1]:.4f}",
             f"speed-up vs before: {t_before / t_vec:.0f}x, vs the explicit-pairs loop: {t_loop / t_vec:.0f}x; "
             f"replicates identical to the loop's (first {n_loop}): {same}",
             "(before counts pairs across two copies of a unit: its interval is of a biased estimator, see "
             "gearbench.bench.metrics)"]
    text = "\n".join(lines)
    print(text)
    if args.out:
        from gearbench._io import write_text

        write_text(args.out, text + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
