"""Calibration of the leaderboard's intervals and verdicts on synthetic clustered scores of known truth.

    python experiments/calibration_study.py [--sims 1000] [--n-boot 1000] [--out docs/leaderboard/calibration_study.md]

Scores of detector *k* on a recording of unit *i* (healthy y = 0, cracked y = 1):
``s = a_k·u_{k,i} + μ_k·y + e``, unit effects ``u ~ N(0, 1)`` drawn per unit, noise ``e ~ N(0, 1)`` per
recording.  The truth is known in closed form or by a large Monte Carlo:

* between-gearbox AUROC ``Φ(μ / √(2a² + 2))`` (a cracked recording of one unit against a healthy one of
  another);
* realised FPR / TPR of the deployed threshold (the (1 − α) quantile of the healthy scores of the
  fold's validation units, ``gearbench.bench.metrics.threshold_at_fpr``): the expectation over validation
  draws of ``1 − Φ(t / √(a² + 1))`` (healthy) or ``1 − Φ((t − μ) / √(a² + 1))`` (cracked) on new units,
  by Monte Carlo over 20 000 validation draws of the same sizes.

Unit-effect regimes: ``none`` (a = 0), ``moderate`` (a = 1), ``dominant`` (a = 4, like ``raw_rms``, whose
healthy residual varies from unit to unit far more than a small crack changes it), and ``refit``
(moderate, three repetitions on three CV partitions, each refit drawing the detector's signal
μ_r ~ N(μ, 0.1²)).  **Estimands** are those of the procedure, not of the fitted models: the expectation
over new gearboxes, over refits (``refit``: ``Φ(μ / √(2a² + 2 + τ²))`` for the AUROC) and, for the
deployed rates, over the calibration draw (a threshold set on validation units of the fold's size), so
the calibration error is inside the target.  Every simulation runs the real protocol
(:class:`gearbench.bench.tasks.Task` 5-fold over units, validation = next fold) and the leaderboard's own
interval code (:func:`gearbench.bench.refit.score_interval`, :func:`gearbench.bench.verdicts.claims`,
the same calls :mod:`gearbench.bench.analysis` makes): AUROC and differences by the studentized unit
bootstrap on the unbiased U-statistic variance, with three repetitions the refit component in the pivot
(:mod:`gearbench.bench.ustat`), deployed rates by the slot bootstrap over test and calibration units
(:meth:`gearbench.bench.deployed.DeployedRate.unit_variance`; with three repetitions the variance of
their mean over units and partitions plus the refit noise beyond the partitions') on the logit scale.

Checked (acceptance: every coverage in [0.93, 0.97], family-wise false "beats" rate ≤ 0.05):

1. coverage of the 95 % AUROC interval (between-gearbox estimator), at the true AUROC 0.75 and, for
   a chance detector of the regime's unit sensitivity, at 0.5 (there the pair kernel is nearly
   degenerate);
2. coverage of the paired-difference interval of two detectors with equal true AUROC but different unit
   sensitivity (a = 0 against the regime's a; truth 0);
3. coverage of the realised FPR and TPR intervals at the deployed 5 % and 1 % thresholds, calibration
   units' uncertainty included, for both calibration designs of the registry: the validation fold
   (``val``, learned models) and every other fold (``train+val``, fixed indicators; columns marked so);
4. family-wise rate of any false "beats" among 22 chance detectors (μ = 0, unit sensitivities cycling
   over 0, 1, 4 and the regime's a) under the simultaneous max-T band (``refit``: also the same band
   without the refit component, as the leaderboard had it).

For reference the old all-pairs AUROC estimator (``auroc_all_pairs``) is scored against the same truth.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from functools import cache

import numpy as np
from scipy.stats import norm

from gearbench._io import write_text
from gearbench.bench import metrics, refit, verdicts
from gearbench.bench.tasks import Task

REGIMES = {"none": (0.0, 1), "moderate": (1.0, 1), "dominant": (4.0, 1), "refit": (1.0, 3)}
#: true between-gearbox AUROC of the detectors whose intervals are checked
TRUE_AUROC = 0.75
N_HEALTHY, N_CRACKED = 24, 8  # recordings per unit (the leaderboard dataset has 24 healthy per unit)
N_CHANCE = 22
REFIT_SD = 0.1
FPRS = (0.05, 0.01)
#: calibration designs of the deployed thresholds (gearbench.bench.models.register: ``calibration``)
DESIGNS = ("val", "train+val")


def mu_for(a: float, auroc: float = TRUE_AUROC) -> float:
    """Signal μ giving the between-gearbox AUROC ``auroc`` at unit sensitivity ``a``."""
    return float(norm.ppf(auroc) * math.sqrt(2 * a * a + 2))


def _layout(n_units: int):
    unit = np.repeat(np.arange(n_units), N_HEALTHY + N_CRACKED)
    y = np.tile(np.r_[np.zeros(N_HEALTHY, bool), np.ones(N_CRACKED, bool)], n_units)
    return unit, y


def _protocol(n_units: int, n_reps: int):
    """Per repetition: (test fold of each unit, {fold: validation units}) of the real task protocol."""
    task = Task("study", "detect", repetitions=max(n_reps, 1))
    out = []
    for r in range(n_reps):
        fold_of = np.empty(n_units, dtype=int)
        val = {}
        for f, us in enumerate(task.unit_folds(np.arange(n_units), r)):
            fold_of[us["test"]] = f
            val[f] = us["val"]
        out.append((fold_of, val))
    return out


def calibration_units(n_units: int, fold_of, val: dict, f: int, design: str):
    """Units whose healthy recordings set fold f's threshold: its validation fold, or every other fold."""
    if design == "val":
        return val[f]
    if design == "train+val":
        return np.flatnonzero(fold_of != f)
    raise ValueError(f"design = {design!r} is not one of ['val', 'train+val']")


@cache
def deployed_truth(a: float, mu: float, n_units: int, n_reps: int, fpr: float, draws: int = 20000,
                   refit_sd: float = 0.0, design: str = "val") -> tuple:
    """(FPR, TPR) expected of the deployed threshold on new units, weighted as the pooled estimate.

    With refits (signal μ_r ~ N(μ, τ²) per repetition) the TPR is also averaged over μ_r:
    ``E Φ̄((t − μ_r)/s) = Φ̄((t − μ)/√(s² + τ²))``; healthy scores do not depend on μ.  ``design``: the
    calibration units of a fold (:func:`calibration_units`).
    """
    rng = np.random.default_rng([int(1000 * a), int(1000 * mu), n_units, int(1e4 * fpr), len(design)])
    sd = math.sqrt(a * a + 1)
    sd_c = math.sqrt(a * a + 1 + refit_sd**2)
    cache = {}
    fp = tp = w = 0.0
    for fold_of, val in _protocol(n_units, n_reps):
        for f in val:
            nv = calibration_units(n_units, fold_of, val, f, design).size
            if nv not in cache:
                h = a * rng.standard_normal((draws, nv, 1)) + rng.standard_normal((draws, nv, N_HEALTHY))
                h = np.sort(h.reshape(draws, -1), axis=1)
                k = math.floor(fpr * h.shape[1])
                t = h[:, h.shape[1] - 1 - k]
                cache[nv] = (float(np.mean(norm.sf(t / sd))), float(np.mean(norm.sf((t - mu) / sd_c))))
            n_test = float(np.sum(fold_of == f))
            fp += n_test * cache[nv][0]
            tp += n_test * cache[nv][1]
            w += n_test
    return fp / w, tp / w


def _scores(rng, unit, y, a, mu, n_units):
    return a * rng.standard_normal(n_units)[unit] + mu * y + rng.standard_normal(unit.size)


def one_simulation(args) -> dict:
    """Every check of one simulated benchmark (seeded by ``(sim, n_units, regime)``)."""
    sim, n_units, regime, n_boot = args
    a, n_reps = REGIMES[regime]
    rng = np.random.default_rng([sim, n_units, list(REGIMES).index(regime), 7])
    unit1, y1 = _layout(n_units)
    proto = _protocol(n_units, n_reps)
    # rows of every repetition: all recordings, each in its test fold
    unit = np.tile(unit1, n_reps)
    y = np.tile(y1, n_reps)
    rep = np.repeat(np.arange(n_reps), unit1.size)
    fold = np.concatenate([p[0][unit1] for p in proto])
    boot = metrics.UnitBootstrap(np.arange(n_units), n_boot=n_boot, seed=sim)
    col = boot.columns(unit)
    mu = mu_for(a)
    out = {}

    def score_of(a_k, mu_k, refit=0.0):
        base = _scores(rng, unit1, y1, a_k, 0.0, n_units)
        mus = mu_k + refit * rng.standard_normal(n_reps)
        return np.concatenate([base + m * y1 for m in mus]), mus

    def covered(stat, truth, name):
        _point, lo, hi, rep_points, unit_reps = refit.score_interval(stat, boot.counts, n_reps)
        out[name] = bool(lo <= truth <= hi)
        return rep_points, unit_reps

    refit_sd = REFIT_SD if n_reps > 1 else 0.0
    # 1. AUROC of a detector in this regime (with refit noise in the refit regime); the estimand is the
    # expectation over new units and over refits: E Φ(μ_r / σ) = Φ(μ / √(σ² + τ²)), μ_r ~ N(μ, τ²)
    s, _mus = score_of(a, mu, refit_sd)
    auc_truth = float(norm.cdf(mu / math.sqrt(2 * a * a + 2 + refit_sd**2)))
    stat_a = metrics.BetweenUnitAUROC(y, s, fold, col, n_units, rep)
    covered(stat_a, auc_truth, "auroc")
    covered(metrics.StratifiedAUROC(y, s, fold, col, n_units, rep), auc_truth, "auroc_all_pairs (old)")
    # 2. paired difference against a unit-insensitive detector of the same true AUROC (no refit noise)
    s0, _mus0 = score_of(0.0, mu_for(0.0), 0.0)
    stat_0 = metrics.BetweenUnitAUROC(y, s0, fold, col, n_units, rep)
    d_truth = auc_truth - float(norm.cdf(mu_for(0.0) / math.sqrt(2)))
    covered(stat_a - stat_0, d_truth, "paired difference")
    # 3. deployed rates, calibration units' uncertainty included (DeployedRate.unit_variance, refit component)
    for design in DESIGNS:
        cal = {}
        for r, (fold_of, val) in enumerate(proto):
            for f in val:
                m = (rep == r) & np.isin(unit, calibration_units(n_units, fold_of, val, f, design)) & ~y
                cal[(r, f)] = (col[m], s[m])
        for fpr in FPRS:
            fpr_t, tpr_t = deployed_truth(a, mu, n_units, n_reps, fpr, refit_sd=refit_sd, design=design)
            tag = f"{fpr:.0%}" + ("" if design == "val" else f" ({design})")
            covered(metrics.DeployedRate(s, ~y, fold, col, n_units, cal, fpr, rep, healthy=True), fpr_t,
                    f"FPR @ deployed {tag}")
            covered(metrics.DeployedRate(s, y, fold, col, n_units, cal, fpr, rep), tpr_t, f"TPR @ deployed {tag}")
    # 4. 22 chance detectors: any false "beats" under the simultaneous band
    sens = [(0.0, 1.0, 4.0, a)[k % 4] for k in range(N_CHANCE)]
    points, reps, per_rep, marginal = [], [], [], []
    for a_k in sens:
        sc, _ = score_of(a_k, 0.0, refit_sd)
        p, lo, hi, rp, ur = refit.score_interval(metrics.BetweenUnitAUROC(y, sc, fold, col, n_units, rep),
                                                 boot.counts, n_reps)
        points.append(p)
        reps.append(ur)
        per_rep.append(rp)
        marginal.append(not lo <= 0.5 <= hi)
        if len(marginal) == 4:  # the fourth has the regime's unit sensitivity: its interval at the null
            out["auroc at chance (0.5)"] = bool(lo <= 0.5 <= hi)
    res = verdicts.claims([str(k) for k in range(N_CHANCE)], points, np.column_stack(reps), 1,
                          verdicts.MARGINS["auroc"], df=n_units - 1, rep_points=np.column_stack(per_rep), seed=sim)
    out["_false_beats"] = any(v in ("better", "worse") for v in res["pairs"].values())
    if n_reps > 1:  # the same band without the refit component (units only), for comparison
        old = verdicts.claims([str(k) for k in range(N_CHANCE)], points, np.column_stack(reps), 1,
                              verdicts.MARGINS["auroc"], df=n_units - 1)
        out["_false_beats_units_only"] = any(v in ("better", "worse") for v in old["pairs"].values())
    out["_marginal_false"] = any(marginal)
    out["_best_point"] = float(max(points))
    return out


def run_cell(n_units: int, regime: str, sims: int, n_boot: int, ex=None) -> dict:
    """``{check: rate}`` of one (units, regime) cell over ``sims`` simulations."""
    jobs = [(s, n_units, regime, n_boot) for s in range(sims)]
    results = list(ex.map(one_simulation, jobs, chunksize=4)) if ex is not None else [one_simulation(j) for j in jobs]
    cell = {}
    for res in results:
        for k, v in res.items():
            cell.setdefault(k, []).append(v)
    return {k: float(np.mean(v)) for k, v in cell.items()}


def _one_blas_thread() -> None:
    """A worker process uses one BLAS thread (the small products of a simulation lose to thread overhead)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)


def run_study(sizes=(24, 96), regimes=tuple(REGIMES), sims: int = 1000, n_boot: int = 1000, workers: int = 1,
              on_cell=None) -> dict:
    """``{(n_units, regime): {check: rate}}`` over ``sims`` simulations each (``on_cell(table)`` after each cell)."""
    table = {}
    ex = ProcessPoolExecutor(workers, initializer=_one_blas_thread) if workers > 1 else None
    try:
        for n in sizes:
            for r in regimes:
                table[(n, r)] = run_cell(n, r, sims, n_boot, ex)
                if on_cell is not None:
                    on_cell(table)
    finally:
        if ex is not None:
            ex.shutdown()
    return table


def markdown(table: dict, sims: int, n_boot: int, seconds: float) -> str:
    """The study's result as Markdown (coverage per interval type, family-wise false-verdict rates)."""
    se = math.sqrt(0.95 * 0.05 / sims)
    se_fw = math.sqrt(0.05 * 0.95 / sims)
    seen = [k for cell in table.values() for k in cell if not k.startswith("_")]
    types = sorted(dict.fromkeys(seen), key=lambda k: (k.startswith("auroc_all"), seen.index(k)))
    lines = [f"Calibration study: {sims} simulations per cell, {n_boot} bootstrap resamples, "
             f"{N_HEALTHY} healthy + {N_CRACKED} cracked recordings per unit, 5-fold over units "
             f"(`python experiments/calibration_study.py --sims {sims} --n-boot {n_boot}`, {seconds:.0f} s wall "
             "on a shared machine).  Estimands: the procedure's scores over new gearboxes, refits and "
             "calibration draws (the script's docstring).  "
             f"Coverage of the 95 % intervals (binomial SE at 0.95: {se:.3f}); acceptance: every interval type "
             "in [0.93, 0.97] except the old estimator, kept for comparison.\n",
             "| units | regime | " + " | ".join(types) + " |", "|---|---|" + "---|" * len(types)]
    checked = [(cell[t]) for cell in table.values() for t in types if t in cell and not t.startswith("auroc_all")]
    inside = sum(0.93 <= c <= 0.97 for c in checked)
    consistent = sum(0.93 - 2 * se <= c <= 0.97 + 2 * se for c in checked)
    for (n, r), cell in sorted(table.items()):
        lines.append(f"| {n} | {r} | " + " | ".join("—" if t not in cell else f"{cell[t]:.3f}" for t in types) + " |")
    lines.append(f"\nCells of the checked interval types inside [0.93, 0.97]: {inside} of {len(checked)}; within two "
                 f"Monte Carlo SE of it ([{0.93 - 2 * se:.3f}, {0.97 + 2 * se:.3f}]): {consistent} of {len(checked)}.")
    lines += ["", "Estimands of the deployed rates with `val` calibration (expected realised rate of a threshold "
              "set on the fold's validation units, on new gearboxes) and the healthy calibration recordings per "
              "fold: a 1 % target is attainable only as (k + 1)/(M + 1) in expectation with iid scores, "
              "k = ⌊0.01·M⌋.\n",
              "| units | regime | calibration recordings M | FPR @ 5 % | TPR @ 5 % | FPR @ 1 % | TPR @ 1 % |",
              "|---|---|---|---|---|---|---|"]
    for (n, r) in sorted(table):
        a, n_reps = REGIMES[r]
        sizes = sorted({N_HEALTHY * vu.size for _, val in _protocol(n, n_reps) for vu in val.values()})
        rates = [deployed_truth(a, mu_for(a), n, n_reps, f, refit_sd=REFIT_SD if n_reps > 1 else 0.0)
                 for f in FPRS]
        lines.append(f"| {n} | {r} | {'–'.join(map(str, sizes))} | {rates[0][0]:.4f} | {rates[0][1]:.3f} | "
                     f"{rates[1][0]:.4f} | {rates[1][1]:.3f} |")
    lines += ["", f"{N_CHANCE} chance detectors (true AUROC 0.5, unit sensitivities 0, 1, 4 and the regime's): "
              "family-wise rate of any false \"beats\" under the simultaneous max-T band (acceptance ≤ 0.05, "
              f"binomial SE at 0.05: {se_fw:.3f}), for `refit` also under the band without the refit component, "
              "the rate with one marginal 95 % interval per detector (at least one excluding 0.5), and the mean "
              "best point estimate.\n",
              "| units | regime | any false beats (max-T band) | same, band without refit component "
              "| any marginal interval excluding 0.5 | mean best AUROC |",
              "|---|---|---|---|---|---|"]
    for (n, r), cell in sorted(table.items()):
        old = cell.get("_false_beats_units_only")
        lines.append(f"| {n} | {r} | {cell['_false_beats']:.3f} | {'—' if old is None else f'{old:.3f}'} | "
                     f"{cell['_marginal_false']:.3f} | {cell['_best_point']:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--sims", type=int, default=1000, help="simulations per (units, regime)")
    ap.add_argument("--n-boot", type=int, default=1000, help="bootstrap resamples")
    ap.add_argument("--sizes", type=int, nargs="+", default=[24, 96], help="numbers of units")
    ap.add_argument("--regimes", nargs="+", default=list(REGIMES), choices=list(REGIMES), help="unit-effect regimes")
    ap.add_argument("--workers", type=int, default=1, help="worker processes")
    ap.add_argument("--out", default="docs/leaderboard/calibration_study.md", help="Markdown output")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()

    def write(table):
        text = markdown(table, args.sims, args.n_boot, time.perf_counter() - t0)
        write_text(args.out, "<!-- generated by `python experiments/calibration_study.py` -->\n" + text)
        return text

    print(write(run_study(tuple(args.sizes), tuple(args.regimes), sims=args.sims, n_boot=args.n_boot,
                          workers=args.workers, on_cell=write)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
