"""MiniRocket / MultiRocket baselines: ridge path against oracles, a synthetic pattern with a known answer."""

import numpy as np
import pytest
from sklearn.linear_model import Ridge
from sklearn.metrics import roc_auc_score

from baselines.rocket import MiniRocketDepthRegressor, MiniRocketDetector, _RidgePath
from tests.test_baselines import _pulse_records


@pytest.mark.parametrize("shape", [(40, 90), (90, 40)], ids=["dual", "primal"])
def test_ridge_path_matches_sklearn_and_explicit_leave_one_out(shape):
    """Oracles: sklearn's Ridge for the coefficients, a plain leave-one-out loop for the LOO error."""
    rng = np.random.default_rng(0)
    Z = rng.normal(size=shape)
    y = Z[:, :3].sum(axis=1) + rng.normal(size=shape[0])
    path = _RidgePath(Z, y)
    for alpha in (0.1, 3.0):
        w, b = path.coef(alpha)
        ref = Ridge(alpha=alpha, solver="svd").fit(Z, y)
        np.testing.assert_allclose(w, ref.coef_, rtol=1e-8, atol=1e-10)
        assert b == pytest.approx(ref.intercept_, rel=1e-8, abs=1e-10)
        err = [y[i] - Ridge(alpha=alpha, solver="svd").fit(np.delete(Z, i, 0), np.delete(y, i)).predict(Z[i:i + 1])[0]
               for i in range(shape[0])]
        assert path.loo_mse(alpha) == pytest.approx(np.mean(np.square(err)), rel=1e-8)


def test_minirocket_detects_a_pulse_that_shuffled_labels_cannot():
    """Cracked records carry a 4-sample pulse at a random angle in unit noise.  MiniRocket's PPV
    features find it (achieved AUROC 0.91); trained on shuffled labels the same model scores at
    chance (achieved mean 0.56 over six shuffles; one shuffle spreads by about ±0.17, hence the mean)."""
    X, y = _pulse_records(500, 128, 5, amplitude=2.5)
    est = MiniRocketDetector(num_kernels=840).fit(X[:200], y[:200], X[200:300], y[200:300])
    assert est.alpha_selection_ == "validation"
    auc = roc_auc_score(y[300:], est.decision_function(X[300:]))
    assert auc > 0.8
    rng = np.random.default_rng(0)
    control = [roc_auc_score(y[300:], MiniRocketDetector(num_kernels=840)
                             .fit(X[:200], rng.permutation(y[:200]), X[200:300], rng.permutation(y[200:300]))
                             .decision_function(X[300:])) for _ in range(6)]
    assert 0.35 < np.mean(control) < 0.65
    assert auc - np.mean(control) > 0.25


def test_minirocket_penalty_is_the_best_on_validation_and_fits_are_deterministic():
    X, y = _pulse_records(300, 96, 7, amplitude=2.5)
    est = MiniRocketDetector(num_kernels=168, random_state=4).fit(X[:150], y[:150], X[150:220], y[150:220])
    assert set(est.alpha_scores_) == set(est.alphas)
    assert est.alpha_ == max(est.alpha_scores_, key=lambda a: (est.alpha_scores_[a], a))
    # the recorded validation score is the AUROC of the final model (recomputed from its scores)
    assert est.alpha_scores_[est.alpha_] == pytest.approx(roc_auc_score(y[150:220], est.decision_function(X[150:220])))
    again = MiniRocketDetector(num_kernels=168, random_state=4).fit(X[:150], y[:150], X[150:220], y[150:220])
    np.testing.assert_array_equal(again.decision_function(X[220:]), est.decision_function(X[220:]))
    other = MiniRocketDetector(num_kernels=168, random_state=5).fit(X[:150], y[:150], X[150:220], y[150:220])
    assert not np.array_equal(other.decision_function(X[220:]), est.decision_function(X[220:]))  # the seed is used
    multi = MiniRocketDetector(variant="multirocket", num_kernels=84, random_state=4)
    a = multi.fit(X[:150], y[:150]).decision_function(X[220:])
    b = MiniRocketDetector(variant="multirocket", num_kernels=84, random_state=4).fit(X[:150], y[:150])
    np.testing.assert_array_equal(a, b.decision_function(X[220:]))
    assert multi.alpha_selection_ == "leave-one-out"
    assert multi.n_rocket_features_ == 8 * 84


def test_minirocket_depth_regressor_reads_the_pulse_amplitude():
    """Depth sets the pulse amplitude (2.5 × depth in noise units): the regressor's MAE is a
    fraction of the mean predictor's (achieved 0.23 vs 0.47 mm)."""
    rng = np.random.default_rng(3)
    n, p = 400, 128
    depth = rng.choice([0.0, 0.4, 0.8, 1.2, 1.6], size=n)
    X = rng.normal(size=(n, p)).astype(np.float32)
    for i in range(n):
        X[i, (rng.integers(p) + np.arange(4)) % p] += 3.0 * depth[i]
    est = MiniRocketDepthRegressor(num_kernels=840).fit(X[:200], depth[:200], X[200:300], depth[200:300])
    mae = np.mean(np.abs(est.predict(X[300:]) - depth[300:]))
    mae_mean = np.mean(np.abs(depth[300:] - depth[:200].mean()))
    assert mae < 0.6 * mae_mean


def test_rocket_parameters_are_validated():
    X, y = _pulse_records(40, 32, 0)
    with pytest.raises(ValueError, match="variant"):
        MiniRocketDetector(variant="rocket").fit(X, y)
    with pytest.raises(ValueError, match="num_kernels"):
        MiniRocketDetector(num_kernels=10).fit(X, y)
    with pytest.raises(ValueError, match="alphas"):
        MiniRocketDetector(num_kernels=84, alphas=(1.0, -1.0)).fit(X, y)
    with pytest.raises(ValueError, match="X_val and y_val"):
        MiniRocketDetector(num_kernels=84).fit(X, y, X_val=X)
