"""Physics-based crack-depth estimators: invert the simulator instead of learning from labels.

Both estimators simulate a nominal gearbox (the preset, no unit variability) along one
propagation scenario on a depth grid, at every operating point (speed, load) they meet, with
measurement noise at ``snr_db`` averaged over ``draws`` noise draws, and compute the same feature
table as the benchmark (:class:`gearbench.features.StandardFeatures`).  The training labels are
not used: ``fit`` only learns the spread of each feature over the healthy training recordings,
used to weigh the features.

* ``mode="calibrated"`` — the seed's idea (Paper VI): the relation between one indicator and the
  depth along the scenario is a calibration curve; a record's depth is read off the curve
  (monotone envelope, linear interpolation).
* ``mode="fit"`` — model-based fit: the depth whose simulated feature vector is nearest to the
  record's (squared distance in units of the healthy spread), refined by a parabola through the
  best grid point and its neighbours.

The simulations of the operating points met in ``fit`` are kept (``grids_``); an operating point
first met in ``predict`` (a shift track) is simulated there and not kept (``predict`` changes no
state).  ``forward_model`` replaces the simulator by any callable with the same contract (the
tests use an analytic one).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from ._columns import column_index

DEFAULT_DEPTHS_MM = tuple(round(0.1 * k, 3) for k in range(19))
DEFAULT_FEATURES = ("residual_kurtosis", "residual_rms", "residual_crest_factor", "difference_fm4",
                    "tsa_kurtosis", "raw_kurtosis")
OPERATING_POINT = ("op_speed_rpm", "op_load_nm")


def simulated_feature_grid(depths_mm, speed_rpm: float, load_nm: float, *, features=DEFAULT_FEATURES,
                           scenario="depth_and_length", snr_db=20.0, draws=4, fs=50e3, revolutions=2, preset="A",
                           model="6dof", random_state=0) -> np.ndarray:
    """Features (depths × features) of the nominal gearbox along ``scenario``, mean over noise draws.

    The benchmark's own feature extractor (:class:`gearbench.features.StandardFeatures`) on
    ``draws`` noisy copies (``snr_db``) of one simulation per depth at (``speed_rpm``, ``load_nm``).
    """
    import math

    import gearbench as gb
    from gearbench.features import StandardFeatures
    from gearbench.signals import add_noise

    system = gb.presets.get(preset).with_(speed_p=speed_rpm * 2 * math.pi / 60, load_torque=load_nm)
    w = system.pinion.face_width
    dmax = max(depths_mm) * 1e-3
    cracks = [None if d == 0 else gb.crack.along(scenario, d * 1e-3, face_width=w, max_depth=dmax)
              for d in depths_mm]
    settings = gb.SimulationSettings(model=model, revolutions=revolutions + 1, drop_revolutions=1,
                                     fs=fs, points_per_mesh=50, n_slices=10)
    recs = gb.simulate(system, cracks, settings)
    spr = round(float(fs * 60 / speed_rpm))
    rng = np.random.default_rng([random_state, int(speed_rpm), int(load_nm * 1000)])
    x = np.stack([add_noise(r.yp[: revolutions * spr], snr_db, rng) for r in recs for _ in range(draws)])
    fe = StandardFeatures(fs=fs, shaft_frequency=speed_rpm / 60.0, n_teeth=system.pinion.n_teeth)
    f = fe.fit(x).transform(x)
    names = [str(n) for n in fe.get_feature_names_out()]
    missing = [c for c in features if c not in names]
    if missing:
        raise ValueError(f"features: {missing} are not computed by StandardFeatures ({names})")
    cols = [names.index(c) for c in features]
    return f[:, cols].reshape(len(recs), draws, len(cols)).mean(axis=1)


class PhysicsInverseDepth(RegressorMixin, BaseEstimator):
    """Crack depth (mm) from the simulator's feature-vs-depth relation along a scenario.

    Parameters
    ----------
    scenario : str
        Propagation scenario assumed for the inversion.
    mode : {"fit", "calibrated"}
    features : tuple of str or int
        Feature columns used (names when fitted on a DataFrame, else indices; ``mode="calibrated"``
        uses the first).  With the simulator they must be names of
        :class:`gearbench.features.StandardFeatures`.
    depths_mm : tuple of float
        Depth grid of the simulations (mm).
    snr_db, draws, fs, revolutions, preset, model : simulation settings.
    operating_point : (str or int, str or int)
        Columns of the speed (rpm) and load (N m).
    forward_model : callable or None
        ``forward_model(depths_mm, speed_rpm, load_nm) -> array (n_depths, n_features)``, the
        features of a healthy-to-cracked series at that operating point; ``None``: the simulator
        (:func:`simulated_feature_grid` with this estimator's settings).
    random_state : int
        Seed of the simulated measurement noise.
    """

    task_kinds = ("depth",)

    def __init__(self, scenario="depth_and_length", mode="fit", features=DEFAULT_FEATURES,
                 depths_mm=DEFAULT_DEPTHS_MM, snr_db=20.0, draws=4, fs=50e3,
                 revolutions=2, preset="A", model="6dof", operating_point=OPERATING_POINT, forward_model=None,
                 random_state=0):
        self.scenario = scenario
        self.mode = mode
        self.features = features
        self.depths_mm = depths_mm
        self.snr_db = snr_db
        self.draws = draws
        self.fs = fs
        self.revolutions = revolutions
        self.preset = preset
        self.model = model
        self.operating_point = operating_point
        self.forward_model = forward_model
        self.random_state = random_state

    @staticmethod
    def _key(speed_rpm: float, load_nm: float) -> tuple:
        return (round(float(speed_rpm), 6), round(float(load_nm), 6))

    def _simulate(self, key) -> np.ndarray:
        depths = tuple(float(d) for d in self.depths_mm)
        if self.forward_model is not None:
            grid = np.asarray(self.forward_model(np.asarray(depths), *key), dtype=float)
        else:
            grid = simulated_feature_grid(depths, *key, features=tuple(self.features), scenario=self.scenario,
                                          snr_db=self.snr_db, draws=self.draws, fs=self.fs,
                                          revolutions=self.revolutions, preset=self.preset, model=self.model,
                                          random_state=self.random_state)
        if grid.shape != (len(depths), len(self.features)) or not np.all(np.isfinite(grid)):
            raise ValueError(f"forward model at operating point {key}: expected finite values of shape "
                             f"{(len(depths), len(self.features))}, got shape {grid.shape}")
        return grid

    def fit(self, X, y=None):
        """Learn the healthy spread of each feature and simulate the operating points of X.

        Healthy spread: rows with y == 0 (all rows without y); the depth labels are not used.
        """
        if self.mode not in ("fit", "calibrated"):
            raise ValueError(f"mode = {self.mode!r} is not one of ['calibrated', 'fit']")
        depths = np.asarray(self.depths_mm, dtype=float)
        if depths.ndim != 1 or depths.size < 3 or np.any(np.diff(depths) <= 0) or depths[0] != 0:
            raise ValueError(f"depths_mm = {self.depths_mm!r} must start at 0 and increase (>= 3 values)")
        if len(self.features) == 0:
            raise ValueError("features: at least one feature column is needed")
        if len(self.operating_point) != 2:
            raise ValueError(f"operating_point = {self.operating_point!r} must name the speed and load columns")
        if y is None:
            X = validate_data(self, X, dtype=np.float64)
            healthy = np.ones(X.shape[0], bool)
        else:
            X, y = validate_data(self, X, y, dtype=np.float64, y_numeric=True)
            healthy = y == 0
            if not healthy.any():
                healthy = np.ones(X.shape[0], bool)
        if self.forward_model is None and not all(isinstance(c, str) for c in self.features):
            raise ValueError(f"features = {self.features!r}: the simulator needs feature names")
        self.feature_columns_ = [column_index(self, c, "features") for c in self.features]
        self.op_columns_ = [column_index(self, c, "operating_point") for c in self.operating_point]
        f = X[:, self.feature_columns_]
        self.scale_ = np.std(f[healthy], axis=0) + 1e-12 * np.abs(f).mean(axis=0) + 1e-300
        self.grids_ = {}
        for row in X[:, self.op_columns_]:
            key = self._key(*row)
            if key not in self.grids_:
                self.grids_[key] = self._simulate(key)
        return self

    def predict(self, X):
        check_is_fitted(self, "scale_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        depths = np.asarray(self.depths_mm, dtype=float)
        f = X[:, self.feature_columns_]
        grids = dict(self.grids_)  # operating points new to predict are simulated here and not kept
        out = np.empty(X.shape[0])
        for i, (fi, op) in enumerate(zip(f, X[:, self.op_columns_], strict=True)):
            key = self._key(*op)
            if key not in grids:
                grids[key] = self._simulate(key)
            grid = grids[key]
            if self.mode == "calibrated":
                curve = np.maximum.accumulate(grid[:, 0])
                out[i] = float(np.interp(fi[0], curve, depths))
                continue
            d2 = (((fi[None, :] - grid) / self.scale_[None, :]) ** 2).sum(axis=1)
            k = int(np.argmin(d2))
            if 0 < k < depths.size - 1:
                y0, y1, y2 = d2[k - 1], d2[k], d2[k + 1]
                den = y0 - 2 * y1 + y2
                step = 0.5 * (y0 - y2) / den if den > 0 else 0.0
                h = 0.5 * (depths[k + 1] - depths[k - 1])
                out[i] = float(np.clip(depths[k] + np.clip(step, -1, 1) * h, depths[0], depths[-1]))
            else:
                out[i] = depths[k]
        return out
