"""Condition-normalised features (domain adaptation for speed/load shifts) and NA4*, on synthetic
feature tables where the right answer is known."""

import numpy as np
import pandas as pd
import pytest
from sklearn.metrics import roc_auc_score
from threadpoolctl import threadpool_limits

from baselines.classical import gradient_boosting
from baselines.condition import ConditionNormalizer, condition_normalised
from baselines.na4 import NA4StarDetector

B_SPEED, B_LOAD = 1.5, 1.0  # the healthy level's power law: level ∝ v^1.5 · T


def _shift_table(speeds, loads, n_per_op, seed):
    """Feature table of a synthetic machine: ``level`` ∝ v^1.5 T (10 % log-normal scatter; a crack
    multiplies it by 1.5), ``shape`` uninformative and speed-independent."""
    rng = np.random.default_rng(seed)
    rows = []
    for v in speeds:
        for T in loads:
            cracked = np.arange(n_per_op) % 2
            level = 1e-6 * (v / 1000) ** B_SPEED * (T / 40) ** B_LOAD * np.exp(0.1 * rng.normal(size=n_per_op))
            level *= np.where(cracked == 1, 1.5, 1.0)
            rows.append(pd.DataFrame({"level": level, "shape": 3 + 0.3 * rng.normal(size=n_per_op),
                                      "op_speed_rpm": v, "op_load_nm": T, "cracked": cracked}))
    t = pd.concat(rows, ignore_index=True)
    return t.drop(columns="cracked"), t["cracked"].to_numpy()


def _deployed_fpr(model, X_train, y_train, X_test, y_test, rate=0.05):
    """Realised false-alarm rate on test of a threshold set on healthy training scores."""
    thr = np.quantile(model.decision_function(X_train[y_train == 0]), 1 - rate)
    return float(np.mean(model.decision_function(X_test[y_test == 0]) > thr))


def test_condition_normalisation_recovers_accuracy_at_an_unseen_speed():
    """Trained at 1000–2000 rpm, tested at 3000 rpm.  A tree model on the raw table meets levels
    outside its training range (achieved AUROC 0.65; its 5 % threshold set on training data gives
    100 % false alarms at the new speed); on the normalised table the crack is a 1.5× ratio against
    a 10 % scatter at any speed (achieved AUROC 0.998 for both classifiers, realised false-alarm
    rate 0.035 and 0.025)."""
    X, y = _shift_table([1000, 1500, 2000], [40, 80], 100, seed=0)
    Xt, yt = _shift_table([3000], [40, 80], 200, seed=1)
    with threadpool_limits(1, user_api="openmp"):  # gradient boosting on one thread (a shared machine)
        raw = gradient_boosting(random_state=0, max_iter=50).fit(X, y)
        auc_raw = roc_auc_score(yt, raw.decision_function(Xt))
        assert auc_raw < 0.8
        assert _deployed_fpr(raw, X, y, Xt, yt) > 0.5
        for clf in ("hgb", "logreg"):
            adapted = condition_normalised(random_state=0, classifier=clf, max_iter=50).fit(X, y)
            assert roc_auc_score(yt, adapted.decision_function(Xt)) > 0.97, clf
            assert _deployed_fpr(adapted, X, y, Xt, yt) < 0.15, clf


def test_condition_normaliser_recovers_the_power_law_and_uses_healthy_rows_only():
    X, y = _shift_table([1000, 1500, 2000], [40, 80], 400, seed=2)
    cn = ConditionNormalizer().fit(X, y)
    assert list(cn.get_feature_names_out()) == ["level", "shape"]
    assert cn.regressors_ == ["log(op_speed_rpm)", "log(op_load_nm)"]
    assert cn.logged_.tolist() == [True, True]
    # exponents of the generating law (achieved error 0.011 with 1200 healthy rows)
    np.testing.assert_allclose(cn.coef_[0, 1:], [B_SPEED, B_LOAD], atol=0.1)
    np.testing.assert_allclose(cn.coef_[1, 1:], [0.0, 0.0], atol=0.1)
    z = cn.transform(X)
    assert abs(z[y == 0, 0].mean()) < 1e-9
    assert z[y == 0, 0].std() == pytest.approx(1.0, rel=0.01)
    # a 1.5× crack is a +50 % ratio: 0.5 / σ scatter units (achieved within 0.3 %)
    assert z[y == 1, 0].mean() == pytest.approx(0.5 / cn.scale_[0], rel=0.03)
    # cracked rows do not move the healthy model
    X2 = X.copy()
    X2.loc[y == 1, "level"] *= 10
    np.testing.assert_array_equal(ConditionNormalizer().fit(X2, y).coef_, cn.coef_)
    # an unseen operating point is extrapolated by the law (achieved within 1.3 %)
    at = pd.DataFrame({"level": [1.0], "shape": [3.0], "op_speed_rpm": [3000.0], "op_load_nm": [120.0]})
    assert cn.expected(at)[0, 0] == pytest.approx(1e-6 * 3 ** B_SPEED * 3 ** B_LOAD, rel=0.13)


def test_condition_normaliser_validates_its_inputs():
    X, y = _shift_table([1000, 2000], [40], 20, seed=3)
    cn = ConditionNormalizer().fit(X, y)
    assert cn.regressors_ == ["log(op_speed_rpm)"]  # a constant load is no regressor
    bad = X.copy()
    bad["op_speed_rpm"] = -5.0
    with pytest.raises(ValueError, match=r"op_speed_rpm.*> 0"):
        cn.transform(bad)
    with pytest.raises(ValueError, match="operating_point"):
        ConditionNormalizer(operating_point=("speed",)).fit(X, y)
    with pytest.raises(ValueError, match="classifier"):
        condition_normalised(classifier="svm")


def _moment_table(speeds, loads, n_per_op, seed, level_factor=1.5):
    """Residual moments of a synthetic machine: healthy m2 ∝ (v/1000)² (T/40)² (5 % scatter),
    kurtosis 3 ± 0.1; a crack multiplies the residual by √level_factor (m2 × f, m4 × f²: the
    kurtosis m4/m2² does not change, NA4* does)."""
    rng = np.random.default_rng(seed)
    rows = []
    for v in speeds:
        for T in loads:
            cracked = np.arange(n_per_op) % 2
            m2 = 1e-12 * (v / 1000) ** 2 * (T / 40) ** 2 * np.exp(0.05 * rng.normal(size=n_per_op))
            m4 = (3 + 0.1 * rng.normal(size=n_per_op)) * m2 ** 2
            f = np.where(cracked == 1, level_factor, 1.0)
            rows.append(pd.DataFrame({"residual_rms": np.sqrt(m2 * f), "residual_m2": m2 * f,
                                      "residual_m4": m4 * f ** 2, "op_speed_rpm": float(v), "op_load_nm": float(T),
                                      "cracked": cracked}))
    t = pd.concat(rows, ignore_index=True)
    return t.drop(columns="cracked"), t["cracked"].to_numpy()


def test_na4star_uses_the_healthy_training_baseline_of_the_operating_point():
    X, y = _moment_table([1000, 2000], [40, 80], 60, seed=0)
    Xt, _ = _moment_table([1000, 2000], [40, 80], 20, seed=1)
    det = NA4StarDetector().fit(X, y)
    # oracle: pandas group means of the healthy training rows
    base = X[y == 0].groupby(["op_speed_rpm", "op_load_nm"])["residual_m2"].mean()
    expect = Xt["residual_m4"].to_numpy() / base.loc[list(zip(Xt["op_speed_rpm"], Xt["op_load_nm"],
                                                                strict=True))].to_numpy() ** 2
    np.testing.assert_allclose(det.na4star(Xt), expect, rtol=1e-12)
    np.testing.assert_allclose(det.decision_function(Xt), expect - det.threshold_, rtol=1e-12)
    # a row's score depends on that row only: alone, or with other test rows changed, it is the same
    one = det.na4star(Xt.iloc[[5]])[0]
    other = Xt.copy()
    other.loc[other.index != 5, "residual_m2"] *= 7
    assert det.na4star(other)[5] == one == pytest.approx(expect[5], rel=1e-12)


def test_na4star_sees_a_level_increase_that_kurtosis_cannot():
    X, y = _moment_table([1000, 2000], [40, 80], 100, seed=2)
    Xt, yt = _moment_table([1000, 2000], [40, 80], 100, seed=3)
    det = NA4StarDetector().fit(X, y)
    assert roc_auc_score(yt, det.decision_function(Xt)) > 0.95  # achieved 1.00
    kurt = Xt["residual_m4"] / Xt["residual_m2"] ** 2
    assert abs(roc_auc_score(yt, kurt) - 0.5) < 0.1  # achieved 0.55
    assert np.mean(det.predict(Xt)[yt == 0]) < 0.05  # the 1 % training threshold


def test_na4star_extrapolates_its_baseline_to_an_unseen_operating_point():
    X, y = _moment_table([1000, 1500, 2000], [40, 80], 100, seed=4)
    det = NA4StarDetector().fit(X, y)
    at = pd.DataFrame({"residual_rms": [1.0], "residual_m2": [1.0], "residual_m4": [1.0],
                       "op_speed_rpm": [3000.0], "op_load_nm": [80.0]})
    # the law gives m2 = 1e-12 · 3² · 2² (achieved within 0.54 %)
    assert det.baseline(at)[0] == pytest.approx(1e-12 * 9 * 4, rel=0.05)
    seen = X.iloc[[0]]
    assert det.baseline(seen)[0] == det.baseline_m2_[(1000.0, 40.0)]


def test_na4star_validates_its_inputs():
    X, y = _moment_table([1000], [40], 20, seed=5)
    with pytest.raises(ValueError, match="m2 = 'm2_missing'"):
        NA4StarDetector(m2="m2_missing").fit(X, y)
    bad = X.copy()
    bad.loc[0, "residual_m4"] = -1.0
    with pytest.raises(ValueError, match=r"Negative values.*residual_m4"):
        NA4StarDetector().fit(bad, y)
    with pytest.raises(ValueError, match=r"healthy \(0\) and cracked \(1\)"):
        NA4StarDetector().fit(X, np.zeros(len(X), int))
