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
        tot = vu + vr
        den = vu * vu / df_units + (vr * vr / (R - 1) if R > 1 else 0.0)
        df = np.where(den > 0, tot * tot / np.where(den > 0, den, 1.0), float(df_units))
    return point, vu, vr, df


def t_interval(rep_points, unit_reps, df_units: int, alpha: float = 0.05) -> tuple[float, float]:
    """``point ± t_df(1 − α/2)·√(V_u + V_r)`` of one statistic (Satterthwaite df; module docstring)."""
    from scipy.stats import t

    point, vu, vr, df = components(np.reshape(rep_points, (-1, 1)), np.reshape(unit_reps, (-1, 1)), df_units)
    se = math.sqrt(vu[0] + vr[0])
    if not math.isfinite(point[0]) or not math.isfinite(se):
        return (math.nan, math.nan)
    h = float(t.isf(alpha / 2, df[0])) * se
    return (float(point[0] - h), float(point[0] + h))


def score_interval(statistic, counts: np.ndarray, n_reps: int, alpha: float = 0.05, method: str = "linear"):
    """``(point, low, high, rep_points (R,), unit_reps (resamples,))`` of one score of a task.

    ``counts``: the unit bootstrap's count matrix (:attr:`gearbench.bench.metrics.UnitBootstrap.counts`).
    One repetition: the percentile interval of the unit bootstrap (``method`` a :func:`numpy.quantile`
    method).  Several: :func:`t_interval` (unit + refit components, Satterthwaite df), the degrees of
    freedom of the unit part ``units − 1``.
    """
    from .metrics import interval

    ones = np.ones((1, counts.shape[1]))
    rep_points = per_repetition(statistic, ones, n_reps)[0]
    unit_reps = per_repetition(statistic, counts, n_reps).mean(axis=1)
    point = float(rep_points.mean())
    if n_reps == 1:
        lo, hi = interval(unit_reps, alpha, method=method)
    else:
        lo, hi = t_interval(rep_points, unit_reps, max(counts.shape[1] - 1, 1), alpha)
    return point, lo, hi, rep_points, unit_reps
