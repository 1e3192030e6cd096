"""The slot bootstrap variance of a realised rate at the deployed threshold (DeployedRate.unit_variance).

Oracles: a plain loop over resamples that concatenates the drawn units' recordings (the definition of the
estimator) and the Monte Carlo variance of the rate over simulated benchmarks of known truth
(``experiments/calibration_study.py``'s generator).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gearbench.bench import metrics, refit
from tests._study import calibration_study


def _ring(n_units=10, n_folds=5, reps=2, seed=3):
    """Scores of a ring protocol: unit u tested in fold (u + r) % K of repetition r, calibrating fold − 1."""
    rng = np.random.default_rng(seed)
    per_h, per_c = 6, 3
    unit1 = np.repeat(np.arange(n_units), per_h + per_c)
    y1 = np.tile(np.r_[np.zeros(per_h, bool), np.ones(per_c, bool)], n_units)
    off = rng.normal(size=n_units)[unit1]
    unit, y, rep, fold, s, cal = [], [], [], [], [], {}
    for r in range(reps):
        f_of = (np.arange(n_units) + r) % n_folds
        sc = off + 1.5 * y1 + rng.normal(size=unit1.size)
        cal_s = off + rng.normal(size=unit1.size)  # another model's scores of the same units
        for f in range(n_folds):
            m = (f_of[unit1] == (f + 1) % n_folds) & ~y1
            cal[(r, f)] = (unit1[m], cal_s[m])
        unit.append(unit1)
        y.append(y1)
        rep.append(np.full(unit1.size, r))
        fold.append(f_of[unit1])
        s.append(sc)
    return (np.concatenate(unit), np.concatenate(y), np.concatenate(rep), np.concatenate(fold),
            np.concatenate(s), cal)


def _loop_variance(unit, y, rep, fold, s, cal, among, fpr, n_units, n_boot, seed):
    """Plain loop: per resample, every unit's slot filled by a unit drawn from all units; per fold the
    threshold re-set from the drawn units of its calibration slots and the test part read from the drawn
    units of its test slots, at the realised threshold where the calibration sets are disjoint (validation
    folds), at the re-set one where they overlap (the procedure re-run)."""
    draw = np.random.default_rng([seed, n_units, 29]).random((n_boot, n_units))
    reps = np.unique(rep)
    Z = np.zeros((n_boot, reps.size))
    for ri, r in enumerate(reps):
        mr = (rep == r) & among
        N = mr.sum()
        keys = sorted(k for k in cal if k[0] == r)
        cal_rows = {}
        for k in keys:  # a unit's calibration scores: those of the first fold it calibrates
            cu, cs = cal[k]
            for u in np.unique(cu):
                cal_rows.setdefault(int(u), cs[cu == u])
        test_rows = {u: s[mr & (unit == u)] for u in range(n_units)}
        present = np.array(sorted(u for u in range(n_units) if u in cal_rows or test_rows[u].size))
        sets = [set(np.unique(cal[k][0]).tolist()) for k in keys]
        disjoint = sum(map(len, sets)) == len(set().union(*sets))
        for (_, f) in keys:
            tslots = np.unique(unit[mr & (fold == f)])
            if not tslots.size:
                continue
            cslots = np.unique(cal[(r, f)][0])
            t_f = metrics.threshold_at_fpr(cal[(r, f)][1], fpr)
            w_f = np.sum(mr & (fold == f)) / N
            for b in range(n_boot):
                pick = present[np.minimum((draw[b] * present.size).astype(int), present.size - 1)]
                q = metrics.threshold_at_fpr(np.concatenate([cal_rows[int(u)] for u in pick[cslots]]), fpr)
                mine = np.concatenate([test_rows[int(u)] for u in pick[tslots]])
                tau = t_f if disjoint else q
                Z[b, ri] += w_f * (np.mean(s[mr] > q) + np.mean(mine > tau) - np.mean(s[mr] > tau))
    # the variance of the mean over repetitions, and a repetition's variance less the covariance of two
    mean = Z.mean(axis=1)
    if reps.size == 1:
        return np.var(mean, ddof=1), 0.0
    pair = np.mean([np.cov(Z[:, i], Z[:, j])[0, 1] for i in range(reps.size) for j in range(reps.size) if i != j])
    return np.var(mean, ddof=1), max(np.mean(np.var(Z, axis=0, ddof=1)) - pair, 0.0)


@pytest.mark.parametrize("reps", [1, 2])
@pytest.mark.parametrize("healthy", [True, False])
@pytest.mark.parametrize("design", ["val", "train+val"])
def test_slot_bootstrap_matches_the_plain_loop(reps, healthy, design):
    unit, y, rep, fold, s, cal = _ring(reps=reps)
    if design == "train+val":  # every other fold calibrates (a fixed indicator: the test scores themselves)
        cal = {(r, f): (unit[(rep == r) & (fold != f) & ~y], s[(rep == r) & (fold != f) & ~y])
               for (r, f) in cal}
    among = ~y if healthy else y
    for fpr in (0.05, 0.2):
        stat = metrics.DeployedRate(s, among, fold, unit, 10, cal, fpr, rep, healthy=healthy)
        v, vp, method = stat.unit_variance(n_boot=60, seed=4)
        assert method == "slot bootstrap"
        lv, lp = _loop_variance(unit, y, rep, fold, s, cal, among, fpr, 10, 60, 4)
        assert v == pytest.approx(lv, rel=1e-9, abs=1e-15)
        assert vp == pytest.approx(lp, rel=1e-9, abs=1e-15)
        assert v > 0
        assert (vp == 0) == (reps == 1)
        np.testing.assert_allclose(stat.rep_points(), stat.influence()[0])
    with pytest.raises(ValueError, match="n_boot"):
        stat.unit_variance(n_boot=1)


def test_slot_bootstrap_has_the_variance_of_the_realised_rate():
    """24 units, 5 folds, no unit effect, FPR at the deployed 5 % threshold: the mean estimated variance over
    150 simulated benchmarks against the Monte Carlo mean squared error around the known truth
    (``deployed_truth``, 20 000 calibration draws).  Asserted ratio in [0.7, 1.35] (achieved 1.00; the
    Monte Carlo SE of the ratio is about 0.12); the linearised variance, which evaluates a unit's test role and
    calibration role at two different thresholds where they nearly cancel, is far too large (achieved 2.07,
    asserted ≥ 1.5), so the check can fail."""
    cs = calibration_study()
    n_units, fpr, sims = 24, 0.05, 150
    truth = cs.deployed_truth(0.0, cs.mu_for(0.0), n_units, 1, fpr)[0]
    unit1, y1 = cs._layout(n_units)
    proto = cs._protocol(n_units, 1)
    fold = proto[0][0][unit1]
    points, boot, lin = [], [], []
    for sim in range(sims):
        rng = np.random.default_rng([sim, 11])
        s = cs._scores(rng, unit1, y1, 0.0, cs.mu_for(0.0), n_units)
        cal = {(0, f): (unit1[np.isin(unit1, vu) & ~y1], s[np.isin(unit1, vu) & ~y1]) for f, vu in proto[0][1].items()}
        stat = metrics.DeployedRate(s, ~y1, fold, unit1, n_units, cal, fpr, healthy=True)
        points.append(stat.rep_points()[0])
        boot.append(stat.unit_variance(200)[0])
        _, psi = stat.influence()
        lin.append(np.sum(psi[:, 0] ** 2) * n_units / (n_units - 1))
    mse = np.mean((np.asarray(points) - truth) ** 2)
    assert 0.7 <= np.mean(boot) / mse <= 1.35
    assert np.mean(lin) / mse >= 1.5


def test_logit_interval_of_a_rate_far_in_the_tail_is_finite():
    """A huge variance on the logit scale used to overflow ``math.exp``; the interval is now (≈0, ≈1)."""
    lo, hi = refit.logit_interval(0.01, 50.0, 0.0, 10, 1, 0.05, 100)
    assert 0.0 <= lo < 0.01 < hi <= 1.0
    assert math.isfinite(lo)
    assert math.isfinite(hi)


def test_no_refit_term_where_the_scores_are_the_same_in_every_repetition():
    """A detector that is not fitted has the same scores in every repetition: ``scores_fixed``, and the
    interval is the slot bootstrap's alone (units and partitions), no term from the spread of the
    repetitions; refitted scores (the ring's, drawn anew per repetition) add the spread beyond the
    partitions' part."""
    unit, y, rep, fold, s, cal = _ring(reps=2)
    refitted = metrics.DeployedRate(s, ~y, fold, unit, 10, cal, 0.2, rep, healthy=True)
    assert not refitted.scores_fixed
    n1 = s.size // 2
    same = np.r_[s[:n1], s[:n1]]  # repetition 1 scores its recordings as repetition 0 does
    cal_same = {(r, f): (unit[(rep == r) & (fold != f) & ~y], same[(rep == r) & (fold != f) & ~y])
                for (r, f) in cal}
    fixed = metrics.DeployedRate(same, ~y, fold, unit, 10, cal_same, 0.2, rep, healthy=True)
    assert fixed.scores_fixed
    counts = metrics.UnitBootstrap(np.arange(10), n_boot=50, seed=1).counts
    point, lo, hi, rp, _ = refit.score_interval(fixed, counts, 2)
    vu, _vp, _ = fixed.unit_variance(50)
    assert (lo, hi) == pytest.approx(refit.logit_interval(point, vu, 0.0, 9, 2, 0.05, fixed.n_rows))
    point, lo, hi, rp, _ = refit.score_interval(refitted, counts, 2)
    vu, vp, _ = refitted.unit_variance(50)
    vr = max(float(np.var(rp, ddof=1)) - vp, 0.0) / 2
    assert (lo, hi) == pytest.approx(refit.logit_interval(point, vu, vr, 9, 2, 0.05, refitted.n_rows))
