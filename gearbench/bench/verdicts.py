"""Controlled verdicts: family-wise error control, equivalence, the best model's uncertainty, cross-dataset claims.

Every comparison rests on the unit bootstrap of :mod:`gearbench.bench.metrics` (test units resampled;
the same resamples for every model of a task, so differences are paired) and, when a task has several
CV repetitions, on the between-repetition variance of :mod:`gearbench.bench.refit` (refit variance).

**Family-wise control.**  The claims of a task are all the pairwise differences of its models' main
scores.  They are judged together by a *simultaneous max-T band* (single-step, Westfall & Young
1993; Romano & Wolf 2005): with the bootstrap standard error ``se_ij`` of every pair's difference
``d_ij``, the critical value ``c`` is the (1 − α) quantile over resamples of
``max_ij |d*_ij − d_ij| / se_ij``, carried to Student's t with units − 1 degrees of freedom (the
standard errors are estimated from the units), and every band is ``d_ij ± c·se_ij``.  With repetitions
``se_ij² = V_u + V_r`` (unit bootstrap + between-repetition variance of the difference / R), the
resampled deviations include normal refit deviations of every model, and ``c`` is carried to t at each
pair's Satterthwaite degrees of freedom (3 repetitions give the refit part 2).  All bands cover their true
differences at once with probability ≈ 1 − α, so the probability of *any* false "beats" on a task
is ≤ α whatever the number of models (checked by ``experiments/calibration_study.py``).

**Verdicts** of a difference (model minus reference, oriented so that positive is better):

* ``better`` / ``worse`` — the simultaneous band excludes 0;
* ``equivalent`` — the band lies inside ``±δ``, the equivalence margin declared per score
  (:data:`MARGINS`; the two one-sided tests at the band's level);
* ``inconclusive`` — neither: the data cannot tell (a band covering 0 is **not** a tie).

**Best model.**  ``P(best)`` of a model is the fraction of resamples in which it has the best main
score (ties shared): the identity of the best carries its own uncertainty.

**Cross-dataset claims.**  Tasks of one dataset share its units: their scores are not independent
blocks, so no rank test (Friedman/Nemenyi) or aggregate is formed over them.  A cross-dataset
comparison is made only over datasets with disjoint units and independent seeds (different spec
``seed``): the *probability of improvement* of A over B (Agarwal et al. 2021, rliable) per task
name, ``P(A > B)`` over pairs of repetitions (ties ½), averaged over the independent datasets; its
interval from independent unit bootstraps of the datasets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import metrics, refit

#: equivalence margins δ per score (the largest difference called negligible), in the score's unit
MARGINS = {"auroc": 0.01, "auroc_all_pairs": 0.01, "mae_mm": 0.02, "mae_cl_points": 1.0}
#: family-wise error rate of the verdicts of one task
ALPHA = 0.05


@dataclass
class Band:
    """Simultaneous bands of all pairwise differences ``points[i] − points[j]`` of a family."""

    diff: np.ndarray  # (m, m) point differences
    se: np.ndarray  # (m, m) standard errors (with the refit component when there are repetitions)
    crit: float  # critical value c of the max-T statistic, carried to t at the units' df
    alpha: float
    crit_pair: np.ndarray | None = None  # (m, m) per-pair critical values (Satterthwaite df), else ``crit``
    df: np.ndarray | None = None  # (m, m) per-pair degrees of freedom

    @property
    def half(self) -> np.ndarray:
        """Half-widths ``c_ij·se_ij``."""
        return (self.crit if self.crit_pair is None else self.crit_pair) * self.se

    @property
    def low(self) -> np.ndarray:
        """Lower ends ``d − c·se``."""
        return self.diff - self.half

    @property
    def high(self) -> np.ndarray:
        """Upper ends ``d + c·se``."""
        return self.diff + self.half


def _to_t(crit: float, df):
    """A normal-scale critical value carried to the same tail of Student's t with ``df`` degrees of freedom."""
    from scipy.stats import norm, t

    return t.isf(norm.sf(crit), df)


def simultaneous_band(points, replicates, alpha: float = ALPHA, df: int | None = None, rep_points=None,
                      seed: int = 0) -> Band:
    """Max-T simultaneous band of every pairwise difference (module docstring).

    Parameters
    ----------
    points : array-like, shape (m,)
        Point values of the m members of the family.
    replicates : array-like, shape (resamples, m)
        Their bootstrap replicates on the same resamples (rows with a NaN are dropped); with
        ``rep_points``, unit-bootstrap replicates of the mean over repetitions (every repetition weighted
        equally).
    alpha : float
        Family-wise error rate.
    df : int, optional
        Degrees of freedom of the unit component of the standard errors (units − 1).  With few units a
        studentised difference has heavier tails than the bootstrap's max-T distribution (its standard
        error is itself estimated from the units): the bootstrap critical value ``c`` is carried to the same
        two-sided tail of Student's t with ``df`` degrees of freedom, ``t_df⁻¹(Φ(c))`` (measured: at 24 units
        the family-wise false-"beats" rate among 22 chance detectors is 0.08–0.14 without it).
    rep_points : array-like, shape (R, m), optional
        Per-repetition point values (R > 1: refit variance, :mod:`gearbench.bench.refit`).  Then every
        pair's variance is ``V_u + V_r`` (unit bootstrap + between-repetition variance of its difference / R),
        the max-T statistic's refit part is drawn as independent normal deviations of the models (variance
        their own between-repetition variance / R, seeded by ``seed``), and ``c`` is carried to t at each
        pair's Satterthwaite degrees of freedom (``df`` for the units, R − 1 for the refits).

    Returns
    -------
    Band
        Pairs with zero standard error (identical replicates) get a zero-width band at their difference.
    """
    if not 0 < alpha < 1:
        raise ValueError(f"alpha = {alpha!r} is outside the allowed range (0, 1)")
    if df is not None and df < 1:
        raise ValueError(f"df = {df!r} is outside the allowed range [1, inf)")
    p = np.asarray(points, dtype=float)
    R = np.asarray(replicates, dtype=float)
    if R.ndim != 2 or R.shape[1] != p.size:
        raise ValueError(f"replicates of shape {R.shape}, expected (resamples, {p.size})")
    P = None
    if rep_points is not None:
        P = np.atleast_2d(np.asarray(rep_points, dtype=float))
        if P.shape[1] != p.size:
            raise ValueError(f"rep_points of shape {P.shape}, expected (repetitions, {p.size})")
        if P.shape[0] < 2:
            P = None
    R = R[~np.isnan(R).any(axis=1)]
    R = np.where(np.isinf(R), np.nan, R)  # "never" (inf) levels have no difference: excluded below
    diff = p[:, None] - p[None, :]
    m = p.size
    iu = np.triu_indices(m, 1)
    if R.shape[0] < 2 or iu[0].size == 0:
        return Band(diff, np.zeros((m, m)), math.nan if iu[0].size else 0.0, alpha)
    D = R[:, iu[0]] - R[:, iu[1]]
    vu = np.nanvar(D, axis=0, ddof=1)
    vr = np.zeros_like(vu)
    dev = D - diff[iu]
    if P is not None:
        n_reps = P.shape[0]
        vr = np.var(P[:, iu[0]] - P[:, iu[1]], axis=0, ddof=1) / n_reps
        sd_model = np.sqrt(np.var(P, axis=0, ddof=1) / n_reps)
        z = np.random.default_rng([seed, 17]).standard_normal((R.shape[0], m)) * sd_model
        dev = dev + (z[:, iu[0]] - z[:, iu[1]])
    se_u = np.sqrt(vu + vr)
    ok = np.isfinite(se_u) & (se_u > 0) & np.isfinite(diff[iu])
    se = np.zeros((m, m))
    se[iu] = np.where(ok, se_u, 0.0)
    se = se + se.T
    if not ok.any():
        return Band(diff, se, 0.0, alpha)
    T = np.nanmax(np.abs(dev[:, ok]) / se_u[ok], axis=1)
    crit_z = float(np.quantile(T[np.isfinite(T)], 1 - alpha))
    crit = crit_z if df is None else float(_to_t(crit_z, df))
    if P is None:
        return Band(diff, se, crit, alpha)
    cp, dfp = _crit_at(crit_z, vu, vr, df, P.shape[0])
    crit_pair, df_pair = np.zeros((m, m)), np.full((m, m), np.inf)
    crit_pair[iu], df_pair[iu] = cp, dfp
    return Band(diff, se, crit, alpha, crit_pair + crit_pair.T, np.minimum(df_pair, df_pair.T))


def family_intervals(points, replicates, alpha: float = ALPHA, df: int | None = None, rep_points=None,
                     seed: int = 0) -> tuple:
    """Simultaneous max-T intervals ``(low, high)`` of a family of statistics (columns of ``replicates``).

    The same construction as :func:`simultaneous_band` for any family (e.g. several paired differences
    against 0): all intervals cover their truths at once with probability ≈ 1 − ``alpha``; ``rep_points``
    (R, m) adds the refit component as there.
    """
    p = np.asarray(points, dtype=float)
    R = np.asarray(replicates, dtype=float)
    if R.ndim != 2 or R.shape[1] != p.size:
        raise ValueError(f"replicates of shape {R.shape}, expected (resamples, {p.size})")
    R = R[~np.isnan(R).any(axis=1)]
    if R.shape[0] < 2:
        return p.copy(), p.copy()
    vu = np.var(R, axis=0, ddof=1)
    vr = np.zeros_like(vu)
    dev = R - p
    P = None if rep_points is None else np.atleast_2d(np.asarray(rep_points, dtype=float))
    if P is not None and P.shape[0] > 1:
        vr = np.var(P, axis=0, ddof=1) / P.shape[0]
        dev = dev + np.random.default_rng([seed, 17]).standard_normal(dev.shape) * np.sqrt(vr)
    se = np.sqrt(vu + vr)
    ok = se > 0
    if not ok.any():
        return p.copy(), p.copy()
    crit_z = float(np.quantile(np.max(np.abs(dev[:, ok]) / se[ok], axis=1), 1 - alpha))
    if P is None or P.shape[0] < 2:
        crit = crit_z if df is None else float(_to_t(crit_z, df))
        return p - crit * se, p + crit * se
    crit, _ = _crit_at(crit_z, vu, vr, df, P.shape[0])
    return p - crit * se, p + crit * se


def _crit_at(crit_z: float, vu, vr, df, n_reps: int) -> tuple:
    """``crit_z`` carried to t at the Welch–Satterthwaite df of ``V_u`` (``df``) + ``V_r`` (R − 1)."""
    df_u = math.inf if df is None else df
    with np.errstate(invalid="ignore", divide="ignore"):
        den = (0.0 if math.isinf(df_u) else vu * vu / df_u) + vr * vr / (n_reps - 1)
        dfp = np.where(den > 0, (vu + vr) ** 2 / np.where(den > 0, den, 1.0), df_u)
    return np.where(np.isinf(dfp), crit_z, _to_t(crit_z, np.where(np.isinf(dfp), 1.0, dfp))), dfp


def verdict(low: float, high: float, sign: int, margin: float) -> str:
    """``better`` / ``worse`` / ``equivalent`` / ``inconclusive`` of a band (module docstring).

    ``sign`` is +1 where higher is better, −1 where lower is.
    """
    if math.isnan(low) or math.isnan(high):
        return "inconclusive"
    if low > 0 or high < 0:
        return "better" if (low > 0) == (sign > 0) else "worse"
    if -margin < low and high < margin:
        return "equivalent"
    return "inconclusive"


def prob_best(replicates, sign: int) -> np.ndarray:
    """Fraction of resamples (rows) in which each model (column) has the best value, ties shared."""
    R = np.asarray(replicates, dtype=float)
    R = R[~np.isnan(R).any(axis=1)]
    if R.shape[0] == 0:
        return np.full(R.shape[1], np.nan)
    v = sign * R
    best = v == v.max(axis=1, keepdims=True)
    return (best / best.sum(axis=1, keepdims=True)).mean(axis=0)


def claims(names, points, replicates, sign: int, margin: float, alpha: float = ALPHA, df: int | None = None,
           rep_points=None, seed: int = 0) -> dict:
    """All pairwise verdicts of one task's family, under family-wise error ``alpha``.

    ``df``, ``rep_points`` and ``seed`` as in :func:`simultaneous_band`.  ``P(best)`` is counted on the
    same draws as the band (unit resamples, plus the refit deviations with repetitions).  Returns
    ``{"band": Band, "p_best": {name: p}, "pairs": {(a, b): verdict of a against b}}``.
    """
    band = simultaneous_band(points, replicates, alpha, df, rep_points, seed)
    draws = np.asarray(replicates, dtype=float)
    P = None if rep_points is None else np.atleast_2d(np.asarray(rep_points, dtype=float))
    if P is not None and P.shape[0] > 1:
        sd_model = np.sqrt(np.var(P, axis=0, ddof=1) / P.shape[0])
        draws = draws + np.random.default_rng([seed, 17]).standard_normal(draws.shape) * sd_model
    pb = prob_best(draws, sign)
    pairs = {}
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i != j:
                pairs[(a, b)] = verdict(band.low[i, j], band.high[i, j], sign, margin)
    return {"band": band, "p_best": dict(zip(names, pb.tolist(), strict=True)), "pairs": pairs}


# -- cross-dataset comparison over independent blocks ------------------------------------------------
def independent_blocks(datasets: dict) -> tuple[list, str]:
    """The datasets that may form independent blocks, and why the others may not.

    ``datasets``: ``{name: spec seed}``.  Datasets whose seeds repeat share their units (a unit is drawn
    from the spec seed and its index), so only one of each seed is kept.
    """
    seen, keep, dropped = set(), [], []
    for name, seed in sorted(datasets.items()):
        (dropped if seed in seen else keep).append(name)
        seen.add(seed)
    note = "" if not dropped else f"datasets {dropped} repeat the seed of another and are left out"
    return keep, note


def probability_of_improvement(a_reps, b_reps) -> np.ndarray:
    """``P(A > B)`` over pairs of repetitions (ties ½), per resample, averaged over blocks.

    ``a_reps, b_reps``: lists over independent blocks of arrays (resamples, repetitions) of the score
    oriented so that larger is better; returns (resamples,).
    """
    per = []
    for a, b in zip(a_reps, b_reps, strict=True):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        gt = (a[:, :, None] > b[:, None, :]).mean(axis=(1, 2))
        eq = (a[:, :, None] == b[:, None, :]).mean(axis=(1, 2))
        per.append(gt + 0.5 * eq)
    return np.mean(per, axis=0)


def per_repetition(statistic, C: np.ndarray, n_reps: int) -> np.ndarray:
    """Values (resamples, repetitions) of a statistic on every repetition alone (:func:`.refit.per_repetition`)."""
    return refit.per_repetition(statistic, C, n_reps)


def improvement_table(blocks: list, sign: int) -> dict:
    """Probability of improvement of every ordered pair of models over independent blocks.

    ``blocks``: per block, ``{model: (point (1, reps), replicates (resamples, reps))}`` on that block's own
    unit bootstrap (models missing from a block are left out of every pair).  Returns
    ``{(a, b): (point, low, high)}``.
    """
    models = sorted(set.intersection(*[set(b) for b in blocks])) if blocks else []
    out = {}
    for a in models:
        for b in models:
            if a == b:
                continue
            pt = probability_of_improvement([sign * k[a][0] for k in blocks], [sign * k[b][0] for k in blocks])
            reps = probability_of_improvement([sign * k[a][1] for k in blocks], [sign * k[b][1] for k in blocks])
            out[(a, b)] = (float(pt[0]), *metrics.interval(reps))
    return out
