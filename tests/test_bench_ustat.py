"""Unbiased U-statistic variance of the between-gearbox AUROC (gearbench.bench.ustat), against loops.

Oracles: the pair kernel built from the recordings by plain loops, its variance summed over explicit
pairs of pairs of units, and resamples expanded into copies of units; unbiasedness by Monte Carlo.
"""

import itertools
import math

import numpy as np
import pytest

from gearbench.bench import metrics, refit


def _data(n_units=7, per=6, seed=0, a=1.5, n_folds=2):
    rng = np.random.default_rng(seed)
    unit = np.repeat(np.arange(n_units), per)
    y = np.tile(np.arange(per) % 3 == 2, n_units)
    s = np.round(a * rng.normal(size=n_units)[unit] + y + rng.normal(size=unit.size), 1)  # rounding: ties
    fold = unit % n_folds
    return unit, y, s, fold


def _loop_variance(unit, y, s, fold, copies):
    """V/κ of the expanded sample (``copies``: the unit of every copy) by plain loops.

    Copies are distinct units of one gearbox: their pairs are left out, like a unit's own pairs.
    """
    m = len(copies)
    N = np.zeros((m, m))
    D = np.zeros((m, m))
    for i, j in itertools.combinations(range(m), 2):
        u, v = copies[i], copies[j]
        if u == v or fold[unit == u][0] != fold[unit == v][0]:
            continue
        for a, b in ((u, v), (v, u)):
            for sp in s[(unit == a) & y]:
                for sn in s[(unit == b) & ~y]:
                    N[i, j] += 1.0 if sp > sn else 0.5 if sp == sn else 0.0
                    D[i, j] += 1.0
    pairs = [(i, j) for i, j in itertools.combinations(range(m), 2) if D[i, j] > 0]
    theta = sum(N[p] for p in pairs) / sum(D[p] for p in pairs)
    total = sum(D[p] for p in pairs)
    L = {p: (N[p] - theta * D[p]) / total for p in pairs}
    w = {p: D[p] / total for p in pairs}
    # E(Σ L)² = Σ over ordered pairs of pairs sharing a unit (a pair with itself once): the others are
    # independent with mean zero
    v = sum(L[p] * L[q] for p in pairs for q in pairs if set(p) & set(q))
    d = [sum(w[p] for p in pairs if i in p) for i in range(m)]
    kappa = 1 - sum(x * x for x in d) + sum(x * x for x in w.values())
    return theta, v / kappa


def test_unbiased_variance_matches_the_pair_loops_on_resamples_with_copies():
    unit, y, s, fold = _data()
    n = 7
    stat = metrics.BetweenUnitAUROC(y, s, fold, unit, n)
    ps = stat.pair_statistic()
    draws = [list(range(n)), [0, 0, 1, 2, 3, 3, 5], [1, 1, 1, 2, 4, 6, 6]]
    C = np.zeros((len(draws), n))
    for b, dr in enumerate(draws):
        np.add.at(C[b], dr, 1.0)
    point, _per_rep, v = ps.values(C)
    np.testing.assert_allclose(point, stat(C), rtol=1e-12)
    for b, dr in enumerate(draws):
        theta, v_loop = _loop_variance(unit, y, s, fold, sorted(dr))
        assert point[b] == pytest.approx(theta, rel=1e-12)
        assert v[b] == pytest.approx(v_loop, rel=1e-9)


def test_repetitions_average_the_pair_kernels():
    """Two repetitions (other folds): θ̂ is the mean of theirs and V/κ that of the averaged kernel (loops)."""
    unit, y, s, fold = _data(n_units=6)
    n = 6
    fold2 = (unit // 2) % 2
    rows = np.r_[np.arange(unit.size), np.arange(unit.size)]
    rep = np.repeat([0, 1], unit.size)
    stat = metrics.BetweenUnitAUROC(np.r_[y, y], np.r_[s, s + 0.05 * y], np.r_[fold, fold2], unit[rows], n, rep)
    point, per_rep, v = stat.pair_statistic().values(np.ones((1, n)))
    t0 = metrics.BetweenUnitAUROC(y, s, fold, unit, n)(np.ones((1, n)))[0]
    t1 = metrics.BetweenUnitAUROC(y, s + 0.05 * y, fold2, unit, n)(np.ones((1, n)))[0]
    assert per_rep[0] == pytest.approx([t0, t1])
    assert point[0] == pytest.approx((t0 + t1) / 2)
    # oracle: the averaged kernel by loops
    K = np.zeros((n, n))
    W = np.zeros((n, n))
    for sc, fo, th in ((s, fold, t0), (s + 0.05 * y, fold2, t1)):
        Nr, Dr = np.zeros((n, n)), np.zeros((n, n))
        for u, w in itertools.permutations(range(n), 2):
            if fo[unit == u][0] != fo[unit == w][0]:
                continue
            for sp in sc[(unit == u) & y]:
                for sn in sc[(unit == w) & ~y]:
                    Nr[u, w] += 1.0 if sp > sn else 0.5 if sp == sn else 0.0
                    Dr[u, w] += 1.0
        Nr, Dr = Nr + Nr.T, Dr + Dr.T
        K += (Nr - th * Dr) / (Dr.sum() / 2) / 2
        W += Dr / (Dr.sum() / 2) / 2
    r = K.sum(axis=1)
    iu = np.triu_indices(n, 1)
    kappa = 1 - np.sum(W.sum(axis=1) ** 2) + np.sum(W[iu] ** 2)
    assert v[0] == pytest.approx((np.sum(r**2) - np.sum(K[iu] ** 2)) / kappa, rel=1e-9)


def test_unbiased_variance_is_unbiased_where_the_bootstrap_is_not():
    """Monte Carlo over 1500 simulated benchmarks of 12 gearboxes in 3 folds (4 per fold) with a dominant
    unit effect (a = 3): the mean of V/κ matches the variance of θ̂ over the simulations (achieved ratio
    0.96; asserted within ±15 %: the Monte Carlo SE of a variance from 1500 draws is 3.7 % and V/κ is unbiased
    only to first order in θ̂ − θ), while the unit bootstrap's variance is far larger (achieved 1.71×,
    asserted > 1.3×: copies of a unit drop its pairs; V/κ < 0 in 4.7 % of them, 4 units per fold)."""
    n, sims = 12, 1500
    est, boot_var, points = [], [], []
    boot = metrics.UnitBootstrap(np.arange(n), n_boot=200, seed=1)
    for sim in range(sims):
        unit, y, s, fold = _data(n_units=n, per=8, seed=100 + sim, a=3.0, n_folds=3)
        s = s + np.random.default_rng(sim).normal(0, 1e-6, s.size)  # break the rounding ties
        stat = metrics.BetweenUnitAUROC(y, s, fold, unit, n)
        p, _, v = stat.pair_statistic().values(np.ones((1, n)))
        points.append(p[0])
        est.append(v[0])
        if sim < 300:
            boot_var.append(np.nanvar(stat(boot.counts), ddof=1))
    true_var = np.var(points, ddof=1)
    assert np.mean(est) / true_var == pytest.approx(1.0, abs=0.15)
    assert np.mean(boot_var) / true_var > 1.3


def test_score_interval_of_an_auroc_is_the_studentized_interval():
    unit, y, s, fold = _data(n_units=10)
    stat = metrics.BetweenUnitAUROC(y, s, fold, unit, 10)
    boot = metrics.UnitBootstrap(np.arange(10), n_boot=300, seed=2)
    point, lo, hi, _rep_points, _ = refit.score_interval(stat, boot.counts, 1)
    p2, lo2, hi2, _, V, vr = stat.pair_statistic().interval(boot.counts)
    assert (point, lo, hi) == (p2, lo2, hi2)
    assert lo < point < hi
    assert vr == 0.0
    # by hand: quantiles of T* = (θ* − θ̂)/√V*
    pb, _, vb = stat.pair_statistic().values(boot.counts)
    ok = np.isfinite(pb) & (vb > 0)
    q = np.quantile((pb[ok] - point) / np.sqrt(vb[ok]), [0.025, 0.975])
    assert (lo, hi) == pytest.approx((point - q[1] * math.sqrt(V), point - q[0] * math.sqrt(V)))
    # a paired difference of two AUROCs on the same rows is one pair statistic
    other = metrics.BetweenUnitAUROC(y, s + 0.3 * y * (unit % 2), fold, unit, 10)
    d = stat - other
    pd, *_ = d.pair_statistic().values(np.ones((1, 10)))
    assert pd[0] == pytest.approx(stat(np.ones((1, 10)))[0] - other(np.ones((1, 10)))[0])
    with pytest.raises(ValueError, match="same test rows"):
        _ = stat.pair_statistic() - metrics.BetweenUnitAUROC(y, s, (fold + unit) % 3, unit, 10).pair_statistic()
    with pytest.raises(ValueError, match="alpha"):
        stat.pair_statistic().interval(boot.counts, alpha=1.5)
