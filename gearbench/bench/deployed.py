"""Realised rates at the deployed alarm threshold, the calibration units' uncertainty included.

:class:`DeployedRate` is a statistic of unit weights like those of :mod:`gearbench.bench.metrics` (the
threshold of every fold re-set from the healthy calibration recordings of the drawn units).  Its interval
uses :meth:`DeployedRate.unit_variance`, the **fold-block bootstrap**: the realised rate is a sum of one
term per fold of units (their test role in their own fold and their calibration role for the fold they
validate), the terms are uncorrelated, and each term's variance is the bootstrap variance of the same
term with the fold's units drawn from *all* the task's units.  The linearised variance
(:meth:`DeployedRate.influence`) is the fallback where the calibration sets do not form that ring.
"""

from __future__ import annotations

import math

import numpy as np

from .metrics import _combine, _finite, _per_unit, _ratio, _reps, threshold_at_fpr


def weighted_threshold(sorted_scores, weights, fpr: float) -> np.ndarray:
    """:func:`threshold_at_fpr` of scores repeated by integer ``weights`` (resamples × scores), per resample.

    ``sorted_scores`` ascending; the threshold is the value at position ``n − 1 − ⌊fpr·n⌋`` of the
    expanded sorted sample, ``n = Σ weights``; NaN where a resample holds no calibration recording.
    """
    cum = np.cumsum(weights, axis=1)
    n = cum[:, -1]
    pos = n - 1 - np.floor(fpr * n + 1e-9)
    idx = (cum <= pos[:, None]).sum(axis=1)  # first index whose cumulative count exceeds pos
    out = np.asarray(sorted_scores, dtype=float)[np.minimum(idx, len(sorted_scores) - 1)]
    return np.where(n > 0, out, np.nan)


class DeployedRate:
    """Realised rate at the deployed threshold, the threshold re-set in every resample.

    ``statistic(C, W=None) -> (resamples,)``: in each (repetition, fold) the threshold of target rate
    ``fpr`` is :func:`weighted_threshold` of that fold's healthy calibration scores with the drawn
    multiplicities of their units, and the rate is the fraction of the rows ``among`` whose score lies
    strictly above it, under the same unit weights; mean over repetitions.

    Parameters
    ----------
    score, among, fold, col : array-like
        Test rows: score, whether the row counts (healthy rows for the FPR, cracked for the TPR), fold,
        unit column.
    n_units : int
        Number of unit columns.
    calibration : dict
        ``{(repetition, fold): (unit columns, scores)}`` of the healthy calibration recordings.
    fpr : float
        Target false-alarm rate of the threshold.
    repetition : array-like, optional
        Repetition of every test row.
    healthy : bool
        The rows ``among`` are healthy (an FPR): the threshold moves their rate one for one with the
        calibration rate (ROC slope 1 in :meth:`influence`); otherwise the slope is estimated.

    Intervals use :meth:`unit_variance` (the fold-block bootstrap), not the resamples of ``__call__``: a
    threshold re-set on a resample of one fold's few calibration units is biased low (a resample holds
    fewer distinct units, so an upper quantile of unit-dominated scores drops) and a resample's
    calibration size, hence the quantile's rank, varies, so percentile intervals of these resamples
    covered 0.81–1.00 instead of 0.95 (calibration study, before).
    """

    def __init__(self, score, among, fold, col, n_units: int, calibration: dict, fpr: float, repetition=None,
                 healthy: bool = False):
        self.healthy = bool(healthy)
        if not 0 < fpr < 1:
            raise ValueError(f"fpr = {fpr!r} is outside the allowed range (0, 1)")
        s = _finite("score", score)
        among = np.asarray(among, dtype=bool)
        fold, col = np.asarray(fold), np.asarray(col)
        reps, ri = _reps(repetition, s.size)
        self.fpr, self.n_units = fpr, n_units
        self.parts = []  # per repetition: list of (cal cols sorted, cal scores sorted, test cols, test scores)
        for r, rep in enumerate(reps):
            parts = []
            for f in np.unique(fold[ri == r]):
                key = (int(rep), int(f))
                if key not in calibration:
                    raise ValueError(f"no calibration scores for repetition {rep}, fold {f}")
                ccol, cs = (np.asarray(a) for a in calibration[key])
                o = np.argsort(cs, kind="stable")
                m = (ri == r) & (fold == f) & among
                parts.append((ccol[o], _finite("calibration scores", cs)[o], col[m], s[m]))
            self.parts.append(parts)

    @property
    def n_rows(self) -> int:
        """Rows counted (``among``) per repetition, the smallest."""
        return min(sum(p[2].size for p in parts) for parts in self.parts)

    def __call__(self, C: np.ndarray, W=None) -> np.ndarray:
        """Rate of each resample (rows of ``C``), repetitions weighted by ``W``."""
        C = np.asarray(C, dtype=float)
        per = np.empty((C.shape[0], len(self.parts)))
        for r, parts in enumerate(self.parts):
            num = np.zeros(C.shape[0])
            den = np.zeros(C.shape[0])
            for ccol, cs, tcol, ts in parts:
                thr = weighted_threshold(cs, C[:, ccol], self.fpr)
                w = C[:, tcol]
                num += (w * (ts[None, :] > np.nan_to_num(thr, nan=np.inf)[:, None])).sum(axis=1)
                num[np.isnan(thr) & (w.sum(axis=1) > 0)] = np.nan  # no calibration unit drawn for this fold
                den += w.sum(axis=1)
            per[:, r] = _ratio(num, den)
        return _combine(per, W)

    def influence(self) -> tuple[np.ndarray, np.ndarray]:
        """``(points (R,), ψ (n_units, R))``: each repetition's rate and every unit's influence on it.

        ``F̂ = Σ_f E_f / Σ_f N_f`` (E_f rows of fold f above its threshold t_f, N_f rows); linearised
        (Bahadur representation of the quantile t_f), ``F̂ − θ ≈ Σ_u ψ_u`` with, for a unit u

        * as a test unit of fold f: ``(e_u − n_u F̂) / N`` (e_u of its n_u rows above t_f, N = Σ_f N_f);
        * as a calibration unit of fold g: ``−(N_g/N)·λ_g·(c_u − m_u p̂_g) / M_g``, where c_u of its m_u
          healthy calibration recordings lie at or above t_g, ``p̂_g = Σ c / M_g`` (so p̂_g = (k + 1)/M_g
          for the threshold at the (k + 1)-th largest: the variance of an order statistic, Beta(M − k, k + 1),
          ≈ (k + 1)/M², also for k = 0, the maximum), λ_g the ROC slope dTPR/dFPR at t_g (1 for healthy
          rows, else :meth:`_slope`), scaled by :meth:`_deff_ratio`.

        ``Σ_u ψ_u² · n/(n − 1)`` is the (cluster-robust) variance of the rate over new test *and*
        calibration units (Woodruff 1952 / Francisco & Fuller 1991 for quantiles of clustered samples).
        It is the fallback of :meth:`unit_variance`.  Its limits: a unit's two roles are evaluated at two
        different thresholds, so where they nearly cancel (false-alarm rates) the variance is too large;
        where the unit effect dominates, a 1 % threshold of a few calibration units sits in the largest
        unit offsets, an extreme-value variance the observed units under-represent; and the ROC slope is
        noisy (coverage 0.911–0.995 in ``experiments/calibration_study.py`` before :meth:`unit_variance`).
        """
        n = self.n_units
        points = np.empty(len(self.parts))
        psi = np.zeros((n, len(self.parts)))
        for r, parts in enumerate(self.parts):
            thr = [threshold_at_fpr(cs, self.fpr) for _, cs, _, _ in parts]
            N = sum(tcol.size for _, _, tcol, _ in parts)
            above = [ts > t for (_, _, _, ts), t in zip(parts, thr, strict=True)]
            F = sum(int(a.sum()) for a in above) / N if N else math.nan
            points[r] = F
            if not N:
                continue
            for (ccol, cs, tcol, ts), t, a in zip(parts, thr, above, strict=True):
                psi[:, r] += (_per_unit(tcol, n, a) - _per_unit(tcol, n, np.ones(tcol.size)) * F) / N
                M = cs.size
                at = cs >= t
                p_g = at.sum() / M
                lam = 1.0 if self.healthy else self._slope(cs, ts, t)
                lam *= self._deff_ratio(ccol, cs, p_g, n)
                psi[:, r] -= (tcol.size / N) * lam * (_per_unit(ccol, n, at) - _per_unit(ccol, n, np.ones(M)) * p_g) / M
        return points, psi

    def rep_points(self) -> np.ndarray:
        """Rate of every repetition at the realised thresholds (all units at weight one)."""
        out = np.empty(len(self.parts))
        for r, parts in enumerate(self.parts):
            N = sum(tcol.size for _, _, tcol, _ in parts)
            hits = sum(int(np.sum(ts > threshold_at_fpr(cs, self.fpr))) for _, cs, _, ts in parts)
            out[r] = hits / N if N else math.nan
        return out

    def unit_variance(self, n_boot: int = 1000, seed: int = 0) -> tuple[float, str]:
        """``(V_u, method)``: the unit component of the variance of the rate (mean over repetitions).

        **Fold-block bootstrap** (``method = "fold-block bootstrap"``).  In one repetition the rate is
        ``F̂ − θ = Σ_b Z_b`` over blocks *b* of units that are the calibration set of one fold *h* (the
        fold they validate) and the test set of another, *g*:

            Z_b = w_g·[H_b(t_g) − F(t_g)] + w_h·[F(Q_b) − E F(Q)],   w = (rows of the fold) / (rows of all folds),

        ``H_b(t)`` the fraction of the block's test rows above ``t``, ``t_g`` fold g's threshold (set on
        another block), ``F`` the population rate of test rows and ``Q_b`` the threshold the block's healthy
        calibration recordings set.  The blocks are disjoint sets of independent units and
        ``E[H_b(t_g) − F(t_g) | t_g] = 0``, so the ``Z_b`` are uncorrelated and ``Var F̂ = Σ_b Var Z_b``.
        Each ``Var Z_b`` is a functional of the block's ``m_b`` units; its plug-in (bootstrap) estimate
        draws ``m_b`` units with replacement from **all** units of the repetition (the empirical
        population), holds ``t_g`` at its realised value, re-sets ``Q_b`` from the drawn units' calibration
        recordings and reads ``F`` off the repetition's pooled test rows.  No linearisation: both roles
        of a unit are evaluated together, at the thresholds they really move, which matters where they
        nearly cancel (a unit with high healthy scores raises the false-alarm rate of its own fold and the
        threshold of the fold it validates).  Unlike the resamples of :meth:`__call__` (a fold's own few
        units with multiplicities) a block is drawn from all units, so an upper quantile is not biased
        low by repeated units.  One draw of n units per resample fills every block of every repetition
        (the block's units' slots), so the same resamples give the covariance between repetitions.

        One repetition: ``V_u = Var* Σ_b Z*_b``.  Several: ``V_u`` is the mean covariance between the
        rates of two repetitions (the unit part of the nested model of :mod:`gearbench.bench.refit`,
        floored at 0); the spread of the per-repetition rates (``V_r``) carries the partition and refit
        noise, which a per-repetition variance would count a second time.

        Fallback (``method = "linearised"``), where the calibration sets do not form that ring (a fold's
        test units spread over several calibration sets, calibration sets that overlap, a fold calibrated
        on its own test units): ``Σ_u ψ̄_u² · n/(n − 1)`` of :meth:`influence`, ψ̄ the mean over repetitions.
        """
        n = self.n_units
        if n_boot < 2:
            raise ValueError(f"n_boot = {n_boot!r} is outside the allowed range [2, inf)")
        blocks = self._blocks()
        if blocks is None:
            _, psi = self.influence()
            return float(np.sum(psi.mean(axis=1) ** 2) * n / max(n - 1, 1)), "linearised"
        draw = np.random.default_rng([seed, n, 29]).random((n_boot, n))  # slot i of every resample
        rows = np.arange(n_boot)[:, None]
        Z = np.zeros((n_boot, len(self.parts)))
        for r, (parts, rep_blocks) in enumerate(zip(self.parts, blocks, strict=True)):
            tcol = np.concatenate([p[2] for p in parts])
            ts = np.concatenate([p[3] for p in parts])
            ccol = np.concatenate([p[0] for p in parts])
            cs = np.concatenate([p[1] for p in parts])
            o = np.argsort(cs, kind="stable")
            ccol, cs = ccol[o], cs[o]
            pool = np.sort(ts)
            N = ts.size

            def rate(t, pool=pool, N=N):  # pooled test rows strictly above t
                return 1.0 - np.searchsorted(pool, t, side="right") / N
            present = np.union1d(ccol, tcol)
            for units, g, h in rep_blocks:
                drawn = present[np.minimum((draw[:, units] * present.size).astype(int), present.size - 1)]
                cnt = np.zeros((n_boot, n))
                np.add.at(cnt, (np.broadcast_to(rows, drawn.shape), drawn), 1.0)
                if h is not None:
                    Z[:, r] += parts[h][2].size / N * rate(weighted_threshold(cs, cnt[:, ccol], self.fpr))
                if g is not None:
                    t_g = threshold_at_fpr(parts[g][1], self.fpr)
                    w = cnt[:, tcol]
                    den = w.sum(axis=1)
                    frac = (w @ (ts > t_g).astype(float)) / np.where(den > 0, den, 1.0)
                    Z[:, r] += parts[g][2].size / N * np.where(den > 0, frac - rate(t_g), 0.0)
        C = np.atleast_2d(np.cov(Z, rowvar=False))
        if C.shape[0] == 1:
            return float(C[0, 0]), "fold-block bootstrap"
        return max(float(C[~np.eye(C.shape[0], dtype=bool)].mean()), 0.0), "fold-block bootstrap"

    def _blocks(self):
        """Per repetition ``[(units, g, h)]``, or None where the calibration sets are not a ring.

        A block's units are the test set of part g and the calibration set of part h (either None where the
        block has one role only).
        """
        out = []
        for parts in self.parts:
            owner = np.full(self.n_units, -1)
            blocks = {}
            for h, (ccol, _, _, _) in enumerate(parts):
                B = np.unique(ccol)
                if B.size == 0 or np.any(owner[B] >= 0):
                    return None
                owner[B] = h
                blocks[h] = [B, None, h]
            for g, (_, _, tcol, _) in enumerate(parts):
                T = np.unique(tcol)
                if T.size == 0:
                    continue
                o = np.unique(owner[T])
                if o.size != 1 or o[0] == g or (o[0] >= 0 and blocks[int(o[0])][1] is not None):
                    return None
                if o[0] < 0:  # test units that calibrate no fold: a block of their own, test role only
                    blocks[("test", g)] = [T, g, None]
                else:
                    blocks[int(o[0])][1] = g
            out.append([tuple(b) for b in blocks.values()])
        return out

    @staticmethod
    def _deff_ratio(ccol, cs, p, n) -> float:
        """√(mean design effect over FPR ∈ [p, 4p] / design effect at p) of the calibration exceedances.

        At the realised quantile the exceedances are capped at k + 1 recordings, often of one unit, which
        hides how clustered the upper tail is; the design effect (cluster-robust over binomial variance of
        the exceedance fraction) at slightly lower thresholds shows it (never below one: no shrinking).
        """
        M = cs.size
        ones = _per_unit(ccol, n, np.ones(M))

        def deff(j):
            q = j / M
            c = _per_unit(ccol, n, cs >= cs[M - j])
            return float(np.sum((c - ones * q) ** 2) / (j * (1 - q))) if 0 < q < 1 else 1.0
        j0 = max(1, round(p * M))
        js = np.unique(np.clip(np.round(np.geomspace(j0, 4 * j0, 6)).astype(int), 1, M - 1))
        d0 = deff(j0)
        dw = np.mean([deff(j) for j in js])
        return math.sqrt(dw / d0) if d0 > 0 and dw > d0 else 1.0

    def _slope(self, cs, ts, t) -> float:
        """ROC slope dTPR/dFPR at ``t`` from a binormal line fitted over a range of thresholds.

        ``Φ⁻¹(TPR) = A + B·Φ⁻¹(FPR)`` (the binormal ROC, Metz 1978) by least squares over the thresholds at
        the sorted calibration scores ``cs`` whose FPR lies in [p/4, max(4p, 0.25)] (p the FPR at ``t``; at
        least 5 of them), TPR from the rows ``ts``; then ``λ = B·φ(A + B·z)/φ(z)``, z = Φ⁻¹(p).  A fit over
        a wide range of thresholds, not a local density ratio: near an upper quantile the calibration
        scores come from the few units with the largest offsets, so a local density of them is lumpy and
        understates the slope where the unit effect dominates.
        """
        from scipy.stats import norm

        M = cs.size
        p = max(np.sum(cs >= t), 1) / M
        j = np.arange(1, M)  # thresholds cs[M - 1 - j]: j calibration scores above
        fpr = j / M
        sel = (fpr >= p / 4) & (fpr <= max(4 * p, 0.25))
        if sel.sum() < 5:
            sel = np.zeros(j.size, dtype=bool)
            sel[: min(5, j.size)] = True
        thr = cs[M - 1 - j[sel]]
        n = max(ts.size, 1)
        tpr = np.clip((ts[None, :] > thr[:, None]).mean(axis=1), 0.5 / n, 1 - 0.5 / n)
        x, yv = norm.ppf(fpr[sel]), norm.ppf(tpr)
        if np.ptp(x) == 0:
            return 1.0
        B, A = np.polyfit(x, yv, 1)
        z = norm.ppf(p)
        return float(max(B, 0.0) * norm.pdf(A + B * z) / norm.pdf(z))
