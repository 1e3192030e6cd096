"""Physics-inverse depth estimators: inversion of a known forward model, and a simulator round trip."""

import numpy as np
import pandas as pd
import pytest

from baselines.physics import PhysicsInverseDepth, simulated_feature_grid


def analytic_forward(depths_mm, speed_rpm, load_nm):
    """Two features with a known dependence on depth and operating point."""
    d = np.asarray(depths_mm, dtype=float)
    return np.column_stack([1.0 + d ** 2 * load_nm / 40.0, 0.1 + d * speed_rpm / 1000.0])


def _table(depths, speeds, loads, noise, seed):
    rng = np.random.default_rng(seed)
    f = np.vstack([analytic_forward([d], s, ld)[0] for d, s, ld in zip(depths, speeds, loads, strict=True)])
    f *= 1 + noise * rng.normal(size=f.shape)
    return pd.DataFrame({"a": f[:, 0], "b": f[:, 1], "op_speed_rpm": speeds, "op_load_nm": loads})


@pytest.mark.parametrize("mode", ["fit", "calibrated"])
def test_physics_inverse_recovers_the_depth_of_a_known_forward_model(mode):
    """Records drawn from the forward model with 0.5 % scatter: the inverse reads their depth
    (achieved MAE 0.008 mm fit, 0.006 mm calibrated; bound 10×), also at an operating point first met in
    ``predict``, which leaves the fitted state unchanged."""
    rng = np.random.default_rng(0)
    n = 200
    depths = rng.uniform(0, 1.8, n)
    speeds = rng.choice([2000.0, 3000.0], n)
    loads = rng.choice([40.0, 80.0], n)
    X = _table(depths, speeds, loads, 0.005, 1)
    est = PhysicsInverseDepth(mode=mode, features=("a", "b"), forward_model=analytic_forward)
    est.fit(X, np.where(depths < 0.05, 0.0, depths))
    assert sorted(est.grids_) == [(2000.0, 40.0), (2000.0, 80.0), (3000.0, 40.0), (3000.0, 80.0)]
    mae = np.mean(np.abs(est.predict(X) - depths))
    assert mae < 0.08
    unseen = _table(depths[:20], np.full(20, 2500.0), np.full(20, 60.0), 0.005, 2)
    keys = sorted(est.grids_)
    assert np.mean(np.abs(est.predict(unseen) - depths[:20])) < 0.08
    assert sorted(est.grids_) == keys


def test_physics_inverse_validates_its_inputs():
    X = _table([0.0, 0.5, 1.0], [2000.0] * 3, [40.0] * 3, 0.0, 0)
    with pytest.raises(ValueError, match="mode"):
        PhysicsInverseDepth(mode="guess", forward_model=analytic_forward, features=("a", "b")).fit(X)
    with pytest.raises(ValueError, match="depths_mm"):
        PhysicsInverseDepth(depths_mm=(0.1, 0.5, 1.0), forward_model=analytic_forward, features=("a", "b")).fit(X)
    with pytest.raises(ValueError, match="features = 'zz'"):
        PhysicsInverseDepth(features=("zz",), forward_model=analytic_forward).fit(X)
    with pytest.raises(ValueError, match="shape"):
        PhysicsInverseDepth(features=("a",), forward_model=analytic_forward).fit(X)  # forward gives 2 features


def test_physics_inverse_round_trip_through_the_simulator():
    """Forward then inverse with the real simulator: records of the nominal gearbox at 1.2 and
    1.5 mm (40 dB SNR, a noise draw the estimator's grid never saw) are read back within half a
    grid step (achieved 1.21 and 1.50 mm).  Shallower cracks are not used: at 3000 rpm and 60 N m
    the residual kurtosis of two revolutions moves from 2.86 (healthy) to only 3.00 at 0.9 mm."""
    depths = (0.0, 0.9, 1.2, 1.5)
    a, b = (simulated_feature_grid(depths, 3000.0, 60.0, draws=1, snr_db=40.0, random_state=s) for s in (7, 8))
    assert a.shape == (4, 6)
    assert np.all(np.isfinite(a))
    est = PhysicsInverseDepth(depths_mm=depths, draws=1, snr_db=40.0)
    rows = pd.DataFrame(np.vstack([a[0], b[0], a[2], a[3]]), columns=list(est.features))
    rows["op_speed_rpm"], rows["op_load_nm"] = 3000.0, 60.0
    est.fit(rows, np.array([0.0, 0.0, 1.2, 1.5]))
    np.testing.assert_allclose(est.predict(rows.iloc[2:]), [1.2, 1.5], atol=0.15)
