"""Scores of detectors and depth estimators, deployed alarm thresholds, and the unit bootstrap.

Detection (label 1 = cracked, score: larger = more likely cracked):

* ``auroc`` — area under the ROC curve, the Mann–Whitney statistic with ties counted ½.  Over the
  folds of a repetition it is *fold-stratified*: the probability that a cracked recording outscores a
  healthy one **of the same fold** (pairs are only formed inside a fold, where one fitted model made
  both scores), ``Σ_f U_f / Σ_f n⁺_f n⁻_f``; over repetitions the mean.
* ``threshold_at_fpr`` — the deployed alarm threshold: the (1 − fpr) empirical quantile of healthy
  *calibration* scores (training / validation units, never test); a recording is flagged when its
  score is strictly above it, so at most ``⌊fpr·n⌋`` calibration recordings are flagged.
* realised ``fpr`` / ``tpr`` — the fractions of healthy / cracked *test* recordings flagged at the
  deployed thresholds.
* ``earliest_detectable`` — the smallest crack level (CL, %) whose recordings, and those of every
  larger level, are flagged with TPR ≥ 0.9; not reached = ``inf``.  Requiring all larger levels too
  keeps one lucky level from counting as "detectable".
* ``oracle_tpr_at_fpr`` — TPR at the threshold read off the *test* set's own healthy scores: an
  operating point no one could deploy, kept only as an oracle column.

Depth estimation: mean absolute error in mm and in crack-level points.

Intervals (:class:`UnitBootstrap`): percentile bootstrap over *units* (the recordings of one simulated
gearbox are resampled together, since they are not independent).  A resample draws ``n_units`` units
with replacement; a unit drawn *m* times weighs its recordings by *m*.  Every statistic here is written
for such integer unit weights from per-unit sums computed once (for AUROC the pair counts between the
cracked recordings of one unit and the healthy ones of another, one sort per unit and fold), so a
resample costs a quadratic form over units instead of a sort of its recordings; the numbers are those of
the plain loop that concatenates the drawn units' recordings (integer and half-integer sums are exact in
float64; MAE equal to rounding).  All models of a task, and all tasks of a dataset, share the same
resamples, so paired differences and aggregates over tasks come from the same draws.

AUROC is a statistic of *pairs*: a unit drawn *m* times contributes its own cracked–healthy pairs
*m* times (once per copy), not *m²*.  A pair of a recording with one from another copy of the same
unit is not a comparison of two gearboxes that happened to be drawn: counting those pairs would give
the within-unit comparisons about twice their weight in an average resample, so the bootstrap
distribution is shifted towards the within-unit AUROC and its percentile interval can miss the point
estimate (measured on `experiments/quick.toml`, `threshold:raw_rms`: point 0.531, resample mean 0.548,
interval [0.534, 0.567]; with the correction 0.532 and [0.524, 0.542]).  The loop oracle is
:func:`gearbench.testing.resampled_auroc_loop`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import rankdata

#: target false-alarm rates of the deployed thresholds
TARGET_FPRS = (0.01, 0.05)
#: TPR a crack level needs to count as detected
DETECT_TPR = 0.9


# -- plain scores ------------------------------------------------------------------------------
def auroc(y, score) -> float:
    """Area under the ROC curve (ties ½); NaN if one class is missing."""
    y = np.asarray(y, dtype=bool)
    s = _finite("score", score)
    pos, neg = s[y], s[~y]
    if pos.size == 0 or neg.size == 0:
        return math.nan
    return float(_mann_whitney(neg, pos) / (pos.size * neg.size))


def _mann_whitney(neg, pos) -> float:
    """U statistic: pairs (cracked, healthy) ordered correctly, ties ½ (average ranks; exact in float64)."""
    r = rankdata(np.concatenate([neg, pos]))
    return float(r[neg.size:].sum() - pos.size * (pos.size + 1) / 2)


def stratified_auroc(y, score, strata) -> float:
    """Σ_f U_f / Σ_f n⁺_f n⁻_f over strata (folds): pairs are formed inside a stratum only."""
    y = np.asarray(y, dtype=bool)
    s = _finite("score", score)
    strata = np.asarray(strata)
    num = den = 0.0
    for g in np.unique(strata):
        m = strata == g
        pos, neg = s[m & y], s[m & ~y]
        if pos.size and neg.size:
            num += _mann_whitney(neg, pos)
            den += pos.size * neg.size
    return num / den if den else math.nan


def threshold_at_fpr(healthy_scores, fpr: float = 0.01) -> float:
    """Threshold flagging at most ``fpr`` of the healthy scores (flag when score > threshold)."""
    if not 0 < fpr < 1:
        raise ValueError(f"fpr = {fpr!r} is outside the allowed range (0, 1)")
    h = np.sort(_finite("healthy_scores", healthy_scores))
    if h.size == 0:
        raise ValueError("no healthy recordings to set the threshold")
    k = math.floor(fpr * h.size)  # at most k healthy recordings may lie above
    return float(h[h.size - 1 - k])


def oracle_tpr_at_fpr(y, score, fpr: float = 0.01) -> float:
    """TPR at the threshold set on the *same* recordings' healthy scores (an oracle operating point)."""
    y = np.asarray(y, dtype=bool)
    s = _finite("score", score)
    if not y.any() or y.all():
        return math.nan
    return float(np.mean(s[y] > threshold_at_fpr(s[~y], fpr)))


def earliest_detectable(flagged, y, level, tpr: float = DETECT_TPR) -> float:
    """Smallest crack level from which every level is flagged with TPR ≥ ``tpr``; ``inf`` if none."""
    flagged = np.asarray(flagged, dtype=bool)
    y = np.asarray(y, dtype=bool)
    lv = np.round(np.asarray(level, dtype=float), 9)
    levels = np.unique(lv[y])
    if levels.size == 0:
        return math.nan
    ok = np.array([np.mean(flagged[y & (lv == L)]) >= tpr for L in levels])
    return float(_earliest(ok[None, :], levels)[0])


def _earliest(ok: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """Per row of ``ok`` (resamples × levels): the smallest level from which every larger one is ok."""
    tail = np.cumprod(ok[:, ::-1], axis=1)[:, ::-1].astype(bool)  # tail[b, j]: ok for every level ≥ j
    first = np.where(tail.any(axis=1), tail.argmax(axis=1), -1)
    return np.where(first >= 0, levels[np.maximum(first, 0)], np.inf)


def mae(y_true, y_pred) -> float:
    """Mean absolute error."""
    y_true = np.asarray(y_true, dtype=float)
    return float(np.mean(np.abs(y_true - _finite("predictions", y_pred))))


def _finite(name, a) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values")
    return a


# -- the unit bootstrap --------------------------------------------------------------------------
def unit_columns(row_units, units=None) -> tuple[np.ndarray, np.ndarray]:
    """``(units, col)``: the sorted distinct units and each row's index into them."""
    row_units = np.asarray(row_units)
    if units is None:
        units, col = np.unique(row_units, return_inverse=True)
        return units, col
    units = np.asarray(units)
    col = np.searchsorted(units, row_units)
    if np.any(col >= units.size) or np.any(units[np.minimum(col, units.size - 1)] != row_units):
        raise ValueError("rows belong to units the bootstrap does not know")
    return units, col


class UnitBootstrap:
    """Percentile bootstrap over units (see the module docstring).

    A resample is a row of :attr:`counts`, the multiplicity of every unit; a statistic is a callable
    ``statistic(C) -> (resamples,)`` of such a count matrix ``C`` (resamples × units), built from per-unit
    sums of its rows (:class:`StratifiedAUROC`, :func:`weighted_rate`, :func:`weighted_mae`,
    :func:`weighted_earliest`), so a resample costs O(units) or O(units²), not O(recordings).

    Parameters
    ----------
    units : array-like
        The units that can be drawn (every test unit of a task; the distinct values are used).
    n_boot : int
        Number of resamples.
    seed : int
        Seed of the resamples; the same (units, n_boot, seed) give the same draws.
    """

    def __init__(self, units, n_boot: int = 1000, seed: int = 0):
        self.units = np.unique(np.asarray(units))
        if self.units.size == 0:
            raise ValueError("the unit bootstrap needs at least one unit")
        if isinstance(n_boot, bool) or not isinstance(n_boot, (int, np.integer)) or n_boot < 1:
            raise ValueError(f"n_boot = {n_boot!r} is outside the allowed range [1, inf]")
        rng = np.random.default_rng(seed)
        #: (n_boot, n_units) indices into ``units`` of the units drawn by each resample
        self.picks = rng.integers(0, self.units.size, size=(n_boot, self.units.size))
        counts = np.zeros((n_boot, self.units.size))
        np.add.at(counts, (np.arange(n_boot)[:, None], self.picks), 1.0)
        #: (n_boot, n_units) multiplicity of each unit in each resample
        self.counts = counts

    @property
    def n_boot(self) -> int:
        """Number of bootstrap resamples."""
        return self.picks.shape[0]

    def columns(self, row_units) -> np.ndarray:
        """Each row's index into :attr:`units`."""
        return unit_columns(row_units, self.units)[1]

    def replicates(self, statistic):
        """``(point value, value of every resample)`` of ``statistic``.

        The point value is at unit weights; a dict of statistics gives a dict of such pairs.
        """
        many = isinstance(statistic, dict)
        stats = statistic if many else {None: statistic}
        ones = np.ones((1, self.units.size))
        out = {k: (float(fn(ones)[0]), np.asarray(fn(self.counts), dtype=float)) for k, fn in stats.items()}
        return out if many else out[None]


def interval(values, alpha: float = 0.05, method: str = "linear") -> tuple[float, float]:
    """Percentile interval of bootstrap replicates.

    NaN replicates are dropped; ``inf`` ("never") is kept at its place in the order.  ``method`` is a
    :func:`numpy.quantile` method, ``"inverted_cdf"`` for discrete values.
    """
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return (math.nan, math.nan)
    lo, hi = np.quantile(v, [alpha / 2, 1 - alpha / 2], method=method)
    return float(lo), float(hi)


# -- statistics of a unit-count matrix C (resamples × units) ------------------------------------------
def _per_unit(col, n_units: int, values) -> np.ndarray:
    return np.bincount(col, weights=np.asarray(values, dtype=float), minlength=n_units)


class StratifiedAUROC:
    """Fold-stratified AUROC under unit weights, averaged over repetitions: ``statistic(C) -> (resamples,)``.

    Pairs (cracked, healthy) are formed inside a (repetition, fold) only.  ``M_r[u, v]`` counts the
    correctly ordered pairs (ties ½) between the cracked recordings of unit *u* and the healthy ones of
    unit *v* in repetition *r* (zero across folds), ``D_r[u, v] = n⁺_u n⁻_v`` within a fold; with unit
    multiplicities *c* the Mann–Whitney count of a resample is ``cᵀ M_r c`` and its number of pairs
    ``cᵀ D_r c``.

    Parameters
    ----------
    y, score, fold : array-like
        Label (cracked), score and fold of every row.
    col : array-like of int
        Row → unit column (:meth:`UnitBootstrap.columns`); ``n_units`` columns.
    repetition : array-like, optional
        Repetition (seed) of every row.
    """

    def __init__(self, y, score, fold, col, n_units: int, repetition=None):
        y = np.asarray(y, dtype=bool)
        s = _finite("score", score)
        fold = np.asarray(fold)
        col = np.asarray(col)
        rep = np.zeros(y.size, dtype=int) if repetition is None else np.asarray(repetition)
        self.M, self.D = [], []
        for r in np.unique(rep):
            M = np.zeros((n_units, n_units))
            D = np.zeros((n_units, n_units))
            for f in np.unique(fold[rep == r]):
                m = (rep == r) & (fold == f)
                pos, neg = np.flatnonzero(m & y), np.flatnonzero(m & ~y)
                n_pos = np.bincount(col[pos], minlength=n_units).astype(float)
                n_neg = np.bincount(col[neg], minlength=n_units).astype(float)
                D += np.outer(n_pos, n_neg)
                for v in np.unique(col[neg]):
                    sv = np.sort(s[neg[col[neg] == v]])
                    below = np.searchsorted(sv, s[pos], "left")
                    tied = np.searchsorted(sv, s[pos], "right") - below
                    M[:, v] += np.bincount(col[pos], weights=below + 0.5 * tied, minlength=n_units)
            self.M.append(M)
            self.D.append(D)

    def __call__(self, C: np.ndarray) -> np.ndarray:
        """AUROC (resamples,) of each row c of unit weights ``C``, mean over repetitions r.

        ``(cᵀ M_r c − Σ_u (c_u² − c_u) M_r[u, u]) / (cᵀ D_r c − Σ_u (c_u² − c_u) D_r[u, u])``: a unit's own
        pairs count once per copy, pairs across two copies of one unit not at all (module docstring).
        """
        auc = np.empty((C.shape[0], len(self.M)))
        extra = C * C - C  # copies' cross pairs of each unit
        for r, (M, D) in enumerate(zip(self.M, self.D, strict=True)):
            num = np.einsum("bu,uv,bv->b", C, M, C, optimize=True) - extra @ np.diag(M)
            den = np.einsum("bu,uv,bv->b", C, D, C, optimize=True) - extra @ np.diag(D)
            with np.errstate(invalid="ignore", divide="ignore"):
                auc[:, r] = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)
        return auc.mean(axis=1) if auc.shape[1] > 1 else auc[:, 0]


def weighted_rate(event, among, col, n_units: int):
    """``statistic(C)``: fraction of the rows ``among`` (bool) where ``event`` (bool) holds, under unit weights."""
    among = np.asarray(among, dtype=bool)
    e = _per_unit(col, n_units, np.asarray(event, dtype=bool) & among)
    a = _per_unit(col, n_units, among)

    def statistic(C):
        d = C @ a
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(d > 0, (C @ e) / np.where(d > 0, d, 1.0), np.nan)
    return statistic


def weighted_mae(y_true, y_pred, col, n_units: int):
    """``statistic(C)``: mean absolute error under unit weights."""
    col = np.asarray(col)
    err = _per_unit(col, n_units, np.abs(np.asarray(y_true, dtype=float) - _finite("predictions", y_pred)))
    n = _per_unit(col, n_units, np.ones(col.size))

    def statistic(C):
        return (C @ err) / (C @ n)
    return statistic


def weighted_earliest(flagged, y, level, col, n_units: int, tpr: float = DETECT_TPR):
    """``statistic(C)``: :func:`earliest_detectable` with per-level TPRs under unit weights (``inf``: not reached)."""
    flagged = np.asarray(flagged, dtype=bool)
    y = np.asarray(y, dtype=bool)
    lv = np.round(np.asarray(level, dtype=float), 9)
    levels = np.unique(lv[y])
    rates = [weighted_rate(flagged, y & (lv == L), col, n_units) for L in levels]

    def statistic(C):
        if levels.size == 0:
            return np.full(C.shape[0], np.nan)
        return _earliest(np.column_stack([r(C) >= tpr for r in rates]), levels)
    return statistic
