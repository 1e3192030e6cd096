"""Unbiased unit variance of the between-gearbox AUROC and its studentized unit bootstrap.

The between-gearbox AUROC of one repetition is a ratio of pair sums over *units*,
``θ̂ = Σ_{i<j} N_ij / Σ_{i<j} D_ij`` with ``N_ij = M_ij + M_ji`` (correctly ordered cracked/healthy
recording pairs between gearboxes i and j, ties ½) and ``D_ij = n⁺_i n⁻_j + n⁺_j n⁻_i``, the pairs formed
inside a fold (:class:`gearbench.bench.metrics.BetweenUnitAUROC`).  It is a generalised U-statistic of
degree 2 in the units, and its linearisation is a sum over pairs of units,

    θ̂ − θ ≈ Σ_{i<j} L_ij,    L_ij = (N_ij − θ D_ij) / Σ D,

(the mean over R repetitions: ``L̄ = Σ_r L^(r) / R``).  Pairs sharing no unit are independent, so with
``r_i = Σ_j L_ij`` (unit i's total) the **unbiased** estimator of its variance is

    V = Σ_i r_i² − Σ_{i<j} L_ij²

(Σ_i r_i² counts every pair of pairs sharing one unit once and a pair with itself twice; Hoeffding 1948).
``θ`` is replaced by ``θ̂``, which makes ``Σ L = 0`` and biases ``V`` low by the factor
``κ = 1 − Σ_i d_i² + Σ_{i<j} w_ij²`` (``w_ij = D_ij / Σ D``, ``d_i = Σ_j w_ij``: ≈ 1 − 4/n), so
``V / κ`` is used.

Why not the variance of the unit bootstrap: a resample of few units per fold holds copies of one unit,
whose pairs are pairs inside a gearbox and are dropped, so the resampled statistic rests on fewer distinct
pairs and its variance carries the degree-2 (pair) term several times over: where the unit effect
dominates, 1.4× the true standard deviation at 24 units, intervals covering 0.99–1.00 instead of 0.95
(``experiments/calibration_study.py``).  ``V / κ`` matches the true standard deviation to 1–3 % at 24 and
96 units in every regime of the study.

The interval is the **studentized (bootstrap-t) unit bootstrap** (Efron & Tibshirani 1993, ch. 12):
in every resample (unit multiplicities c, copies of a unit being distinct units whose pairs are left out,
as in the statistic) ``θ̂*`` and ``V*`` are computed by the same formulas under the weights, and the
quantiles ``q`` of ``T* = (θ̂* − θ̂)/√V*`` give ``[θ̂ − q_{1−α/2}√V, θ̂ − q_{α/2}√V]``.  It follows
the skewness of the AUROC where a few gearboxes dominate (there ``θ̂`` and ``√V`` are correlated,
+0.5 in the study, and the symmetric t interval missed low).  Its critical values are never smaller
than Student's t at the Satterthwaite degrees of freedom (``n − 1`` for the units, ``R − 1`` for the
refits): for a detector whose scores move with the gearbox but not with the crack (AUROC ≈ 0.5) the
symmetrised kernel ``(h_ij + h_ji)/2`` is nearly constant, the U-statistic nearly degenerate, and the
bootstrap-t alone, whose resampled kernel is not degenerate, covered 0.84 at 24 units
(Arcones & Giné 1992 on the bootstrap of degenerate U-statistics).  With repetitions the refit component
``V_r = s²_r / R`` (:mod:`gearbench.bench.refit`) enters the pivot as a normal deviation of variance
``V_r`` and its estimate as ``V_r·χ²_{R−1}/(R − 1)``:
``T* = (θ̂* − θ̂ + e*) / √(V* + V_r χ*²/(R − 1))``, the interval ``θ̂ − q·√(V + V_r)``.
"""

from __future__ import annotations

import math

import numpy as np

#: seed offset of the refit deviations of the studentized bootstrap
_REFIT_SEED = 29


class PairStatistic:
    """The pair matrices of a between-gearbox AUROC (or a paired difference of two) over all units.

    ``N[r], D[r]``: (n_units, n_units) symmetric matrices of repetition r (zero diagonal: no pair inside a
    gearbox); the repetition's value under unit weights c is ``cᵀN c / cᵀD c``; the statistic is the mean
    over repetitions.
    """

    def __init__(self, N: list, D: list):
        if len(N) != len(D) or not N:
            raise ValueError(f"{len(N)} numerator and {len(D)} denominator matrices: one pair per repetition")
        self.N = [np.asarray(a, dtype=float) for a in N]
        self.D = [np.asarray(a, dtype=float) for a in D]
        n = self.N[0].shape[0]
        self.n_units = n
        R = len(self.N)
        # the basis X_k of the pair kernels (N_0 … N_{R−1}, D_0 … D_{R−1}) and every Hadamard product
        # X_k ∘ X_l (k ≤ l) stacked: one matrix product gives all their quadratic forms cᵀ(X_k ∘ X_l)c
        basis = self.N + self.D
        self._kl = [(k, m) for k in range(2 * R) for m in range(k, 2 * R)]
        self._stack = np.stack([basis[k] * basis[m] for k, m in self._kl], axis=2).reshape(n, -1)
        self._basis = np.hstack(basis)  # (n, 2R·n): one product gives every C @ X_k

    @classmethod
    def of(cls, stat) -> PairStatistic:
        """From a :class:`~gearbench.bench.metrics.BetweenUnitAUROC` (its fold blocks of every repetition)."""
        n = stat.n_units
        N, D = [], []
        for blocks in stat.blocks:
            Nr, Dr = np.zeros((n, n)), np.zeros((n, n))
            for u, M, Dm in blocks:
                Nr[np.ix_(u, u)] += M + M.T
                Dr[np.ix_(u, u)] += Dm + Dm.T
            N.append(Nr)
            D.append(Dr)
        return cls(N, D)

    def __sub__(self, other: PairStatistic) -> PairStatistic:
        """The paired difference of two AUROCs on the same rows (same pairs: the same ``D``)."""
        if len(self.D) != len(other.D) or any(not np.array_equal(a, b) for a, b in zip(self.D, other.D, strict=True)):
            raise ValueError("a paired difference needs two AUROCs on the same test rows (the same pairs)")
        return PairStatistic([a - b for a, b in zip(self.N, other.N, strict=True)], self.D)

    def values(self, C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ̂ (B,), θ̂ per repetition (B, R), V/κ (B,))`` under unit weights ``C`` (B, n_units).

        The equations of the module docstring with every sum weighted by the multiplicities: with
        ``a_r = 1/(R·den_r)``, ``L̄ = Σ_r a_r (N_r − θ_r D_r) = Σ_k β_k X_k`` and
        ``Σ_{i<j} c_i c_j L̄_ij² = ½ Σ_{k,l} β_k β_l cᵀ(X_k ∘ X_l)c``.
        """
        C = np.asarray(C, dtype=float)
        B, R, n = C.shape[0], len(self.N), self.n_units
        with np.errstate(invalid="ignore", divide="ignore"):
            XC = (C @ self._basis).reshape(B, 2 * R, n)
            NC, DC = [XC[:, k] for k in range(R)], [XC[:, R + k] for k in range(R)]
            den = np.column_stack([0.5 * (x * C).sum(axis=1) for x in DC])
            th = np.column_stack([0.5 * (x * C).sum(axis=1) for x in NC]) / den
            a = 1.0 / (R * den)
            r = sum(a[:, k:k + 1] * (NC[k] - th[:, k:k + 1] * DC[k]) for k in range(R))
            d = sum(a[:, k:k + 1] * DC[k] for k in range(R))
            q = ((C @ self._stack).reshape(B, n, -1) * C[:, :, None]).sum(axis=1)
            Q = np.empty((B, 2 * R, 2 * R))
            for j, (k, m) in enumerate(self._kl):
                Q[:, k, m] = Q[:, m, k] = q[:, j]
            beta = np.concatenate([a, -a * th], axis=1)  # L̄ = Σ_k β_k X_k
            s2 = 0.5 * np.einsum("bk,bkl,bl->b", beta, Q, beta)
            ww = 0.5 * np.einsum("bk,bkl,bl->b", a, Q[:, R:, R:], a)
            s1 = (C * r * r).sum(axis=1)
            kappa = 1.0 - (C * d * d).sum(axis=1) + ww
            v = (s1 - s2) / kappa
        return th.mean(axis=1), th, v

    def interval(self, counts: np.ndarray, alpha: float = 0.05, seed: int = 0):
        """``(point, low, high, rep_points (R,), V, V_r)``: the studentized unit-bootstrap interval.

        ``counts``: the unit bootstrap's count matrix (resamples × units).  Resamples whose statistic or
        variance is undefined (no pair drawn, V* ≤ 0) are dropped.
        """
        if not 0 < alpha < 1:
            raise ValueError(f"alpha = {alpha!r} is outside the allowed range (0, 1)")
        p, th0, v = self.values(np.ones((1, self.n_units)))
        point, rep_points, V = float(p[0]), th0[0], float(v[0])
        R = rep_points.size
        vr = float(np.var(rep_points, ddof=1) / R) if R > 1 else 0.0
        if not (math.isfinite(point) and math.isfinite(V)) or V + vr <= 0:
            return point, math.nan, math.nan, rep_points, V, vr
        pb, _, vb = self.values(counts)
        dev = pb - point
        est = vb
        if R > 1:
            rng = np.random.default_rng([seed, _REFIT_SEED, R])
            dev = dev + math.sqrt(vr) * rng.standard_normal(dev.size)
            est = vb + vr * rng.chisquare(R - 1, dev.size) / (R - 1)
        ok = np.isfinite(dev) & np.isfinite(est) & (vb > 0)
        if ok.sum() < 10:
            return point, math.nan, math.nan, rep_points, V, vr
        T = dev[ok] / np.sqrt(est[ok])
        q_lo, q_hi = np.quantile(T, [alpha / 2, 1 - alpha / 2])
        # Student's t floor (Satterthwaite df of the unit and refit parts): where the symmetrised kernel is
        # nearly constant (a detector whose scores move with the unit, not with the crack: AUROC ≈ 0.5) the
        # U-statistic is nearly degenerate, the resamples' kernel is not, and the bootstrap-t tails are too
        # light (Arcones & Giné 1992): 0.84 coverage at 24 units in the study without the floor
        from scipy.stats import t as student

        from .refit import satterthwaite_df

        df = float(satterthwaite_df(max(V, 0.0), vr, max(self.n_units - 1, 1), R))
        q_t = float(student.isf(alpha / 2, df))
        q_lo, q_hi = min(q_lo, -q_t), max(q_hi, q_t)
        if V <= 0:  # the unbiased estimate fell below zero (few units): the bootstrap variance instead
            V = float(np.var(pb[np.isfinite(pb)], ddof=1))
        se = math.sqrt(V + vr)
        return point, float(point - q_hi * se), float(point - q_lo * se), rep_points, V, vr
