"""Checking the labels of our binary crack detectors (healthy 0 / cracked 1)."""

from __future__ import annotations

import numpy as np
from sklearn.utils.multiclass import check_classification_targets, type_of_target


def binary_classes(estimator, y) -> np.ndarray:
    """The two classes of ``y`` (sorted), after scikit-learn's target checks.

    Raises ValueError for continuous or multiclass targets (the message scikit-learn's estimator checks
    expect for binary-only classifiers) and for training data of a single class, naming the estimator.
    """
    check_classification_targets(y)
    if type_of_target(y, input_name="y", raise_unknown=True) == "multiclass":
        raise ValueError("Only binary classification is supported (healthy 0 / cracked 1).")
    classes = np.unique(y)
    if classes.size != 2:
        raise ValueError(f"{type(estimator).__name__} needs healthy (0) and cracked (1) training recordings, "
                         f"got {classes.size} class")
    return classes
