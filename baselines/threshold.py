"""Threshold detectors on a single condition indicator.

The score of a recording is the indicator, oriented so that larger means "more likely cracked"
(the orientation is learned on the training data: the sign of the difference between the cracked
and healthy medians), minus the alarm threshold, which is set on healthy training recordings for
a ``false_alarm`` rate: ``decision_function > 0`` is an alarm, as ``predict`` says (scikit-learn's
convention).  The offset changes no ranking; the benchmark calibrates its own thresholds on the
healthy training and validation scores.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from ._columns import column_index
from ._targets import binary_classes


class ThresholdDetector(ClassifierMixin, BaseEstimator):
    """Alarm when one feature exceeds a threshold set on healthy data.

    Parameters
    ----------
    feature : str or int
        Column name (when fitted on a DataFrame) or index of the indicator.
    false_alarm : float
        False-alarm rate on the healthy training recordings that sets ``threshold_``.
    """

    def __init__(self, feature=0, false_alarm=0.01):
        self.feature = feature
        self.false_alarm = false_alarm

    def fit(self, X, y):
        X, y = validate_data(self, X, y)
        if not 0 < self.false_alarm < 1:
            raise ValueError(f"false_alarm = {self.false_alarm} is outside the allowed range (0, 1)")
        self.classes_ = binary_classes(self, y)
        self.column_ = column_index(self, self.feature, "feature")
        x = X[:, self.column_]
        healthy = y == self.classes_[0]
        self.sign_ = 1.0 if np.median(x[~healthy]) >= np.median(x[healthy]) else -1.0
        h = np.sort(self.sign_ * x[healthy])
        k = int(np.floor(self.false_alarm * h.size))
        self.threshold_ = float(h[h.size - 1 - k])
        return self

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags

    def decision_function(self, X):
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        return self.sign_ * X[:, self.column_] - self.threshold_

    def predict(self, X):
        s = self.decision_function(X)
        return self.classes_[(s > 0).astype(int)]
