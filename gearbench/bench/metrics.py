"""Scores of detectors and depth estimators, deployed alarm thresholds, and the unit bootstrap.

Detection (label 1 = cracked, score: larger = more likely cracked):

* ``auroc`` — the **between-gearbox AUROC**: the probability that a cracked recording of one gearbox
  outscores a healthy recording of *another* gearbox, the Mann–Whitney statistic with ties counted ½
  over pairs of recordings from different units only, formed inside a fold (one fitted model made
  both scores; :class:`BetweenUnitAUROC`, ``pooled=True`` also pairs across folds), mean over
  repetitions.  Its meaning does not change with the number of units per fold.  The earlier estimator,
  which also counted the pairs inside one gearbox (weight ≈ 1/units per fold, so it mixed the
  within-gearbox AUROC in), is kept as the named variant ``auroc_all_pairs``
  (:class:`StratifiedAUROC`).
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

AUROC is a statistic of *pairs* of gearboxes: in a resample, a pair of recordings from two copies of
one drawn unit is a pair from the same gearbox and is excluded, like the unit's own pairs, so the
replicates estimate the same between-gearbox quantity as the point value (:class:`BetweenUnitAUROC`;
the loop oracle is :func:`gearbench.testing.resampled_auroc_loop`).  Its *interval* is not the percentile
interval of these replicates (their variance carries the pair term several times over when a fold holds
few units) but the studentized bootstrap on the unbiased U-statistic variance
(:meth:`BetweenUnitAUROC.pair_statistic`, :mod:`gearbench.bench.ustat`).

Repetitions (refit variance): with ``repetitions`` the bootstrap also draws, per resample, multinomial
weights of the repetitions (cross-validation partitions with their training seeds), so an interval
holds the variance of refitting on another partition as well as that of drawing other units (a
two-stage bootstrap: units, then repetitions).  The point value weighs every repetition equally.

Deployed rates (:class:`DeployedRate`): the threshold of every fold is re-set in each resample from
the healthy calibration recordings of the drawn units (validation units are resampled as well as test
units), so calibration error is inside the realised-FPR/TPR interval; the interval itself comes from
the slot bootstrap of :meth:`DeployedRate.unit_variance` (every unit's place drawn from all units).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import rankdata

#: target false-alarm rates of the deployed thresholds
TARGET_FPRS = (0.01, 0.05)
#: TPR a crack level needs to count as detected
DETECT_TPR = 0.9
#: repetition weights asking a statistic for every repetition alone: ``statistic(C, EACH)`` is (resamples, reps)
EACH = "each"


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
    """Percentile bootstrap over units (see the module docstring), optionally over repetitions too.

    A resample is a row of :attr:`counts`, the multiplicity of every unit, and (with repetitions) a
    row of :attr:`rep_weights`; a statistic is a callable ``statistic(C, W=None) -> (resamples,)`` of
    a count matrix ``C`` (resamples × units) and repetition weights ``W`` (resamples × repetitions, rows
    summing to 1; ``None``: equal weights), built from per-unit sums (:class:`BetweenUnitAUROC`,
    :class:`DeployedRate`, :func:`weighted_rate`, :func:`weighted_mae`, :func:`weighted_earliest`).

    Parameters
    ----------
    units : array-like
        The units that can be drawn (every test unit of a task; the distinct values are used).
    n_boot : int or None
        Number of resamples (None: the settings table's ``n_boot``).
    seed : int
        Seed of the resamples; the same (units, n_boot, seed, repetitions) give the same draws.
    repetitions : int, optional
        Number of repetitions to resample (two-stage bootstrap); ``None`` or 1: repetitions fixed.
    """

    def __init__(self, units, n_boot: int | None = None, seed: int = 0, repetitions: int | None = None):
        if n_boot is None:
            from .. import _settings as T

            n_boot = T.default("n_boot")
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
        #: (n_boot, repetitions) multinomial weights of the repetitions (rows sum to 1), or None
        self.rep_weights = None
        if repetitions is not None and repetitions != 1:
            if isinstance(repetitions, bool) or not isinstance(repetitions, (int, np.integer)) or repetitions < 1:
                raise ValueError(f"repetitions = {repetitions!r} is outside the allowed range [1, inf]")
            draws = np.random.default_rng([seed, 1]).multinomial(repetitions, np.full(repetitions, 1 / repetitions),
                                                                  size=n_boot)
            self.rep_weights = draws / repetitions

    @property
    def n_boot(self) -> int:
        """Number of bootstrap resamples."""
        return self.picks.shape[0]

    def columns(self, row_units) -> np.ndarray:
        """Each row's index into :attr:`units`."""
        return unit_columns(row_units, self.units)[1]

    def replicates(self, statistic):
        """``(point value, value of every resample)`` of ``statistic``.

        The point value is at unit weights and equal repetition weights; a dict of statistics gives a
        dict of such pairs.
        """
        many = isinstance(statistic, dict)
        stats = statistic if many else {None: statistic}
        ones = np.ones((1, self.units.size))
        out = {}
        for k, fn in stats.items():
            reps = fn(self.counts) if self.rep_weights is None else fn(self.counts, self.rep_weights)
            out[k] = (float(fn(ones)[0]), np.asarray(reps, dtype=float))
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


def _reps(repetition, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(distinct repetitions, each row's index into them)."""
    rep = np.zeros(n, dtype=int) if repetition is None else np.asarray(repetition)
    return np.unique(rep, return_inverse=True)


def _combine(per_rep: np.ndarray, W) -> np.ndarray:
    """Mean over repetitions (columns) of ``per_rep`` with weights ``W`` (None: equal; ``EACH``: every column)."""
    if isinstance(W, str) and W == EACH:
        return per_rep
    if per_rep.shape[1] == 1:
        return per_rep[:, 0]
    if W is None:
        return per_rep.mean(axis=1)
    W = np.asarray(W, dtype=float)
    if W.shape != per_rep.shape:
        raise ValueError(f"repetition weights of shape {W.shape}, expected {per_rep.shape}")
    out = (np.where(W > 0, per_rep, 0.0) * W).sum(axis=1)
    out[np.any(np.isnan(per_rep) & (W > 0), axis=1)] = np.nan
    return out


def _ratio(num, den) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def _pair_blocks(y, s, fold, col, rows, pooled: bool) -> list:
    """Per fold of ``rows`` (one block when ``pooled``): ``(units, M, D)`` over the block's units.

    ``M[u, v]``: correctly ordered (cracked of u, healthy of v) pairs, ties ½; ``D[u, v] = n⁺_u n⁻_v``.
    One sort of the block's healthy scores; each cracked score's counts per healthy unit are read off
    cumulative per-unit counts at its two ``searchsorted`` positions.
    """
    out = []
    groups = [rows] if pooled else [rows[fold[rows] == f] for f in np.unique(fold[rows])]
    for g in groups:
        units, local = np.unique(col[g], return_inverse=True)
        k = units.size
        yg, sg = y[g], s[g]
        lp, ln = local[yg], local[~yg]
        order = np.argsort(sg[~yg], kind="stable")
        sn = sg[~yg][order]
        cum = np.zeros((sn.size + 1, k))
        cum[1:] = np.cumsum(np.eye(k)[ln[order]], axis=0)
        left = np.searchsorted(sn, sg[yg], "left")
        right = np.searchsorted(sn, sg[yg], "right")
        G = 0.5 * (cum[left] + cum[right])  # below + ½ tied
        M = np.zeros((k, k))
        np.add.at(M, lp, G)
        D = np.outer(np.bincount(lp, minlength=k), np.bincount(ln, minlength=k)).astype(float)
        out.append((units, M, D))
    return out


class BetweenUnitAUROC:
    """Between-gearbox AUROC under unit weights: ``statistic(C, W=None) -> (resamples,)``.

    ``M_r[u, v]`` counts the correctly ordered pairs (ties ½) between the cracked recordings of unit *u*
    and the healthy ones of unit *v* in repetition *r*, inside a fold (``pooled``: across the folds of the
    repetition too), ``D_r[u, v] = n⁺_u n⁻_v`` the number of such pairs; the diagonal (pairs inside one
    gearbox) is zero.  With unit multiplicities *c* a resample's AUROC is ``cᵀ M_r c / cᵀ D_r c``: the
    pairs between two copies of one unit are pairs inside one gearbox, and are left out with it.  ``M_r``
    is block-diagonal by fold and is stored by blocks.

    Parameters
    ----------
    y, score, fold : array-like
        Label (cracked), score and fold of every row.
    col : array-like of int
        Row → unit column (:meth:`UnitBootstrap.columns`); ``n_units`` columns.
    n_units : int
        Number of unit columns.
    repetition : array-like, optional
        Repetition (seed) of every row.
    pooled : bool
        Pair recordings of different folds of a repetition too (the pooled-CV variant).
    """

    exclude_same_unit = True

    def __init__(self, y, score, fold, col, n_units: int, repetition=None, pooled: bool = False):
        y = np.asarray(y, dtype=bool)
        s = _finite("score", score)
        fold = np.asarray(fold)
        col = np.asarray(col)
        if col.size and (col.min() < 0 or col.max() >= n_units):
            raise ValueError(f"unit columns outside [0, {n_units})")
        _, ri = _reps(repetition, y.size)
        self.n_units = n_units
        self.blocks = []  # per repetition: [(units, M, D)]
        for r in range(ri.max() + 1):
            blocks = _pair_blocks(y, s, fold, col, np.flatnonzero(ri == r), pooled)
            if self.exclude_same_unit:
                for _, M, D in blocks:
                    np.fill_diagonal(M, 0.0)
                    np.fill_diagonal(D, 0.0)
            self.blocks.append(blocks)

    @staticmethod
    def _quad(Cb, A):
        return ((Cb @ A) * Cb).sum(axis=1)

    def _one(self, C, blocks):
        num = sum(self._quad(C[:, u], M) for u, M, _ in blocks)
        den = sum(self._quad(C[:, u], D) for u, _, D in blocks)
        return _ratio(num, den)

    def __call__(self, C: np.ndarray, W=None) -> np.ndarray:
        """AUROC of each row c of unit weights ``C`` (resamples,), repetitions weighted by ``W``."""
        C = np.asarray(C, dtype=float)
        per = np.column_stack([self._one(C, b) for b in self.blocks])
        return _combine(per, W)

    def pair_statistic(self):
        """Its pair matrices over all units (:class:`gearbench.bench.ustat.PairStatistic`: unbiased variance)."""
        from .ustat import PairStatistic

        return PairStatistic.of(self)

    def __sub__(self, other: BetweenUnitAUROC) -> AUROCDifference:
        """The paired difference ``self − other`` (same test rows) as a statistic."""
        return AUROCDifference(self, other)


class AUROCDifference:
    """Paired difference of two between-gearbox AUROCs on the same test rows: ``statistic(C, W=None)``."""

    def __init__(self, a: BetweenUnitAUROC, b: BetweenUnitAUROC):
        self.a, self.b = a, b
        self.n_units = a.n_units

    def __call__(self, C: np.ndarray, W=None) -> np.ndarray:
        """Difference of each resample (rows of ``C``), repetitions weighted by ``W``."""
        return self.a(C, W) - self.b(C, W)

    def pair_statistic(self):
        """Pair matrices of the difference (:meth:`gearbench.bench.ustat.PairStatistic.__sub__`)."""
        return self.a.pair_statistic() - self.b.pair_statistic()


class StratifiedAUROC(BetweenUnitAUROC):
    """The named variant ``auroc_all_pairs``: fold-stratified AUROC counting the pairs inside a gearbox too.

    ``Σ_f U_f / Σ_f n⁺_f n⁻_f`` over all pairs of a fold; under unit weights a unit's own pairs count
    once per copy and pairs across two copies of one unit not at all:
    ``(cᵀ M c − Σ_u (c_u² − c_u) M[u, u]) / (cᵀ D c − Σ_u (c_u² − c_u) D[u, u])``.  Its expectation mixes
    the within-gearbox AUROC in with weight ≈ 1/(units per fold); kept only for comparison.
    Parameters as :class:`BetweenUnitAUROC`.
    """

    exclude_same_unit = False
    pair_statistic = None  # counts pairs inside a gearbox: not a U-statistic over units
    __sub__ = None

    def _one(self, C, blocks):
        num = den = 0.0
        for u, M, D in blocks:
            Cb = C[:, u]
            extra = Cb * Cb - Cb
            num = num + self._quad(Cb, M) - extra @ np.diag(M)
            den = den + self._quad(Cb, D) - extra @ np.diag(D)
        return _ratio(num, den)


def weighted_rate(event, among, col, n_units: int, repetition=None):
    """``statistic(C, W=None)``: fraction of the rows ``among`` (bool) where ``event`` (bool) holds.

    Under unit weights, per repetition, mean over repetitions (weights ``W``).
    """
    among = np.asarray(among, dtype=bool)
    event = np.asarray(event, dtype=bool) & among
    col = np.asarray(col)
    _, ri = _reps(repetition, among.size)
    e = np.stack([_per_unit(col[ri == r], n_units, event[ri == r]) for r in range(ri.max() + 1)], axis=1)
    a = np.stack([_per_unit(col[ri == r], n_units, among[ri == r]) for r in range(ri.max() + 1)], axis=1)

    def statistic(C, W=None):
        return _combine(_ratio(C @ e, C @ a), W)
    return statistic


def weighted_mae(y_true, y_pred, col, n_units: int, repetition=None):
    """``statistic(C, W=None)``: mean absolute error under unit weights (per repetition, then their mean)."""
    col = np.asarray(col)
    err_all = np.abs(np.asarray(y_true, dtype=float) - _finite("predictions", y_pred))
    _, ri = _reps(repetition, col.size)
    err = np.stack([_per_unit(col[ri == r], n_units, err_all[ri == r]) for r in range(ri.max() + 1)], axis=1)
    n = np.stack([_per_unit(col[ri == r], n_units, np.ones(int(np.sum(ri == r)))) for r in range(ri.max() + 1)], 1)

    def statistic(C, W=None):
        return _combine(_ratio(C @ err, C @ n), W)
    return statistic


def weighted_earliest(flagged, y, level, col, n_units: int, tpr: float = DETECT_TPR):
    """``statistic(C, W=None)``: :func:`earliest_detectable` with per-level TPRs under unit weights.

    Rows of every repetition are pooled (``W`` is ignored: the level is discrete); ``inf``: not reached.
    """
    flagged = np.asarray(flagged, dtype=bool)
    y = np.asarray(y, dtype=bool)
    lv = np.round(np.asarray(level, dtype=float), 9)
    levels = np.unique(lv[y])
    rates = [weighted_rate(flagged, y & (lv == L), col, n_units) for L in levels]

    def statistic(C, W=None):
        if levels.size == 0:
            return np.full(C.shape[0], np.nan)
        return _earliest(np.column_stack([r(C) >= tpr for r in rates]), levels)
    return statistic


def __getattr__(name):
    """The deployed rates live in :mod:`gearbench.bench.deployed` (importable from here as before)."""
    if name in ("DeployedRate", "weighted_threshold"):
        from . import deployed

        return getattr(deployed, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
