"""Between-gearbox AUROC, deployed rates with resampled calibration, and the controlled verdicts, against loops.

The oracles expand every resample into its recordings (a unit drawn m times contributes m copies) and
count by plain loops; the study of their calibration (coverage, family-wise error) is
``experiments/calibration_study.py``, checked here at small sizes.
"""

import itertools
import math

import numpy as np
import pytest

from gearbench.bench import metrics, verdicts
from tests._study import calibration_study


def _clustered(n_units=9, per=6, seed=0, a=2.0):
    rng = np.random.default_rng(seed)
    unit = np.repeat(np.arange(n_units), per)
    y = np.tile(np.arange(per) % 2 == 1, n_units)
    s = np.round(a * rng.normal(size=n_units)[unit] + y + rng.normal(size=unit.size), 1)  # rounding: ties
    fold = unit % 3
    return unit, y, s, fold


def _between_loop(unit, y, s, fold, copies):
    """AUROC over pairs (cracked copy, healthy copy) of different units inside a fold, ties ½."""
    num = den = 0.0
    for cu, cv in itertools.product(copies, copies):
        u, v = cu[0], cv[0]
        if u == v or fold[unit == u][0] != fold[unit == v][0]:
            continue
        for sp in s[(unit == u) & y]:
            for sn in s[(unit == v) & ~y]:
                num += 1.0 if sp > sn else 0.5 if sp == sn else 0.0
                den += 1.0
    return num / den if den else math.nan


def test_between_unit_auroc_matches_the_pair_loop_on_every_resample():
    unit, y, s, fold = _clustered()
    boot = metrics.UnitBootstrap(unit, n_boot=12, seed=2)
    stat = metrics.BetweenUnitAUROC(y, s, fold, boot.columns(unit), boot.units.size)
    point, reps = boot.replicates(stat)
    assert point == pytest.approx(_between_loop(unit, y, s, fold, [(u, 0) for u in boot.units]), abs=1e-12)
    for b, picks in enumerate(boot.picks):
        copies = [(boot.units[p], k) for k, p in enumerate(picks)]
        assert reps[b] == pytest.approx(_between_loop(unit, y, s, fold, copies), abs=1e-12)
    # the pooled variant pairs across folds too: one fold gives the same number
    pooled = metrics.BetweenUnitAUROC(y, s, np.zeros_like(fold), boot.columns(unit), boot.units.size)
    assert metrics.BetweenUnitAUROC(y, s, fold, boot.columns(unit), boot.units.size, pooled=True)(
        boot.counts).tolist() == pooled(boot.counts).tolist()


def test_between_unit_auroc_ignores_the_within_gearbox_ordering():
    """Units whose cracked recordings always beat their own healthy ones but not other units': the
    between-gearbox AUROC is that of the unit offsets alone (known 0.5 by symmetry here), the old
    all-pairs estimator is pulled towards 1 by the within-unit pairs."""
    unit = np.repeat(np.arange(6), 4)
    y = np.tile([False, True, False, True], 6)
    offset = np.array([0.0, 10.0, 20.0, 30.0, 40.0, 50.0])[unit]
    s = offset + 0.1 * y
    fold = np.zeros(unit.size, dtype=int)
    col = metrics.unit_columns(unit)[1]
    ones = np.ones((1, 6))
    assert metrics.BetweenUnitAUROC(y, s, fold, col, 6)(ones)[0] == pytest.approx(0.5)
    assert metrics.StratifiedAUROC(y, s, fold, col, 6)(ones)[0] == pytest.approx((15 * 4 + 6 * 4) / (36 * 4))


def test_repetition_weights_resample_the_repetitions():
    unit, y, s, fold = _clustered(seed=3)
    rep = np.r_[np.zeros(unit.size, int), np.ones(unit.size, int)]
    s2 = np.r_[s, s + 0.7 * y * np.random.default_rng(1).normal(size=unit.size)]
    U, Y, F = np.r_[unit, unit], np.r_[y, y], np.r_[fold, (fold + 1) % 3]
    boot = metrics.UnitBootstrap(unit, n_boot=50, seed=0, repetitions=2)
    assert np.allclose(boot.rep_weights.sum(axis=1), 1.0)
    assert set(np.unique(boot.rep_weights)) <= {0.0, 0.5, 1.0}
    col = boot.columns(U)
    stat = metrics.BetweenUnitAUROC(Y, s2, F, col, boot.units.size, rep)
    _, reps = boot.replicates(stat)
    per = [metrics.BetweenUnitAUROC(Y[rep == r], s2[rep == r], F[rep == r], col[rep == r], boot.units.size)(boot.counts)
           for r in (0, 1)]
    np.testing.assert_allclose(reps, boot.rep_weights[:, 0] * per[0] + boot.rep_weights[:, 1] * per[1], atol=1e-12)
    rate = metrics.weighted_rate(s2 > 0.5, ~Y, col, boot.units.size, rep)
    point = rate(np.ones((1, boot.units.size)))[0]
    assert point == pytest.approx(np.mean([np.mean((s2 > 0.5)[(rep == r) & ~Y]) for r in (0, 1)]))


def test_weighted_threshold_and_deployed_rate_match_expanded_resamples():
    rng = np.random.default_rng(5)
    unit, y, s, fold = _clustered(n_units=9, per=8, seed=5)
    boot = metrics.UnitBootstrap(unit, n_boot=15, seed=4)
    col = boot.columns(unit)
    # calibration of fold f: healthy recordings of the units of fold (f + 1) % 3 with their own scores
    cal_s = rng.normal(size=unit.size).round(1)
    cal = {(0, f): (col[(fold == (f + 1) % 3) & ~y], cal_s[(fold == (f + 1) % 3) & ~y]) for f in range(3)}
    for fpr in (0.05, 0.3):
        stat = metrics.DeployedRate(s, ~y, fold, col, boot.units.size, cal, fpr)
        _, reps = boot.replicates(stat)
        for b, counts in enumerate(boot.counts):
            num = den = 0.0
            for f in range(3):
                cu, cs = cal[(0, f)]
                expanded = np.repeat(cs, counts[cu].astype(int))
                m = (fold == f) & ~y
                w = counts[col[m]]
                if w.sum() == 0:
                    continue
                if expanded.size == 0:  # no calibration unit of this fold drawn: no threshold, no rate
                    num = math.nan
                    break
                thr = metrics.threshold_at_fpr(expanded, fpr)
                num += np.sum(w * (s[m] > thr))
                den += w.sum()
            if math.isnan(num):
                assert math.isnan(reps[b])
            else:
                assert reps[b] == pytest.approx(num / den, abs=1e-12)
    with pytest.raises(ValueError, match="fpr"):
        metrics.DeployedRate(s, ~y, fold, col, boot.units.size, cal, 1.5)
    with pytest.raises(ValueError, match="calibration scores"):
        metrics.DeployedRate(s, ~y, fold, col, boot.units.size, {}, 0.05)


def test_simultaneous_band_against_an_explicit_max_t():
    rng = np.random.default_rng(0)
    R = rng.normal(size=(400, 4)) @ np.diag([1.0, 2.0, 0.5, 1.0]) + np.array([0.0, 0.1, 3.0, 0.0])
    points = R.mean(axis=0)
    band = verdicts.simultaneous_band(points, R, 0.05)
    pairs = list(itertools.combinations(range(4), 2))
    se = {p: np.std(R[:, p[0]] - R[:, p[1]], ddof=1) for p in pairs}
    T = [max(abs((r[i] - r[j]) - (points[i] - points[j])) / se[(i, j)] for i, j in pairs) for r in R]
    assert band.crit == pytest.approx(np.quantile(T, 0.95), rel=1e-12)
    for i, j in pairs:
        assert band.high[i, j] == pytest.approx(points[i] - points[j] + band.crit * se[(i, j)])
        assert band.low[j, i] == pytest.approx(points[j] - points[i] - band.crit * se[(i, j)])
    assert 1.96 < band.crit < 2.64 + 0.2  # between one marginal and Bonferroni over 6 pairs (2.64)
    res = verdicts.claims(list("abcd"), points, R, 1, margin=0.01)
    assert res["pairs"][("c", "a")] == "better"
    assert res["pairs"][("a", "c")] == "worse"
    assert res["pairs"][("a", "d")] == "inconclusive"  # indistinguishable but not shown equivalent
    assert res["p_best"]["c"] == pytest.approx(np.mean(R.argmax(axis=1) == 2))
    with pytest.raises(ValueError, match="alpha"):
        verdicts.simultaneous_band(points, R, 1.5)


def test_verdicts_equivalence_and_probability_of_best():
    assert verdicts.verdict(-0.004, 0.006, 1, 0.01) == "equivalent"
    assert verdicts.verdict(-0.004, 0.016, 1, 0.01) == "inconclusive"
    assert verdicts.verdict(0.001, 0.006, 1, 0.01) == "better"
    assert verdicts.verdict(0.001, 0.006, -1, 0.01) == "worse"  # lower is better: a positive difference is worse
    R = np.array([[1.0, 1.0, 0.0], [0.0, 2.0, 1.0], [3.0, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    np.testing.assert_allclose(verdicts.prob_best(R, 1), [0.5, 0.5, 0.0])
    np.testing.assert_allclose(verdicts.prob_best(R, -1), [1 / 3, 1 / 6, 0.5])


def test_probability_of_improvement_and_independent_blocks():
    a = [np.array([[0.7, 0.8, 0.6]]), np.array([[0.5, 0.5, 0.5]])]
    b = [np.array([[0.6, 0.6, 0.9]]), np.array([[0.5, 0.4, 0.6]])]
    loop = []
    for x, z in zip(a, b, strict=True):
        loop.append(np.mean([1.0 if p > q else 0.5 if p == q else 0.0 for p in x[0] for q in z[0]]))
    assert verdicts.probability_of_improvement(a, b)[0] == pytest.approx(np.mean(loop))
    keep, note = verdicts.independent_blocks({"d1": 0, "d2": 1, "d3": 0})
    assert keep == ["d1", "d2"]
    assert "d3" in note


def test_calibration_study_small_coverage_and_family_wise_error():
    """Acceptance 1 at a small size (the full study: ``experiments/calibration_study.py``).  24 units, 40
    simulations, 200 resamples, the dominant unit-effect regime (the one where the old estimator failed):
    every interval covers its truth in ≥ 0.85 of simulations (0.95 less 2.9 binomial SEs of 0.034; achieved
    0.925–1.000: AUROC, paired difference and the AUROC of a chance detector at 0.5 by the studentized
    bootstrap, the deployed rates of both calibration designs by the slot bootstrap) and the family-wise
    rate of any false "beats" among 22 chance detectors is ≤ 0.05 + 3 SEs = 0.15 (achieved 0.0), while one
    marginal interval per detector excludes 0.5 somewhere in far more simulations (achieved 0.78, asserted
    ≥ 0.3); the old all-pairs estimator misses the between-gearbox truth more often (achieved coverage 0.85, asserted
    ≤ 0.9), so the check can fail."""
    study = calibration_study()
    cell = study.run_cell(24, "dominant", sims=40, n_boot=200)
    for name, rate in cell.items():
        if name.startswith("_"):
            continue
        if name.startswith("auroc_all_pairs"):
            assert rate <= 0.9, (name, rate)
        else:
            assert rate >= 0.85, (name, rate)
    assert cell["_false_beats"] <= 0.15
    assert cell["_marginal_false"] >= 0.3


def test_two_stage_variance_has_the_satterthwaite_degrees_of_freedom():
    """Unit + refit components against the hand formulas (nested random-effects model, Satterthwaite 1946)."""
    from scipy.stats import t

    from gearbench.bench import refit

    rep_points = np.array([[0.70, 0.60], [0.74, 0.61], [0.69, 0.59]])  # (R = 3, m = 2)
    unit_reps = np.random.default_rng(0).normal([0.71, 0.60], [0.01, 0.02], size=(500, 2))
    point, vu, vr, df = refit.components(rep_points, unit_reps, df_units=23)
    for k in range(2):
        VU = np.var(unit_reps[:, k], ddof=1)
        VR = np.var(rep_points[:, k], ddof=1) / 3
        assert point[k] == pytest.approx(rep_points[:, k].mean())
        assert (vu[k], vr[k]) == pytest.approx((VU, VR))
        assert df[k] == pytest.approx((VU + VR) ** 2 / (VU**2 / 23 + VR**2 / 2))
        lo, hi = refit.t_interval(rep_points[:, k], unit_reps[:, k], 23)
        h = t.ppf(0.975, df[k]) * np.sqrt(VU + VR)
        assert (lo, hi) == pytest.approx((point[k] - h, point[k] + h))
    # one repetition: no refit component, the units' degrees of freedom
    _, _, vr1, df1 = refit.components(rep_points[:1], unit_reps, df_units=23)
    assert np.all(vr1 == 0)
    assert np.all(df1 == 23)
    with pytest.raises(ValueError, match="df_units"):
        refit.components(rep_points, unit_reps, df_units=0)


def test_max_t_band_holds_the_refit_variance():
    """22 models of equal true score whose refits scatter (SD 0.02 per repetition, 3 repetitions) more than
    their unit sampling (SD 0.005): a band from the unit bootstrap alone calls many of them different, the
    band with the refit component (per-repetition points) keeps the family-wise rate of a false verdict at
    the 5 % level.  200 families: asserted ≤ 0.05 + 3 binomial SEs (0.046) = 0.096 with the component
    (achieved 0.005: with 3 repetitions and a dominant refit component the band is carried to t at ≈ 2
    degrees of freedom) and ≥ 0.5 without (achieved 0.995); the truth is 0 for every pair by construction."""
    rng = np.random.default_rng(1)
    m, R, B, fam = 22, 3, 200, 200
    false_with = false_without = 0
    for _ in range(fam):
        unit_err = rng.normal(0, 0.005, m)
        reps = 0.5 + unit_err + rng.normal(0, 0.02, (R, m))
        points = reps.mean(axis=0)
        boot = points + rng.normal(0, 0.005, (B, m))
        with_rc = verdicts.claims(list(range(m)), points, boot, 1, 0.01, df=47, rep_points=reps)
        without = verdicts.claims(list(range(m)), points, boot, 1, 0.01, df=47)
        false_with += any(v in ("better", "worse") for v in with_rc["pairs"].values())
        false_without += any(v in ("better", "worse") for v in without["pairs"].values())
    assert false_with / fam <= 0.096
    assert false_without / fam >= 0.5


def test_calibration_study_refit_regime_family_wise_error():
    """Acceptance 1, refit regime at a small size (48 units, 30 simulations, 100 resamples): the family-wise
    rate of any false "beats" among 22 chance detectors is ≤ 0.05 + 3 binomial SEs (0.040) = 0.17 (achieved
    0.067) with the refit component in the band, and far higher without it (achieved 0.53, asserted
    ≥ 0.25), so the check can fail; AUROC and paired-difference coverage ≥ 0.85 (achieved 1.0 and 0.97)."""
    cell = calibration_study().run_cell(48, "refit", sims=30, n_boot=100)
    assert cell["_false_beats"] <= 0.17
    assert cell["_false_beats_units_only"] >= 0.25
    assert cell["auroc"] >= 0.85
    assert cell["paired difference"] >= 0.85
