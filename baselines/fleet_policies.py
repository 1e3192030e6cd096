"""Maintenance policies of ``gearbench/GearFleet-v0`` (a fleet with a shared crew and spare stock).

Every policy acts on a batch of fleets at once (:meth:`FleetPolicy.act_batch`: observations (E, D) →
actions (E, n_units)), so that it runs on :class:`gearbench.envs.vector.GearFleetVectorEnv`; ``act`` serves
the scalar environment through the same code.  Registered with :mod:`gearbench.envs.policies` (``env =
"gearbench/GearFleet-v0"``) on import of :mod:`baselines.policies`.

``fleet_run_to_failure``   full load, never inspect or replace (down units are repaired when the crew and a
                           spare are free).
``fleet_age_replacement``  replace a unit whose pinion has run ``age_hours``.
``fleet_condition``        the heuristic family: per unit an EWMA (weight ``smoothing``) of feature ratio
                           ``feature``; above ``derate_threshold`` run derated (lowest load); above
                           ``threshold`` inspect (repeated until the crew serves it); a find of depth ≥
                           ``depth_threshold`` triggers a replacement (repeated until served; the unit runs
                           derated while it waits), a find below it or nothing found restarts the average;
                           ``age_hours`` adds an age replacement, ``inspect_every`` a periodic inspection
                           (operating hours since the last inspection or replacement), once the pinion
                           has run ``inspect_from_age`` hours.
``fleet_true_state``       reference that sees the true crack depths (the environment's state): derate at
                           depth ≥ ``derate_depth``, replace at depth ≥ ``replace_depth`` (m).  Perfect
                           information about the depth, not about the future: an optimistic bound for any
                           policy that sees only the features, not the POMDP optimum.

Parameters are tuned by grid search on the tuning episodes (``PARAM_GRIDS``).
"""

from __future__ import annotations

import itertools

import numpy as np

from gearbench.envs import FLEET_ENV_ID
from gearbench.envs.policies import Policy, register

FULL, DERATE, INSPECT, REPLACE = 0, 2, 3, 4


class FleetPolicy(Policy):
    """Base class: batched decisions on fleets (see the module doc)."""

    name = "fleet_policy"
    uses_state = False  # True: act_batch needs the true depths (a reference)

    def bind(self, env):
        self.env = env.unwrapped if hasattr(env, "unwrapped") else env
        self.model = m = self.env.model
        self.n_units, self.width = m.n_units, m.unit_width
        self.f = {name: m.field(name) for name in m.unit_fields}
        self._state_for = None
        return self

    def units(self, obs: np.ndarray) -> np.ndarray:
        """The unit blocks of observations (E, D) as (E, n_units, width)."""
        return obs[:, :self.n_units * self.width].reshape(len(obs), self.n_units, self.width)

    def start(self, n_envs: int) -> None:
        """Reset the per-unit memory for ``n_envs`` fleets."""

    def forget(self, rows: np.ndarray) -> None:
        """Reset the memory of fleets ``rows`` (bool mask) at the start of their episodes."""

    def decide(self, obs: np.ndarray, depth: np.ndarray | None) -> np.ndarray:
        """Actions (E, n_units) after observations (E, D) (``depth``: true depths, references only)."""
        raise NotImplementedError

    def act_batch(self, obs: np.ndarray, depth: np.ndarray | None = None) -> np.ndarray:
        """Actions (E, n_units) for observations (E, D); episode starts (time fraction 0) reset the memory."""
        obs = np.asarray(obs)
        if self._state_for != len(obs):
            self.start(len(obs))
            self._state_for = len(obs)
        fresh = obs[:, -1] == 0.0
        if fresh.any():
            self.forget(fresh)
        return self.decide(obs, depth)

    def reset(self, obs, info) -> None:
        self._state_for = None

    def act(self, obs, info):
        depth = info.get("depth") if isinstance(info, dict) else None
        return self.act_batch(np.asarray(obs)[None], None if depth is None else np.asarray(depth)[None])[0]


def unit_view(model, obs: np.ndarray, prev_age: np.ndarray):
    """The per-gearbox blocks of a batch of fleet observations, for the learned policies' transforms.

    Returns ``(u, age, new, x)``: ``u`` (envs, units, unit width) float64, ``age`` the hours since replacement,
    ``new`` where a gearbox was replaced or the episode restarted since ``prev_age`` (its running averages
    restart), ``x`` the log of the monitoring features (floored at 1e-6).
    """
    n = len(obs)
    u = obs[:, :model.n_units * model.unit_width].reshape(n, model.n_units, model.unit_width).astype(np.float64)
    age = u[:, :, model.field("hours_since_replacement")]
    new = (age < prev_age) | (obs[:, -1:] == 0.0)
    x = np.log(np.maximum(u[:, :, :len(model.features)], 1e-6))
    return u, age, new, x


class EwmaInputs:
    """Base of the learned policies' input transforms: per-gearbox running averages restarted on a new pinion.

    ``ewma_shape``: the trailing shape of the averages per gearbox (the features, times the weights).
    :meth:`advance` reads one batch of observations (:func:`unit_view`), zeroes the averages of the gearboxes
    that restarted and returns ``(u, age, x)``; the subclass updates ``self._ew`` and builds its input.
    """

    ewma_shape: tuple = ()

    def __init__(self, model):
        self.m = model
        self.nf = len(model.features)

    def start(self, n_envs: int) -> None:
        """Zero the averages of ``n_envs`` fleets."""
        self._ew = np.zeros((n_envs, self.m.n_units, *self.ewma_shape))
        self._age = np.zeros((n_envs, self.m.n_units))

    def advance(self, obs: np.ndarray):
        """(u, age, x) of :func:`unit_view` for observations (E, D), the restarted averages zeroed."""
        if not hasattr(self, "_ew") or len(self._ew) != len(obs):
            self.start(len(obs))
        u, age, new, x = unit_view(self.m, obs, self._age)
        self._age = age
        self._ew[new] = 0.0
        return u, age, x


class FleetRunToFailure(FleetPolicy):
    """Full load, never inspect or replace."""

    name = "fleet_run_to_failure"

    def decide(self, obs, depth):
        return np.zeros((len(obs), self.n_units), dtype=np.int64)


class FleetAgeReplacement(FleetPolicy):
    """Replace a unit when its pinion has run ``age_hours`` (h)."""

    name = "fleet_age_replacement"

    def __init__(self, age_hours: float = 300.0):
        self.age_hours = float(age_hours)

    def decide(self, obs, depth):
        u = self.units(obs)
        return np.where(u[:, :, self.f["hours_since_replacement"]] >= self.age_hours, REPLACE, FULL)

    def params(self):
        return {"age_hours": self.age_hours}


class FleetCondition(FleetPolicy):
    """EWMA alarm → inspect → replace on a confirmed find, derate on a lower alarm (see the module doc)."""

    name = "fleet_condition"

    def __init__(self, feature: str = "residual_rms", threshold: float = 1.1, smoothing: float = 1.0,
                 depth_threshold: float = 0.0, derate_threshold: float = np.inf, age_hours: float = np.inf,
                 inspect_every: float = np.inf, inspect_from_age: float = 0.0):
        self.feature = feature
        self.threshold = float(threshold)
        self.smoothing = float(smoothing)
        self.depth_threshold = float(depth_threshold)
        self.derate_threshold = float(derate_threshold)
        self.age_hours = float(age_hours)
        self.inspect_every = float(inspect_every)
        self.inspect_from_age = float(inspect_from_age)

    def bind(self, env):
        super().bind(env)
        if self.feature not in self.f:
            raise ValueError(f"feature = {self.feature!r} is not one of the observed {list(self.f)}")
        return self

    def start(self, n_envs):
        shape = (n_envs, self.n_units)
        self._ewma = np.ones(shape)
        self._want_inspect = np.zeros(shape, dtype=bool)
        self._want_replace = np.zeros(shape, dtype=bool)
        self._age = np.zeros(shape)

    def forget(self, rows):
        self._ewma[rows] = 1.0
        self._want_inspect[rows] = False
        self._want_replace[rows] = False
        self._age[rows] = 0.0

    def decide(self, obs, depth):
        u = self.units(obs)
        f = self.f
        age = u[:, :, f["hours_since_replacement"]]
        new = (age < self._age) | (u[:, :, f["down"]] > 0.5)  # a new pinion (or a broken one)
        self._age = age
        self._ewma[new] = 1.0
        self._want_inspect[new] = False
        self._want_replace[new] = False
        insp = u[:, :, f["inspection"]]
        served = insp > -0.5
        found = (insp > 0.5) & (u[:, :, f["inspected_depth"]] >= self.depth_threshold)
        self._want_inspect[served] = False
        self._ewma[served & ~found] = 1.0
        self._want_replace |= found
        a = self.smoothing
        x = u[:, :, f[self.feature]]
        self._ewma = np.where(served | new, self._ewma, (1 - a) * self._ewma + a * x)
        due = (u[:, :, f["hours_since_inspection"]] >= self.inspect_every) & (age >= self.inspect_from_age)
        alarm = ((self._ewma > self.threshold) | due) & ~self._want_replace
        self._want_inspect |= alarm
        self._want_replace |= age >= self.age_hours
        act = np.where(self._ewma > self.derate_threshold, DERATE, FULL)
        act = np.where(self._want_inspect, INSPECT, act)
        return np.where(self._want_replace, REPLACE, act).astype(np.int64)

    def params(self):
        return {"feature": self.feature, "threshold": self.threshold, "smoothing": self.smoothing,
                "depth_threshold": self.depth_threshold, "derate_threshold": self.derate_threshold,
                "age_hours": self.age_hours, "inspect_every": self.inspect_every,
                **({"inspect_from_age": self.inspect_from_age} if self.inspect_from_age else {})}


class FleetTrueState(FleetPolicy):
    """Reference that sees the true depths: derate at ``derate_depth``, replace at ``replace_depth`` (m)."""

    name = "fleet_true_state"
    uses_state = True

    def __init__(self, derate_depth: float = 0.2e-3, replace_depth: float = 0.6e-3):
        self.derate_depth = float(derate_depth)
        self.replace_depth = float(replace_depth)

    def decide(self, obs, depth):
        if depth is None:
            raise ValueError("fleet_true_state needs the true depths (info['depth'] or the vector env's depth)")
        act = np.where(depth >= self.derate_depth, DERATE, FULL)
        return np.where(depth >= self.replace_depth, REPLACE, act).astype(np.int64)

    def params(self):
        return {"derate_depth": self.derate_depth, "replace_depth": self.replace_depth}


def _grid(**axes) -> list[dict]:
    keys = list(axes)
    return [dict(zip(keys, values, strict=True)) for values in itertools.product(*axes.values())]


INF = float("inf")
#: Tuning grids (hours, metres, feature ratios).
PARAM_GRIDS = {
    "fleet_age_replacement": _grid(age_hours=(50, 100, 150, 200, 300, 400, 600, 1000)),
    "fleet_condition": _grid(feature=("residual_rms",), threshold=(1.03, 1.05, 1.1, 1.2), smoothing=(1.0, 0.5),
                             depth_threshold=(0.0,), derate_threshold=(1.02, INF), age_hours=(300, INF),
                             inspect_every=(24, 48, 96, INF)),
    "fleet_true_state": _grid(derate_depth=(0.05e-3, 0.1e-3, 0.2e-3, 0.4e-3, INF),
                              replace_depth=(0.2e-3, 0.4e-3, 0.6e-3, 1.0e-3, 1.5e-3)),
}
#: Grids of ``GearFleet-v1`` where they differ: its inspections are cheaper (a partial stand-still), so the
#: periodic inspection reaches shorter intervals, and may start only once the pinion has run a while (the
#: Weibull initiation hazard grows with the age).
V1_PARAM_GRIDS = {
    "fleet_condition": _grid(feature=("residual_rms",), threshold=(1.03, 1.05, 1.1, 1.2), smoothing=(1.0, 0.5),
                             depth_threshold=(0.0,), derate_threshold=(1.02, INF), age_hours=(300, INF),
                             inspect_every=(6, 12, 24, 48, INF), inspect_from_age=(0.0, 100.0)),
}
POLICIES = (FleetRunToFailure, FleetAgeReplacement, FleetCondition, FleetTrueState)

for _cls in POLICIES:
    register(_cls.name, _cls, param_grid=PARAM_GRIDS.get(_cls.name), env=FLEET_ENV_ID,
             kind="reference" if _cls.uses_state else "heuristic",
             description=(_cls.__doc__ or "").split("\n")[0])
