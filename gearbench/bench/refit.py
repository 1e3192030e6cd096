"""Two-stage variance of a score averaged over cross-validation repetitions (refit variance).

A task's score is the mean over *R* repetitions (each a CV partition with its own refitted models) of the
per-repetition score, all on the same test units.  Its estimand is the score of the *procedure*: the
expectation over new gearboxes **and** over refits (another partition, other training seeds), so the
variance of the mean has two components (a nested random-effects model, ``θ̂_r = θ + U + e_r``):

* ``V_u`` — unit sampling: the variance, over the unit bootstrap (units resampled, every repetition
  weighted equally), of the mean over repetitions; estimated from the units (``df_u = units − 1``);
* ``V_r = s²_r / R`` — refit: ``s²_r`` the sample variance over the repetitions of the per-repetition
  point values (the units held fixed); estimated from *R* values (``R − 1`` degrees of freedom).

The standard error is ``√(V_u + V_r)`` with the Welch–Satterthwaite degrees of freedom
``(V_u + V_r)² / (V_u²/df_u + V_r²/(R − 1))`` (Satterthwaite 1946): with three repetitions and a refit
component that dominates, a 95 % interval uses Student's t with about 2 degrees of freedom (± 4.3 SE),
because three refits say little about the refit variance.  With one repetition ``V_r`` is absent (the
intervals then hold the fitted models fixed).  Multinomial resampling of 3 repetitions inside the
bootstrap (the former scheme) underestimates ``V_r`` by (R − 1)/R and treats it as known; in the
calibration study (``experiments/calibration_study.py``) it let the family-wise rate of a false
"beats" among 22 chance detectors reach 0.56 at 96 units.
"""

from __future__ import annotations

import math

import numpy as np

from .metrics import EACH


def per_repetition(statistic, C: np.ndarray, n_reps: int) -> np.ndarray:
    """Values (resamples, repetitions) of a statistic ``statistic(C, W)`` on every repetition alone."""
    v = np.asarray(statistic(C, EACH) if n_reps > 1 else statistic(C), dtype=float)
    if v.ndim == 1:  # one repetition, or a statistic that pools the repetitions (earliest level)
        v = np.repeat(v[:, None], n_reps, axis=1)
    if v.shape[1] != n_reps:
        raise ValueError(f"statistic gave {v.shape[1]} repetitions, expected {n_reps}")
    return v


def components(rep_points, unit_reps, df_units: int):
    """``(point, V_u, V_r, df)`` per column (module docstring).

    Parameters
    ----------
    rep_points : array-like, shape (R, m)
        Per-repetition point values of m statistics (units at weight one).
    unit_reps : array-like, shape (resamples, m)
        Unit-bootstrap replicates of the mean over repetitions (rows with a NaN dropped).
    df_units : int
        Degrees of freedom of the unit component (units − 1).
    """
    P = np.atleast_2d(np.asarray(rep_points, dtype=float))
    U = np.asarray(unit_reps, dtype=float)
    if U.ndim == 1:
        U = U[:, None]
    if U.shape[1] != P.shape[1]:
        raise ValueError(f"unit replicates of {U.shape[1]} columns, per-repetition points of {P.shape[1]}")
    if df_units < 1:
        raise ValueError(f"df_units = {df_units!r} is outside the allowed range [1, inf)")
    R = P.shape[0]
    point = P.mean(axis=0)
    with np.errstate(invalid="ignore"):
        U = U[~np.isnan(U).any(axis=1)] if U.shape[0] else U
        vu = np.var(U, axis=0, ddof=1) if U.shape[0] > 1 else np.zeros(P.shape[1])
        vr = np.var(P, axis=0, ddof=1) / R if R > 1 else np.zeros(P.shape[1])
        vr = np.where(np.isfinite(vr), vr, 0.0)
        df = satterthwaite_df(vu, vr, df_units, R)
    return point, vu, vr, df


def satterthwaite_df(vu, vr, df_units, n_reps: int):
    """Welch–Satterthwaite df of ``V_u + V_r``: ``(V_u + V_r)² / (V_u²/df_u + V_r²/(R − 1))`` (``df_u`` where 0/0).

    Elementwise; ``df_units`` may be ``inf`` (the unit part taken as known), ``V_r`` is ignored for R = 1.
    """
    vu, vr = np.asarray(vu, dtype=float), np.asarray(vr, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        den = vu * vu / df_units + (vr * vr / (n_reps - 1) if n_reps > 1 else 0.0)
        return np.where(den > 0, (vu + vr) ** 2 / np.where(den > 0, den, 1.0), float(df_units))


def t_interval(rep_points, unit_reps, df_units: int, alpha: float = 0.05) -> tuple[float, float]:
    """``point ± t_df(1 − α/2)·√(V_u + V_r)`` of one statistic (Satterthwaite df; module docstring)."""
    point, vu, vr, _ = components(np.reshape(rep_points, (-1, 1)), np.reshape(unit_reps, (-1, 1)), df_units)
    return _t_from(float(point[0]), float(vu[0]), float(vr[0]), df_units, np.size(rep_points), alpha)


def logit_interval(point: float, vu: float, vr: float, df_units: int, n_reps: int, alpha: float,
                   n_rows: int) -> tuple[float, float]:
    """Interval of a rate on the logit scale (delta method), back-transformed.

    A rate near 0 (a false-alarm rate at a 1 % target) is skewed and its linearised variance shrinks with
    it, so ``point ± t·se`` misses low; on the logit scale the interval is ``logit p̂ ± t·se/(p̂(1 − p̂))``,
    with ``p̂`` kept ½ row inside (0, 1) (``n_rows`` rows).
    """
    from scipy.special import expit

    if not math.isfinite(point):
        return (math.nan, math.nan)
    eps = 0.5 / max(n_rows, 1)
    q = min(max(point, eps), 1 - eps)
    scale = q * (1 - q)
    lo, hi = _t_from(math.log(q / (1 - q)), vu / scale**2, vr / scale**2, df_units, n_reps, alpha)
    return (float(expit(lo)), float(expit(hi)))


def _t_from(point: float, vu: float, vr: float, df_units: int, n_reps: int, alpha: float) -> tuple[float, float]:
    from scipy.stats import t

    se = math.sqrt(vu + vr)
    if not math.isfinite(point) or not math.isfinite(se):
        return (math.nan, math.nan)
    df = float(satterthwaite_df(vu, vr, df_units, n_reps))
    h = float(t.isf(alpha / 2, df)) * se
    return (point - h, point + h)


def score_interval(statistic, counts: np.ndarray, n_reps: int, alpha: float = 0.05, method: str = "linear"):
    """``(point, low, high, rep_points (R,), unit_reps (resamples,))`` of one score of a task.

    ``counts``: the unit bootstrap's count matrix (:attr:`gearbench.bench.metrics.UnitBootstrap.counts`).
    A between-gearbox AUROC or a paired difference of two (a statistic with ``pair_statistic``): the
    studentized unit bootstrap on its unbiased U-statistic variance, with the refit component in the
    pivot (:mod:`gearbench.bench.ustat`).  Otherwise, one repetition: the percentile interval of the
    unit bootstrap (``method`` a :func:`numpy.quantile` method).  Several: :func:`t_interval` (unit +
    refit components, Satterthwaite df), the degrees of freedom of the unit part ``units − 1``.
    """
    from .metrics import interval

    n = counts.shape[1]
    ones = np.ones((1, n))
    if hasattr(statistic, "unit_variance"):  # a deployed rate: slot bootstrap variance, logit scale
        rep_points = statistic.rep_points()
        vu, vp, _ = statistic.unit_variance(counts.shape[0])  # units and partitions; partitions' part of a rep
        # the refit noise: the spread of the repetitions beyond what the partitions give at fixed scores
        # (none where every repetition has the same scores: nothing was refitted)
        refitted = n_reps > 1 and not statistic.scores_fixed
        vr = max(float(np.var(rep_points, ddof=1)) - vp, 0.0) / n_reps if refitted else 0.0
        point = float(rep_points.mean())
        lo, hi = logit_interval(point, vu, vr, max(n - 1, 1), n_reps, alpha, statistic.n_rows)
        # unit_reps: normal draws of the same variance, for simultaneous bands over such rates
        unit_reps = point + math.sqrt(vu) * np.random.default_rng([n, n_reps, 3]).standard_normal(counts.shape[0])
        return point, lo, hi, rep_points, unit_reps
    rep_points = per_repetition(statistic, ones, n_reps)[0]
    unit_reps = per_repetition(statistic, counts, n_reps).mean(axis=1)
    point = float(rep_points.mean())
    pairs = getattr(statistic, "pair_statistic", None)
    if callable(pairs):  # a between-gearbox AUROC (or a difference): unbiased U-statistic variance, bootstrap-t
        _, lo, hi, _, _, _ = pairs().interval(counts, alpha)
    elif n_reps == 1:
        lo, hi = interval(unit_reps, alpha, method=method)
    else:
        lo, hi = t_interval(rep_points, unit_reps, max(counts.shape[1] - 1, 1), alpha)
    return point, lo, hi, rep_points, unit_reps
