"""Maintenance decision rules for ``gearbench/GearInspection-v0``.

Registered with :mod:`gearbench.envs.policies` on import; discovered through the
``gearbench.policies`` entry point.

Every rule reads the observation by name (``self.idx``, set by :meth:`Policy.bind`).  Heuristics:

``run_to_failure``        never inspect or replace.
``periodic_replacement``  replace when the pinion has run ``interval_hours``.
``periodic_inspection``   inspect when ``every_hours`` have run since the last inspection / replacement;
                          replace at the next step if a crack of depth ≥ ``depth_threshold`` was found.
``feature_threshold``     replace when an exponentially weighted moving average (weight ``smoothing`` of the
                          newest value) of one monitored feature ratio exceeds ``threshold``.
``feature_inspection``    the same alarm, but it triggers an inspection; replace only if the inspection
                          finds a crack of depth ≥ ``depth_threshold``.

Their parameters are tuned by grid search on the tuning seeds (``PARAM_GRIDS``; see
:func:`gearbench.envs.evaluation.tune`).  Importing this module also registers the belief-state
reference (:mod:`baselines.belief`) and the learned policies (:mod:`baselines.rl`).
"""

from __future__ import annotations

import itertools

import numpy as np
from numba import njit

from gearbench.envs.gear_inspection import INSPECT, KEEP, REPLACE
from gearbench.envs.policies import Policy, register

#: Codes of the rules in the batched kernel (:func:`rule_act`).
RULES = ("run_to_failure", "periodic_replacement", "periodic_inspection", "feature_threshold", "feature_inspection")


@njit(cache=True)
def rule_reset(obs, st, model):
    """Start an episode: the EWMA at 1 (the healthy mean)."""
    st[0] = 1.0


@njit(cache=True)
def rule_act(obs, failed, last_action, last_hours, st, model):
    """The rules of this module as one numba function (``model`` = ((code, n_features, feature), params)).

    Line by line the ``act`` of each class; observation values are compared in float32 like NumPy compares
    a float32 scalar with a Python float.
    """
    code, nf, f = model[0][0], model[0][1], model[0][2]
    p = model[1]
    if code == 0:
        return KEEP
    if code == 1:
        return REPLACE if obs[nf + 2] >= np.float32(p[0]) else KEEP
    if code == 2:
        if obs[nf + 4] > 0.5 and obs[nf + 5] >= np.float32(p[1]):
            return REPLACE
        return INSPECT if obs[nf + 3] >= np.float32(p[0]) else KEEP
    if failed or last_action == REPLACE:
        st[0] = 1.0
    if code == 4 and obs[nf + 4] > 0.5 and obs[nf + 5] >= np.float32(p[3]):
        st[0] = 1.0
        return REPLACE
    a = p[2]
    st[0] = (1 - a) * st[0] + a * np.float64(obs[f])
    if st[0] > p[1]:  # the alarm: restart the average
        st[0] = 1.0
        return REPLACE if code == 3 else INSPECT
    return KEEP


def _rule(policy, *params, feature: int = 0):
    from gearbench.envs.rollout import BatchRule

    head = np.array([RULES.index(policy.name), len(policy.env.features), feature], dtype=np.int64)
    return BatchRule(rule_act, rule_reset, (head, np.array(params, dtype=np.float64)), 1)


class RunToFailure(Policy):
    """Never inspect or replace."""

    name = "run_to_failure"

    def act(self, obs, info) -> int:
        return KEEP

    def batch_rule(self):
        return _rule(self)


class PeriodicReplacement(Policy):
    """Replace when ``hours_since_replacement`` ≥ ``interval_hours`` (h)."""

    name = "periodic_replacement"

    def __init__(self, interval_hours: float = 100.0):
        self.interval_hours = float(interval_hours)

    def act(self, obs, info) -> int:
        return REPLACE if obs[self.idx["hours_since_replacement"]] >= self.interval_hours else KEEP

    def params(self):
        return {"interval_hours": self.interval_hours}

    def batch_rule(self):
        return _rule(self, self.interval_hours)


class PeriodicInspection(Policy):
    """Inspect every ``every_hours`` (h) of operation; replace after a find of depth ≥ ``depth_threshold`` (m)."""

    name = "periodic_inspection"

    def __init__(self, every_hours: float = 12.0, depth_threshold: float = 0.0):
        self.every_hours = float(every_hours)
        self.depth_threshold = float(depth_threshold)

    def act(self, obs, info) -> int:
        if obs[self.idx["inspection"]] > 0.5 and obs[self.idx["inspected_depth"]] >= self.depth_threshold:
            return REPLACE
        return INSPECT if obs[self.idx["hours_since_inspection"]] >= self.every_hours else KEEP

    def params(self):
        return {"every_hours": self.every_hours, "depth_threshold": self.depth_threshold}

    def batch_rule(self):
        return _rule(self, self.every_hours, self.depth_threshold)


class FeatureThreshold(Policy):
    """Replace when the EWMA of feature ratio ``feature`` exceeds ``threshold`` (−)."""

    name = "feature_threshold"

    def __init__(self, feature: str = "residual_rms", threshold: float = 1.1, smoothing: float = 1.0):
        self.feature = feature
        self.threshold = float(threshold)
        self.smoothing = float(smoothing)

    def bind(self, env):
        super().bind(env)
        if self.feature not in self.idx:
            raise ValueError(f"feature = {self.feature!r} is not one of the observed {list(self.idx)}")
        return self

    def reset(self, obs, info):
        self._ewma = 1.0

    def act(self, obs, info) -> int:
        if info.get("failed") or info.get("action") == REPLACE:
            self._ewma = 1.0  # a new pinion
        return REPLACE if self._alarm(obs) else KEEP

    def _alarm(self, obs) -> bool:
        """Update the EWMA of the feature ratio; True (and restart the average) above the threshold."""
        a = self.smoothing
        self._ewma = (1 - a) * self._ewma + a * float(obs[self.idx[self.feature]])
        if self._ewma > self.threshold:
            self._ewma = 1.0
            return True
        return False

    def params(self):
        return {"feature": self.feature, "threshold": self.threshold, "smoothing": self.smoothing}

    def batch_rule(self):
        return _rule(self, 0.0, self.threshold, self.smoothing, getattr(self, "depth_threshold", 0.0),
                     feature=self.idx[self.feature])


class FeatureInspection(FeatureThreshold):
    """Inspect on an EWMA alarm of a feature ratio; replace when the inspection finds a deep crack.

    Inspect when the EWMA of feature ratio ``feature`` exceeds ``threshold``; replace at the next step
    if the inspection finds a crack of depth ≥ ``depth_threshold`` (m), otherwise restart the average
    (an alarm confirmed by inspection before the costly replacement).
    """

    name = "feature_inspection"

    def __init__(self, feature: str = "residual_rms", threshold: float = 1.1, smoothing: float = 1.0,
                 depth_threshold: float = 0.0):
        super().__init__(feature, threshold, smoothing)
        self.depth_threshold = float(depth_threshold)

    def act(self, obs, info) -> int:
        if info.get("failed") or info.get("action") == REPLACE:
            self._ewma = 1.0
        if obs[self.idx["inspection"]] > 0.5 and obs[self.idx["inspected_depth"]] >= self.depth_threshold:
            self._ewma = 1.0
            return REPLACE
        return INSPECT if self._alarm(obs) else KEEP

    def params(self):
        return {**super().params(), "depth_threshold": self.depth_threshold}


def _grid(**axes) -> list[dict]:
    keys = list(axes)
    return [dict(zip(keys, values, strict=True)) for values in itertools.product(*axes.values())]


#: Tuning grids (hours, metres, feature ratios).
FEATURES = ("residual_rms", "residual_kurtosis", "difference_fm4")
PARAM_GRIDS = {
    "periodic_replacement": _grid(interval_hours=(25, 50, 75, 100, 150, 200, 300, 400, 600, 1000)),
    "periodic_inspection": _grid(every_hours=(2, 4, 8, 16, 32, 64),
                                 depth_threshold=(0.0, 0.2e-3, 0.4e-3, 0.8e-3)),
    "feature_threshold": _grid(feature=FEATURES, threshold=(1.02, 1.03, 1.05, 1.08, 1.12, 1.2, 1.35, 1.6),
                               smoothing=(1.0, 0.5, 0.25)),
    "feature_inspection": _grid(feature=FEATURES, threshold=(1.01, 1.02, 1.03, 1.05, 1.08, 1.12, 1.2),
                                smoothing=(1.0, 0.5, 0.25), depth_threshold=(0.0, 0.4e-3)),
}
HEURISTICS = (RunToFailure, PeriodicReplacement, PeriodicInspection, FeatureThreshold, FeatureInspection)

for _cls in HEURISTICS:
    register(_cls.name, _cls, param_grid=PARAM_GRIDS.get(_cls.name), description=(_cls.__doc__ or "").split("\n")[0])

from . import belief, fleet_belief, fleet_belief_cem, fleet_belief_dagger, fleet_cem, fleet_policies, fleet_rl, rl  # noqa: E402,F401  (they register the belief-state references, the fleet policies and the learned policies)
