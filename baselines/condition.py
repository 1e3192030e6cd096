"""Condition-normalised features: the domain-adaptation baseline of the speed and load shift tracks.

Every condition indicator of a healthy gearbox depends on the operating point: the mesh force,
hence every vibration amplitude, grows with the load, and the dynamic response changes with the
speed.  A detector trained at some speeds and loads meets that dependence as a shift at an unseen
one.  The classical remedy of condition monitoring under varying operating conditions is to
normalise each indicator by a model of its *healthy* dependence on the operating point, learnt
on the training machines, and to detect on the deviation from it (e.g. Bartelmus & Zimroz,
"A new feature for monitoring the condition of gearboxes in non-stationary operating
conditions", MSSP 23 (2009) 1528–1534: an indicator's dependence on load as the diagnostic):

    multiplicative:  z_j = (f_j / μ_j(v, T) − 1) / σ_j,   log μ_j = β_jᵀ d(v, T) + c_j
    additive:        z_j = (f_j − β_jᵀ d(v, T)) / σ_j,     d(v, T) = [1, log v, log T]

The multiplicative (power-law, f ∝ v^b T^c; scale-free indicators such as kurtosis get b ≈ c ≈ 0)
model serves an indicator positive on every healthy training recording: β_j is the least-squares
fit of log f_j, c_j makes the healthy ratios f_j / μ_j average 1 and σ_j is their standard
deviation, so a test value of zero or below is still mapped (no logarithm of test data).  Any
other indicator gets the additive model (β_j the least-squares fit of f_j, σ_j the residuals'
standard deviation).  Both are fitted on the healthy training recordings only.  An
operating-point column that is constant on them is left out of d (nothing to learn).  The
detector then sees only the z_j, not the operating point itself, so it cannot key on a speed it
never saw.

Why this and not AdaBN or CORAL on the CNN: those adapt transductively to the statistics of a
batch of test recordings, so a score depends on which other recordings are scored with it, and
the benchmark's alarm thresholds — calibrated on healthy training and validation scores, which an
adapted model would have to score in the *source* normalisation — would no longer transfer.
This normaliser is a function of a recording and its operating point only: deployable on a single
recording at a new speed, with the threshold set on the training machines, and it extrapolates
(log-linear in speed and load) instead of needing the test data.  It cannot help on the SNR and
scenario shifts (neither is an observed operating condition); there it is the same classifier
on healthy-standardised features.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.utils.validation import check_is_fitted, validate_data

from ._columns import column_index

OPERATING_POINT = ("op_speed_rpm", "op_load_nm")


class ConditionNormalizer(TransformerMixin, BaseEstimator):
    """Indicators normalised by a log-linear model of their healthy dependence on the operating point.

    Parameters
    ----------
    operating_point : tuple of str or int
        Columns of the operating point (names when fitted on a DataFrame, else indices); they are
        the regressors and are dropped from the output.
    log_positive : bool
        Use the multiplicative model for indicators positive on every healthy training recording.

    Attributes
    ----------
    coef_ : ndarray (n_output_features, n_regressors)
        β of every output indicator (regressors: intercept, then ``regressors_``; the intercept
        of a multiplicative indicator includes c).
    scale_ : ndarray
        σ of every output indicator.
    logged_ : ndarray of bool
        Which indicators have the multiplicative model.
    regressors_ : list of str
        The operating-point columns that vary on the healthy training recordings, with their
        transform (``log(...)`` or plain).

    ``fit(X, y)``: the healthy reference is the rows of the smallest label of y (0 = healthy);
    ``fit(X)`` uses every row.
    """

    def __init__(self, operating_point=OPERATING_POINT, log_positive=True):
        self.operating_point = operating_point
        self.log_positive = log_positive

    def _op_columns(self) -> list[int]:
        out = [column_index(self, col, "operating_point") for col in self.operating_point]
        if len(set(out)) != len(out):
            raise ValueError(f"operating_point = {self.operating_point!r} names a column twice")
        return out

    def _design(self, op: np.ndarray) -> np.ndarray:
        cols = [np.ones(op.shape[0])]
        for k, use_log in zip(self.op_used_, self.op_log_, strict=True):
            v = op[:, k]
            if use_log:
                if np.any(v <= 0):
                    bad = v[v <= 0][0]
                    raise ValueError(f"operating point column {self.regressors_[len(cols) - 1]}: value {bad} "
                                     "must be > 0 (the model is log-linear in it)")
                v = np.log(v)
            cols.append(v)
        return np.column_stack(cols)

    def fit(self, X, y=None):
        X = validate_data(self, X, dtype=np.float64)
        op_cols = self._op_columns()
        self.features_ = np.array([j for j in range(X.shape[1]) if j not in op_cols], dtype=int)
        if self.features_.size == 0:
            raise ValueError(f"X has n_features = {X.shape[1]}: no indicator column besides the operating "
                             f"point {self.operating_point!r}")
        if y is None:
            ref = np.ones(X.shape[0], bool)
        else:
            y = np.asarray(y)
            if y.shape != (X.shape[0],):
                raise ValueError(f"y has shape {y.shape}, expected ({X.shape[0]},)")
            ref = y == np.unique(y)[0]
        Xr = X[ref]
        names = self._all_names()
        self.op_columns_, self.op_log_, self.regressors_ = [], [], []
        for j in op_cols:
            v = Xr[:, j]
            if np.ptp(v) == 0:
                continue
            use_log = bool(np.all(v > 0))
            self.op_columns_.append(j)
            self.op_log_.append(use_log)
            self.regressors_.append(f"log({names[j]})" if use_log else names[j])
        D = self._design(Xr)
        if Xr.shape[0] <= D.shape[1]:
            raise ValueError(f"ConditionNormalizer needs more than {D.shape[1]} healthy reference recordings "
                             f"(one per regressor), got n_samples = {Xr.shape[0]}")
        F = Xr[:, self.features_]
        self.logged_ = np.all(F > 0, axis=0) if self.log_positive else np.zeros(F.shape[1], bool)
        G = np.where(self.logged_, np.log(np.where(F > 0, F, 1.0)), F)
        beta, *_ = np.linalg.lstsq(D, G, rcond=None)
        self.coef_ = beta.T
        lg = self.logged_
        ratio = F[:, lg] / np.exp(D @ beta[:, lg])
        self.coef_[lg, 0] += np.log(ratio.mean(axis=0))  # healthy ratios average 1
        dev = self._deviation(F, D)
        sd = np.sqrt((dev ** 2).sum(axis=0) / (F.shape[0] - D.shape[1]))
        ref_size = np.where(self.logged_, 1.0, np.abs(F).max(axis=0) + 1e-300)
        self.scale_ = np.where(sd > 1e-12 * ref_size, sd, 1.0)
        return self

    def _design(self, X: np.ndarray) -> np.ndarray:
        """Design row d = [1, log v, log T] (the varying operating-point columns) for every row of X."""
        cols = [np.ones(X.shape[0])]
        for j, use_log, name in zip(self.op_columns_, self.op_log_, self.regressors_, strict=True):
            v = X[:, j]
            if use_log:
                if np.any(v <= 0):
                    raise ValueError(f"operating point {name[4:-1]}: value {v[v <= 0][0]} must be > 0 "
                                     "(the healthy model is log-linear in it)")
                v = np.log(v)
            cols.append(v)
        return np.column_stack(cols)

    def _expected(self, D: np.ndarray) -> np.ndarray:
        mu = D @ self.coef_.T
        mu[:, self.logged_] = np.exp(mu[:, self.logged_])
        return mu

    def _deviation(self, F: np.ndarray, D: np.ndarray) -> np.ndarray:
        mu = self._expected(D)
        dev = F - mu
        lg = self.logged_
        dev[:, lg] = F[:, lg] / mu[:, lg] - 1.0
        if not np.all(np.isfinite(dev)):
            j = int(np.flatnonzero(~np.all(np.isfinite(dev), axis=0))[0])
            raise FloatingPointError(f"indicator {self.get_feature_names_out()[j]!r}: the healthy model "
                                     "over- or underflows at this operating point")
        return dev

    def expected(self, X) -> np.ndarray:
        """Healthy expectation μ_j of every output indicator at the operating point of each row of X."""
        check_is_fitted(self, "coef_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return self._expected(self._design(X))

    def transform(self, X):
        check_is_fitted(self, "coef_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return self._deviation(X[:, self.features_], self._design(X)) / self.scale_

    def _all_names(self) -> list[str]:
        return [str(n) for n in getattr(self, "feature_names_in_", [f"x{j}" for j in range(self.n_features_in_)])]

    def get_feature_names_out(self, input_features=None):
        check_is_fitted(self, "coef_")
        names = self._all_names()
        return np.asarray([names[j] for j in self.features_], dtype=object)


def condition_normalised(random_state=0, classifier="logreg", C=1.0, learning_rate=0.1, max_iter=200,
                         operating_point=OPERATING_POINT):
    """Detector on condition-normalised indicators: :class:`ConditionNormalizer` then a classifier.

    ``classifier = "logreg"`` (L2 logistic regression, ``C``) or ``"hgb"`` (histogram gradient
    boosting, ``learning_rate``, ``max_iter``): on normalised indicators a tree model no longer
    meets values outside its training range at a new speed, a linear one gains a multiplicative
    (log-linear) condition correction instead of an additive one.
    """
    if classifier == "logreg":
        clf = LogisticRegression(C=C, max_iter=5000, random_state=random_state)
    elif classifier == "hgb":
        clf = HistGradientBoostingClassifier(max_iter=max_iter, learning_rate=learning_rate,
                                             random_state=random_state)
    else:
        raise ValueError(f"classifier = {classifier!r} is not one of ['hgb', 'logreg']")
    return make_pipeline(ConditionNormalizer(operating_point=operating_point), clf)
