"""Baselines: scikit-learn conventions of every estimator of ours, determinism, the registry."""

import itertools

import numpy as np
import pandas as pd
import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from baselines.chance import MeanRegressor, RandomDetector
from baselines.cnn import CNNDepthRegressor, CNNDetector
from baselines.condition import ConditionNormalizer
from baselines.na4 import NA4StarDetector
from baselines.physics import PhysicsInverseDepth
from baselines.rocket import MiniRocketDepthRegressor, MiniRocketDetector
from baselines.threshold import ThresholdDetector
from gearbench.bench import models

_WEAK = ("check_classifiers_train", "a single-indicator, chance or label-free detector is not meant to fit "
         "arbitrary training data to sklearn's accuracy bar")
_WEAK_REG = ("check_regressors_train", "a chance or label-free (physics-inverse) regressor does not fit "
             "arbitrary targets to sklearn's R2 bar")
_FEW_EPOCHS = ("check_regressors_train", "two epochs of a 2-channel CNN on 20 samples do not reach sklearn's R2 bar")
_FEW_EPOCHS_CLF = ("check_classifiers_train", "two epochs of a 2-channel CNN do not reach sklearn's accuracy bar")


def toy_forward(depths_mm, speed_rpm, load_nm):
    """An analytic forward model for the estimator checks: one feature, monotone in depth."""
    return (np.asarray(depths_mm, dtype=float) ** 2)[:, None]


_KEYED = ("check_classifier_data_not_an_array", "the chance detector keys its scores by a DataFrame's integer index "
          "(the recording number, the same on every processor); an array has none, so its rows' bytes key them")
_EXPECTED = {"RandomDetector": [_WEAK, _KEYED], "ThresholdDetector": [_WEAK], "NA4StarDetector": [_WEAK],
             "MeanRegressor": [_WEAK_REG], "PhysicsInverseDepth": [_WEAK_REG],
             "CNNDetector": [_FEW_EPOCHS_CLF], "CNNDepthRegressor": [_FEW_EPOCHS]}


def _expected(est):
    return dict(_EXPECTED.get(type(est).__name__, []))


@parametrize_with_checks([RandomDetector(), MeanRegressor(), ThresholdDetector(),
                          CNNDetector(channels=2, epochs=2), CNNDepthRegressor(channels=2, epochs=2),
                          MiniRocketDetector(num_kernels=84), MiniRocketDepthRegressor(num_kernels=84),
                          MiniRocketDetector(variant="multirocket", num_kernels=84),
                          ConditionNormalizer(operating_point=(0,)),
                          NA4StarDetector(m2=0, m4=1, operating_point=()),
                          PhysicsInverseDepth(forward_model=toy_forward, features=(0,), operating_point=(0, 0))],
                         expected_failed_checks=_expected)
def test_sklearn_conventions(estimator, check):
    check(estimator)


def test_threshold_detector_sets_one_percent_false_alarms():
    rng = np.random.default_rng(0)
    X = pd.DataFrame({"a": rng.normal(size=2000), "b": rng.normal(size=2000)})
    y = np.r_[np.zeros(1000, int), np.ones(1000, int)]
    X.loc[y == 1, "b"] -= 3.0  # cracked recordings have a LOWER b: the sign must be learned
    det = ThresholdDetector(feature="b").fit(X, y)
    assert det.sign_ == -1.0
    alarms = det.predict(X)
    assert np.mean(alarms[y == 0]) <= 0.01
    assert np.mean(alarms[y == 1]) > 0.5
    np.testing.assert_array_equal(alarms, (det.decision_function(X) > 0).astype(int))
    with pytest.raises(ValueError, match="feature"):
        ThresholdDetector(feature="zz").fit(X, y)


def _pulse_records(n, p, seed, amplitude=3.0):
    """A synthetic TSA residual: cracked records carry a short pulse at a random angle."""
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, p)).astype(np.float32)
    y = (np.arange(n) % 2).astype(int)
    for i in np.flatnonzero(y):
        k = rng.integers(p)
        X[i, (k + np.arange(4)) % p] += amplitude
    return X, y


def test_cnn_learns_a_once_per_revolution_pattern_and_is_deterministic():
    X, y = _pulse_records(240, 128, 1)
    a = CNNDetector(channels=4, epochs=25, random_state=3).fit(X[:160], y[:160])
    b = CNNDetector(channels=4, epochs=25, random_state=3).fit(X[:160], y[:160])
    np.testing.assert_array_equal(a.decision_function(X[160:]), b.decision_function(X[160:]))
    from gearbench.bench.metrics import auroc

    assert auroc(y[160:], a.decision_function(X[160:])) > 0.9


def test_cnn_early_stopping_restores_the_best_epoch():
    """With validation data, training stops ``patience`` epochs after the best validation loss and
    the restored weights reproduce that loss (recomputed here from the scores, not read back)."""
    X, y = _pulse_records(240, 128, 2, amplitude=2.0)
    est = CNNDetector(channels=4, epochs=60, patience=3, learning_rate=1e-2, random_state=0)
    est.fit(X[:120], y[:120], X[120:180], y[120:180])
    curve = np.asarray(est.val_loss_curve_)
    assert est.best_epoch_ == int(np.argmin(curve))
    assert len(curve) == len(est.loss_curve_)
    assert len(curve) < 60
    assert len(curve) == est.best_epoch_ + 1 + 3  # stopped by patience, not by epochs
    s = est.decision_function(X[120:180]).astype(np.float64)
    yv = y[120:180]
    bce = np.mean(np.logaddexp(0, s) - yv * s)  # BCE with logits, independent of torch
    assert bce == pytest.approx(curve.min(), rel=1e-4)
    again = CNNDetector(channels=4, epochs=60, patience=3, learning_rate=1e-2, random_state=0)
    again.fit(X[:120], y[:120], X[120:180], y[120:180])
    np.testing.assert_array_equal(again.decision_function(X[180:]), est.decision_function(X[180:]))
    with pytest.raises(ValueError, match="X_val and y_val"):
        CNNDetector(epochs=1).fit(X[:120], y[:120], X[120:180])


def test_every_declared_grid_point_builds_its_model():
    """Each combination of each registered grid is a valid set of parameters of its model."""
    names = models.builtin_names()  # loads the plug-in registry
    assert models.param_grid("cnn")
    assert models.param_grid("logreg")
    assert models.param_grid("condnorm")
    for name in names:
        if name == "threshold":  # a family (threshold:<feature>), not a model
            continue
        grid = models.param_grid(name)
        factory = models.resolve(name).build
        keys = sorted(grid)
        for values in itertools.product(*(grid[k] for k in keys)):
            params = dict(zip(keys, values, strict=True))
            est = factory(params, 0)
            got = est.get_params()
            for k, v in params.items():  # the parameter reached the estimator (a pipeline: its step)
                assert any(key == k or key.endswith("__" + k) for key in got) or k == "classifier", (name, k)
                if k in got:
                    assert got[k] == v, (name, k)


def test_random_scores_of_the_feature_table_follow_recording_numbers_not_feature_bits():
    """The benchmark's `random` rows are the same on every machine: a table whose values differ in the last
    bits (as between processors) gets the same scores; another seed or other recordings get others."""
    import pandas as pd

    rng = np.random.default_rng(0)
    values = rng.normal(size=(50, 3))
    index = pd.Index(np.arange(100, 150), name="recording")
    a = pd.DataFrame(values, index=index, columns=["f0", "f1", "f2"])
    b = pd.DataFrame(np.nextafter(values, np.inf), index=index, columns=a.columns)
    y = rng.integers(0, 2, 50)
    det = RandomDetector(random_state=3).fit(a, y)
    assert np.array_equal(det.decision_function(a), det.decision_function(b))
    assert np.array_equal(det.decision_function(a.iloc[::-1])[::-1], det.decision_function(a))
    assert not np.array_equal(RandomDetector(random_state=4).fit(a, y).decision_function(a), det.decision_function(a))
    shifted = a.set_axis(index + 50)
    assert not np.array_equal(det.decision_function(shifted), det.decision_function(a))
