"""NA4*: the residual's fourth moment normalised by the healthy baseline variance of the training machines.

NA4* (Decker, Handschuh & Zakrajsek 1994, after Zakrajsek's NA4 of 1993; definitions as restated
by Lebold et al., "Review of vibration analysis methods for gearbox diagnostics and prognostics",
MFPT 2000) is the kurtosis of the residual signal r with its denominator replaced by the variance
of the residual of the gearbox *in good condition* at the same operating point:

    NA4* = m4 / (M̄2)²,   m4 = mean((r − r̄)⁴) of the recording,
                          M̄2 = mean over healthy reference recordings of mean((r − r̄)²)

so that, unlike the kurtosis, NA4* grows when damage raises the residual's overall level as well
as its peakedness.  The benchmark's feature table cannot hold NA4* (a row would depend on other
recordings); this detector computes it from the per-recording moment columns
(``residual_m2``, ``residual_m4``) with M̄2 learnt in ``fit`` from the healthy *training*
recordings of each operating point (speed, load) — never another test recording.

The same construction on the envelope a(t) of the narrowband demodulation around a mesh harmonic
is NB4* (Zakrajsek's NB4 with a healthy baseline): the columns ``demod_dom_am_m2``,
``demod_dom_am_m4`` (registered as ``nb4star``).

An operating point without healthy training recordings (the unseen speed or load of a shift
track) gets M̄2 from a log-linear model of the healthy residual variance in speed and load
(:class:`baselines.condition.ConditionNormalizer`, fitted on the same healthy recordings): the
variance of a linear system's response scales as a power of the load, and the model says how it
moved with the training speeds.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from ._columns import column_index
from ._targets import binary_classes
from .condition import OPERATING_POINT, ConditionNormalizer


class NA4StarDetector(ClassifierMixin, BaseEstimator):
    """Crack detector scoring NA4* = m4 / (M̄2)² with a healthy training baseline per operating point.

    Parameters
    ----------
    m2, m4 : str or int
        Columns of the residual's second and fourth central moments (names when fitted on a
        DataFrame, else indices).
    operating_point : tuple of str or int
        Columns that define an operating point (the baseline is per distinct value of them);
        ``()`` for a single baseline.
    false_alarm : float
        False-alarm rate on the healthy training recordings that sets ``threshold_``.
        ``decision_function`` is NA4* − ``threshold_`` (> 0: alarm, as ``predict``); the offset
        changes no ranking and the benchmark calibrates its own thresholds.  :meth:`na4star`
        gives NA4* itself.

    Attributes
    ----------
    baseline_m2_ : dict
        Operating point (tuple of floats) → M̄2 of the healthy training recordings there.
    """

    _ROUND = 9  # significant digits that identify an operating point

    def __init__(self, m2="residual_m2", m4="residual_m4", operating_point=OPERATING_POINT, false_alarm=0.01):
        self.m2 = m2
        self.m4 = m4
        self.operating_point = operating_point
        self.false_alarm = false_alarm

    def _key(self, op_row) -> tuple:
        return tuple(float(f"{v:.{self._ROUND}g}") for v in op_row)

    def fit(self, X, y):
        X, y = validate_data(self, X, y, dtype=np.float64)
        if not 0 < self.false_alarm < 1:
            raise ValueError(f"false_alarm = {self.false_alarm} is outside the allowed range (0, 1)")
        self.classes_ = binary_classes(self, y)
        self.m2_column_ = column_index(self, self.m2, "m2")
        self.m4_column_ = column_index(self, self.m4, "m4")
        self.op_columns_ = [column_index(self, c, "operating_point") for c in self.operating_point]
        self._check_moments(X)
        healthy = y == self.classes_[0]
        Xh = X[healthy]
        keys = [self._key(r) for r in Xh[:, self.op_columns_]]
        m2 = Xh[:, self.m2_column_]
        self.baseline_m2_ = {k: float(np.mean(m2[[kk == k for kk in keys]])) for k in dict.fromkeys(keys)}
        zero = [k for k, b in self.baseline_m2_.items() if not b > 0]
        if zero:
            raise ValueError(f"m2 = {self.m2!r}: the healthy training recordings at operating point {zero[0]} "
                             "have zero residual variance (no baseline)")
        # the fallback for unseen operating points: log-linear model of the healthy variance
        if self.op_columns_:
            cols = [self.m2_column_, *self.op_columns_]
            self.variance_model_ = ConditionNormalizer(operating_point=tuple(range(1, len(cols)))).fit(Xh[:, cols])
        h = np.sort(self._na4(X[healthy]))
        k = int(np.floor(self.false_alarm * h.size))
        self.threshold_ = float(h[h.size - 1 - k])
        return self

    def _check_moments(self, X):
        for role, column, col in (("m2", self.m2, self.m2_column_), ("m4", self.m4, self.m4_column_)):
            v = X[:, col]
            if np.any(v < 0):
                raise ValueError(f"Negative values in data passed to NA4StarDetector: {role} = {column!r} is a "
                                 f"central moment (>= 0), got {v[v < 0][0]}")

    def baseline(self, X) -> np.ndarray:
        """M̄2 at the operating point of every row of X (seen: the training mean; unseen: the model)."""
        check_is_fitted(self, "baseline_m2_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return self._baseline(X)

    def _baseline(self, X) -> np.ndarray:
        if not self.op_columns_:
            return np.full(X.shape[0], self.baseline_m2_[()])
        out = np.array([self.baseline_m2_.get(self._key(r), np.nan) for r in X[:, self.op_columns_]])
        unseen = np.isnan(out)
        if unseen.any():
            cols = [self.m2_column_, *self.op_columns_]
            out[unseen] = self.variance_model_.expected(X[unseen][:, cols])[:, 0]
            if not np.all(out[unseen] > 0):
                raise ValueError("the healthy variance model extrapolates to M̄2 <= 0 at operating point "
                                 f"{X[unseen][out[unseen] <= 0][0, self.op_columns_].tolist()}")
        return out

    def _na4(self, X) -> np.ndarray:
        return X[:, self.m4_column_] / self._baseline(X) ** 2

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        tags.input_tags.positive_only = True
        return tags

    def na4star(self, X) -> np.ndarray:
        """NA4* of every row of X."""
        check_is_fitted(self, "baseline_m2_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        self._check_moments(X)
        return self._na4(X)

    def decision_function(self, X):
        return self.na4star(X) - self.threshold_

    def predict(self, X):
        s = self.decision_function(X)
        return self.classes_[(s > 0).astype(int)]
