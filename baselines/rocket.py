"""MiniRocket / MultiRocket on the synchronous residual, with a ridge read-out (detection and depth).

Input: recordings × angles, the tachometer-aligned synchronous residual of
:mod:`gearbench.bench.signals_input` (``input_kind = "tsa"``).  The transform is the time-series
field's standard strong baseline:

* **MiniRocket** (Dempster, Schmidt & Webb, KDD 2021): 84 fixed length-9 kernels with weights
  {−1, 2}, dilations spread exponentially up to the series length, biases drawn from quantiles of
  the convolution outputs of training examples; one feature per (kernel, dilation, bias): the
  proportion of positive values (PPV).  ``num_kernels`` features in all.
* **MultiRocket** (Tan, Dempster, Bergmeir & Webb, DMKD 2022): the same kernels on the series and
  its first difference, four pooling operators (PPV, mean of positive values, mean of indices of
  positive values, longest stretch of positive values): 8 features per kernel.

Read-out: ridge regression on the features scaled to zero mean and unit column norm on the
training recordings (the scaling of Dempster et al., so their penalty grid α ∈ 10^[-3, 3]
applies), targets ±1 for detection (a ridge classifier; score = the regression output, larger =
more likely cracked) or the depth in mm.  One Cholesky solve per penalty on the training Gram (or
covariance) matrix, whichever is smaller; α is chosen on the validation recordings when ``fit`` gets
them (AUROC for detection, MAE for depth: the tasks' main scores), else by the closed-form
leave-one-recording-out error on the training set.  The chosen penalty is ``alpha_``.

The residual is periodic in the pinion angle and the cracked tooth enters mesh at angle 0, i.e.
at the edge of the row, where half of MiniRocket's kernels see zero padding and the other half
drop the ends: every row is rotated by half a revolution first, which places that tooth mid-row.
A series shorter than 9 angles (MiniRocket's kernel length) is tiled whole periods to 9.

Implementation: ``sktime``'s (``pip install 'gearbench[rocket]'``, sktime >= 1.2; its numba
kernels are compiled with ``cache=True``, about 15 s once per machine).  ``aeon`` (1.6) holds the
same transforms but would downgrade numba 0.68 → 0.63 and numpy 2.4 → 2.3, which our pins and CI
image avoid.  Deterministic: sktime seeds its numba generator from ``random_state`` (an explicit
integer, always given) and the transform runs on one thread.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from ._targets import binary_classes

#: ridge penalties on unit-norm features (Dempster et al.'s range 10^[-3, 3], one per decade)
DEFAULT_ALPHAS = tuple(float(a) for a in np.logspace(-3, 3, 7))
_KERNEL_LENGTH = 9
_VARIANTS = ("minirocket", "multirocket")


def _sktime_transform(variant: str, num_kernels: int, random_state: int):
    try:
        from sktime.transformations.panel.rocket import MiniRocket, MultiRocket
    except ModuleNotFoundError as exc:  # pragma: no cover
        raise ModuleNotFoundError("the ROCKET baselines need sktime: pip install 'gearbench[rocket]' "
                                  "(sktime>=1.2)") from exc
    cls = MiniRocket if variant == "minirocket" else MultiRocket
    return cls(num_kernels=int(num_kernels), random_state=int(random_state), n_jobs=1)


def _panel(X: np.ndarray) -> np.ndarray:
    """Rows rotated by half a revolution (tiled to ≥ 9 angles) as sktime's (n, 1, length) panel."""
    X = np.asarray(X, dtype=np.float32)
    X = np.roll(X, X.shape[1] // 2, axis=1)
    if X.shape[1] < _KERNEL_LENGTH:
        X = np.tile(X, (1, -(-_KERNEL_LENGTH // X.shape[1])))
    return np.ascontiguousarray(X[:, None, :])


class _RidgePath:
    """Ridge regression y ≈ Z w + b for several penalties α on the same centred data.

    The normal equations are solved by Cholesky in the smaller space: when n ≤ p in the dual,
    w = Zcᵀ (Zc Zcᵀ + α I)⁻¹ yc (n × n Gram matrix), else in the primal,
    w = (Zcᵀ Zc + α I)⁻¹ Zcᵀ yc (p × p); the intercept is b = ȳ − z̄ · w.  The leave-one-out mean
    squared error uses the eigen-decomposition of the same matrix, computed on first use:
    e_i / (1 − H_ii − 1/n), H the hat matrix of the centred problem (1/n for the intercept).
    """

    def __init__(self, Z: np.ndarray, y: np.ndarray, overwrite_z: bool = False):
        self.z_mean = Z.mean(axis=0)
        self.y_mean = float(y.mean())
        if overwrite_z:
            Z -= self.z_mean
            self.Zc = Z
        else:
            self.Zc = Z - self.z_mean
        self.yc = y - self.y_mean
        self.n = Z.shape[0]
        self.dual = Z.shape[0] <= Z.shape[1]
        self.G = self.Zc @ self.Zc.T if self.dual else self.Zc.T @ self.Zc
        self.rhs = self.yc if self.dual else self.Zc.T @ self.yc
        self._eig = None

    def coef(self, alpha: float) -> tuple[np.ndarray, float]:
        """(w, b) of the penalty ``alpha``."""
        from scipy.linalg import cho_factor, cho_solve

        A = self.G.copy()
        A[np.diag_indices_from(A)] += alpha
        c = cho_solve(cho_factor(A, overwrite_a=True, check_finite=False), self.rhs, check_finite=False)
        w = self.Zc.T @ c if self.dual else c
        return w, self.y_mean - float(self.z_mean @ w)

    def loo_mse(self, alpha: float) -> float:
        """Mean squared leave-one-out error of the penalty ``alpha``."""
        if self._eig is None:
            lam, Q = np.linalg.eigh(self.G)
            lam = np.clip(lam, 0.0, None)
            self._eig = (lam, Q, Q.T @ self.rhs, None if self.dual else self.Zc @ Q)
        lam, Q, Qty, ZQ = self._eig
        if self.dual:
            shrink = lam / (lam + alpha)
            fitted = Q @ (shrink * Qty)
            h = (Q ** 2) @ shrink
        else:
            inv = 1.0 / (lam + alpha)
            fitted = ZQ @ (inv * Qty)
            h = (ZQ ** 2) @ inv
        denom = np.maximum(1.0 - h - 1.0 / self.n, 1e-12)
        return float(np.mean(((self.yc - fitted) / denom) ** 2))


class _RocketBase(BaseEstimator):
    input_kind = "tsa"

    def __init__(self, variant="minirocket", num_kernels=10_000, alphas=DEFAULT_ALPHAS, random_state=0):
        self.variant = variant
        self.num_kernels = num_kernels
        self.alphas = alphas
        self.random_state = random_state

    def _check_params(self):
        if self.variant not in _VARIANTS:
            raise ValueError(f"variant = {self.variant!r} is not one of {list(_VARIANTS)}")
        if not isinstance(self.num_kernels, (int, np.integer)) or self.num_kernels < 84:
            raise ValueError(f"num_kernels = {self.num_kernels!r} must be an integer >= 84 (MiniRocket's "
                             "84 base kernels)")
        alphas = np.asarray(self.alphas, dtype=float)
        if alphas.ndim != 1 or alphas.size == 0 or not np.all(np.isfinite(alphas)) or np.any(alphas <= 0):
            raise ValueError(f"alphas = {self.alphas!r} must be a non-empty sequence of finite penalties > 0")
        return np.sort(alphas)[::-1]  # strongest first: ties go to the stronger penalty

    def __setstate__(self, state):
        # sktime's numba kernels take writeable arrays: a copy loaded read-only (memory-mapped) is copied
        self.__dict__.update(state)
        tr = state.get("transform_")
        for name in ("parameters", "parameter", "parameter1"):  # MiniRocket's, MultiRocket's
            params = getattr(tr, name, None)
            if isinstance(params, tuple):
                setattr(tr, name, tuple(np.array(p) if isinstance(p, np.ndarray) and not p.flags.writeable else p
                                        for p in params))

    def _features(self, X) -> np.ndarray:
        Z = np.array(self.transform_.transform(_panel(X)), dtype=np.float64)
        Z -= self.feature_mean_
        Z /= self.feature_norm_
        return Z

    def _fit(self, X, t, X_val, val_score):
        """Fit the transform and the ridge read-out on (X, t); choose α by ``val_score`` or LOO."""
        alphas = self._check_params()
        self.transform_ = _sktime_transform(self.variant, self.num_kernels, self.random_state)
        Z = np.array(self.transform_.fit_transform(_panel(X)), dtype=np.float64)
        self.feature_mean_ = Z.mean(axis=0)
        Z -= self.feature_mean_
        norm = np.sqrt(np.einsum("ij,ij->j", Z, Z))
        self.feature_norm_ = np.where(norm > 0, norm, 1.0)
        Z /= self.feature_norm_
        path = _RidgePath(Z, t, overwrite_z=True)
        if X_val is not None:
            Zv = self._features(X_val)
            solutions = [path.coef(a) for a in alphas]
            crit = [val_score(Zv @ w + b) for w, b in solutions]
            self.alpha_selection_ = "validation"
        else:
            solutions = None
            crit = [-path.loo_mse(a) for a in alphas]
            self.alpha_selection_ = "leave-one-out"
        self.alpha_scores_ = dict(zip(alphas.tolist(), [float(c) for c in crit], strict=True))
        best = int(np.argmax(crit))
        self.alpha_ = float(alphas[best])
        self.coef_, self.intercept_ = solutions[best] if solutions else path.coef(self.alpha_)
        self.n_rocket_features_ = int(self.coef_.size)
        return self

    def _raw(self, X) -> np.ndarray:
        check_is_fitted(self, "coef_")
        X = validate_data(self, X, reset=False, dtype=np.float32)
        return self._features(X) @ self.coef_ + self.intercept_


class MiniRocketDetector(ClassifierMixin, _RocketBase):
    """Crack detector: ridge classifier on the (Mini|Multi)Rocket features; score larger = cracked.

    Parameters
    ----------
    variant : {"minirocket", "multirocket"}
    num_kernels : int
        Kernels of the transform (rounded down to a multiple of 84 by sktime); MiniRocket gives
        one feature per kernel, MultiRocket eight.
    alphas : sequence of float
        Ridge penalties on unit-norm features; the one chosen is ``alpha_``.
    random_state : int
        Seed of the transform's bias sampling.
    """

    task_kinds = ("detect",)

    def fit(self, X, y, X_val=None, y_val=None):
        """Fit on (X, y); ``X_val, y_val`` (optional, both or neither) choose the penalty by AUROC."""
        X, y = validate_data(self, X, y, dtype=np.float32)
        self.classes_ = binary_classes(self, y)
        t = np.where(y == self.classes_[1], 1.0, -1.0)
        score = None
        if (X_val is None) != (y_val is None):
            raise ValueError("X_val and y_val must be given together")
        if X_val is not None:
            X_val = validate_data(self, X_val, reset=False, dtype=np.float32)
            pos = np.asarray(y_val) == self.classes_[1]
            if pos.all() or not pos.any():  # AUROC undefined: fall back to the squared error
                tv = np.where(pos, 1.0, -1.0)
                score = lambda s: -float(np.mean((s - tv) ** 2))  # noqa: E731
            else:
                from sklearn.metrics import roc_auc_score

                score = lambda s: float(roc_auc_score(pos, s))  # noqa: E731
        return self._fit(X, t, X_val, score)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags

    def decision_function(self, X):
        return self._raw(X)

    def predict(self, X):
        s = self.decision_function(X)
        return self.classes_[(s > 0).astype(int)]


class MiniRocketDepthRegressor(RegressorMixin, _RocketBase):
    """Crack-depth regressor (mm): ridge regression on the (Mini|Multi)Rocket features.

    Parameters as :class:`MiniRocketDetector`; with ``X_val, y_val`` the penalty minimises the
    validation MAE (mm).
    """

    task_kinds = ("depth",)

    def fit(self, X, y, X_val=None, y_val=None):
        X, y = validate_data(self, X, y, dtype=np.float32, y_numeric=True)
        if (X_val is None) != (y_val is None):
            raise ValueError("X_val and y_val must be given together")
        score = None
        if X_val is not None:
            X_val = validate_data(self, X_val, reset=False, dtype=np.float32)
            yv = np.asarray(y_val, dtype=float)
            score = lambda p: -float(np.mean(np.abs(p - yv)))  # noqa: E731
        return self._fit(X, np.asarray(y, dtype=float), X_val, score)

    def predict(self, X):
        return self._raw(X)
