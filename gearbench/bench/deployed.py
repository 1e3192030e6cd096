"""Realised rates at the deployed alarm threshold, the calibration units' uncertainty included.

:class:`DeployedRate` is a statistic of unit weights like those of :mod:`gearbench.bench.metrics` (the
threshold of every fold re-set from the healthy calibration recordings of the drawn units).  Its interval
uses :meth:`DeployedRate.unit_variance`, the **slot bootstrap**: every unit's place in the protocol (its
test fold, the folds it calibrates) is filled by a unit drawn from *all* the task's units, each fold's
threshold is re-set from its drawn calibration units and its test part read at the realised threshold,
so a unit's test and calibration roles are evaluated together.  :meth:`DeployedRate.influence` keeps the
earlier linearised variance, for comparison.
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

    Intervals use :meth:`unit_variance` (the slot bootstrap), not the resamples of ``__call__``: a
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
        sig = [self._signature(parts) for parts in self.parts]
        #: the same scores in every repetition (a detector that is not fitted, e.g. a fixed indicator): no
        #: refit noise, the spread of the repetitions is the partitions' alone
        self.scores_fixed = all(all(np.array_equal(a, b) for a, b in zip(sig[0], g, strict=True)) for g in sig[1:])

    @classmethod
    def _signature(cls, parts) -> tuple:
        """Every unit's test scores and calibration scores of one repetition, in a canonical order."""
        tc = np.concatenate([p[2] for p in parts])
        ts = np.concatenate([p[3] for p in parts])
        cc, cv = cls._unit_calibration(parts)
        o, oc = np.lexsort((ts, tc)), np.lexsort((cv, cc))
        return tc[o], ts[o], cc[oc], cv[oc]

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
        Superseded by :meth:`unit_variance` for intervals.  Its limits: a unit's two roles are evaluated at two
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

    def unit_variance(self, n_boot: int, seed: int = 0) -> tuple[float, float, str]:
        """``(V_u, V_p, method)``: the rate's variance over new units; the partitions' part of a repetition's.

        ``V_u`` is the variance of the rate (mean over repetitions) over new units, ``V_p`` the part of one
        repetition's variance that the partitions alone cause (0 for one repetition).

        **Slot bootstrap** (``method = "slot bootstrap"``).  In one repetition the rate is

            F̂ − θ = Σ_f w_f·[H_f(t_f) − F(t_f)] + Σ_f w_f·[F(t_f) − E F(t_f)],   w_f = N_f / N,

        ``H_f(t)`` the fraction of fold f's test rows above ``t``, ``t_f`` its threshold (set on its
        calibration units), ``F`` the population rate of test rows; the first sum is the test units'
        noise at given thresholds, the second the calibration units' (through the thresholds).  A unit
        enters both: as a test unit of its fold and as a calibration unit of the folds it calibrates
        (the next fold's validation units, or every other fold for ``train+val`` calibration).  The
        plug-in (bootstrap) estimate of the variance keeps that structure: every unit's *slot* is
        filled, per resample, by a unit drawn with replacement from **all** units of the repetition
        (the empirical population); a fold's threshold ``Q*_f`` is re-set from the drawn units of its
        calibration slots, ``F̂(Q*_f)`` with ``F̂`` the repetition's pooled test rows, and its test part
        is the drawn units of its test slots, ``H*_f(τ) − F̂(τ)``.  No linearisation: a unit's two roles
        are evaluated together, at the thresholds they really move, which matters where they nearly
        cancel (a unit with high healthy scores raises the false-alarm rate of its own fold and the
        threshold of the folds it calibrates).  Unlike the resamples of :meth:`__call__` (a fold's own few
        calibration units with multiplicities), a slot draws from all units, so an upper quantile of a few
        calibration units is not biased low by repeated units.

        * Validation calibration (every unit calibrates one other fold): the rate is a sum of
          uncorrelated terms of disjoint blocks (a fold's units in their test role and in their
          calibration role; ``E[H_f(t_f) − F(t_f) | t_f] = 0`` with ``t_f`` set on another block), so the
          test part is read at the realised ``τ = t_f`` and this is the plug-in bootstrap of
          ``Var F̂ = Σ_b Var Z_b`` block by block.
        * Overlapping calibration sets (``train+val``: every other fold calibrates): no independent
          blocks, the thresholds of all folds move together, and the test part is read at the re-set
          ``τ = Q*_f``: the procedure re-run on the slot resample.  A drawn unit's calibration scores are
          those of the first fold it calibrates (``train+val`` serves only detectors whose scores do not
          depend on the fit, so its scores are the same in every fold).

        One repetition: ``V_u = Var* F̂*``, ``V_p = 0``.  Several (R): the same draws fill every repetition's
        slots, each repetition's on its own partition, and ``V_u = Var*(mean_r F̂*_r)``: the units' variance
        *and* the partitions' (a unit's role changes with the partition; ``= c + (v − c)/R`` with ``v`` the mean
        variance and ``c`` the mean covariance of two repetitions' rates); ``V_p = v − c`` (floored at 0) is the
        variance of a repetition about the mean over repetitions that the partitions cause, at fixed scores.
        The spread ``s²_r`` of the R per-repetition rates holds ``V_p`` plus the refit noise (other models
        fitted), which the bootstrap, at fixed scores, cannot see; :func:`gearbench.bench.refit.score_interval`
        adds only the excess, ``max(s²_r − V_p, 0)/R`` (R − 1 degrees of freedom), and nothing where the scores
        are the same in every repetition (:attr:`scores_fixed`: no refit, so no refit noise; the positive part
        of a 2-df difference would only widen the interval, to 0.98 for the FPR at 5 % in the study).  The
        earlier split, ``c`` plus ``s²_r/R``, estimated the partition part from the R = 3 rates alone (2
        degrees of freedom) and ``c`` was biased low (by 20–25 % at a 1 % FPR, 96 units): the interval of the
        FPR at 1 % covered 0.90 (``experiments/calibration_study.py``, 96 units, ``refit`` regime).
        """
        n = self.n_units
        if n_boot < 2:
            raise ValueError(f"n_boot = {n_boot!r} is outside the allowed range [2, inf)")
        draw = np.random.default_rng([seed, n, 29]).random((n_boot, n))  # slot i of every resample
        rows = np.broadcast_to(np.arange(n_boot)[:, None], draw.shape)
        Z = np.zeros((n_boot, len(self.parts)))
        for r, parts in enumerate(self.parts):
            tcol = np.concatenate([p[2] for p in parts])
            ts = np.concatenate([p[3] for p in parts])
            ccol, cs = self._unit_calibration(parts)
            pool = np.sort(ts)
            N = ts.size

            def rate(t, pool=pool, N=N):  # pooled test rows strictly above t
                return 1.0 - np.searchsorted(pool, t, side="right") / N
            present = np.union1d(ccol, tcol)
            disjoint = self._disjoint_calibration(parts)
            drawn = present[np.minimum((draw * present.size).astype(int), present.size - 1)]
            for cal_col, cal_s, part_tcol, _ in parts:
                if not part_tcol.size:
                    continue
                w_f = part_tcol.size / N
                cnt = np.zeros((n_boot, n))
                slots = np.unique(cal_col)
                np.add.at(cnt, (rows[:, : slots.size], drawn[:, slots]), 1.0)
                q_star = weighted_threshold(cs, cnt[:, ccol], self.fpr)
                Z[:, r] += w_f * rate(q_star)
                # the test part: at the realised threshold (independent blocks), else at the re-set one (the re-run)
                tau = np.full(n_boot, threshold_at_fpr(cal_s, self.fpr)) if disjoint else q_star
                cnt[:] = 0.0
                slots = np.unique(part_tcol)
                np.add.at(cnt, (rows[:, : slots.size], drawn[:, slots]), 1.0)
                w = cnt[:, tcol]
                den = w.sum(axis=1)
                frac = (w * (ts[None, :] > tau[:, None])).sum(axis=1) / np.where(den > 0, den, 1.0)
                Z[:, r] += w_f * np.where(den > 0, frac - rate(tau), 0.0)
        C = np.atleast_2d(np.cov(Z, rowvar=False))
        R = C.shape[0]
        if R == 1:
            return float(C[0, 0]), 0.0, "slot bootstrap"
        cov = float(C[~np.eye(R, dtype=bool)].mean())
        return float(C.mean()), max(float(np.diag(C).mean()) - cov, 0.0), "slot bootstrap"

    @staticmethod
    def _disjoint_calibration(parts) -> bool:
        """Whether every unit calibrates at most one fold, never its own (validation = another fold)."""
        seen = set()
        for ccol, _, tcol, _ in parts:
            c = set(np.unique(ccol).tolist())
            if c & seen or c & set(np.unique(tcol).tolist()):
                return False
            seen |= c
        return True

    @staticmethod
    def _unit_calibration(parts) -> tuple[np.ndarray, np.ndarray]:
        """(unit columns, scores) sorted by score: every unit's healthy calibration recordings, once.

        A unit's recordings are those of the first part whose calibration set holds it.
        """
        seen, cols, scores = set(), [], []
        for ccol, cs, _, _ in parts:
            keep = np.array([c not in seen for c in ccol.tolist()], dtype=bool)
            seen.update(np.unique(ccol).tolist())
            cols.append(ccol[keep])
            scores.append(cs[keep])
        c, v = np.concatenate(cols), np.concatenate(scores)
        o = np.argsort(v, kind="stable")
        return c[o], v[o]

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
