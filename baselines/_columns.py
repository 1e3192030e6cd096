"""Resolving a column parameter (a name when fitted on a DataFrame, else an index) of our estimators."""

from __future__ import annotations


def column_index(estimator, column, role: str) -> int:
    """Index of ``column`` in the data ``estimator`` was fitted on (after ``validate_data``).

    Raises ValueError naming ``role`` (the parameter), the value and the allowed columns or range.
    """
    if isinstance(column, str):
        names = [str(n) for n in getattr(estimator, "feature_names_in_", [])]
        if column not in names:
            raise ValueError(f"{role} = {column!r} is not a column of the training data "
                             f"(columns: {names[:8]}{'...' if len(names) > 8 else ''})")
        return names.index(column)
    n = estimator.n_features_in_
    if not 0 <= int(column) < n:
        raise ValueError(f"{role} = {column} is outside the allowed range [0, {n}): X has n_features = {n}")
    return int(column)
