"""The parameters of :class:`~gearbench.envs.gear_inspection.GearInspectionEnv`, in four frozen groups.

* :class:`Costs`: what the events cost and how long they stop the machine;
* :class:`OperatingPoints`: the speed × load grid, how often it changes and the load peaks;
* :class:`Observation`: the monitoring features, the measurement (a :class:`MeasurementSettings`, which
  contains the :class:`gearbench.SimulationSettings`), the inspection's probability of detection and the
  healthy reference draws of the ``simulate`` fidelity;
* :class:`BankSettings`: the feature bank of the ``bank`` fidelity (grid, draws, noise seed, cache).

Each validates on construction (``ValueError``/``TypeError`` naming the field, the value and the allowed
range).  The environment also takes every field as a flat keyword (``gym.make(..., cost_failure=20.0)``),
routed to its group by :func:`split_flat`.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field, fields

from .. import _validate as v
from .. import paths
from .measurement import DEFAULT_FEATURES, MeasurementSettings

INTERPOLATIONS = ("linear", "nearest")


@dataclass(frozen=True)
class Costs:
    """Costs (cost units; per hour for the downtime) and downtimes (h) of the maintenance events, all ≥ 0."""

    cost_inspection: float = 0.05
    cost_replacement: float = 1.0
    cost_failure: float = 10.0
    cost_downtime_per_hour: float = 0.1
    inspection_hours: float = 0.5
    replacement_hours: float = 4.0
    failure_hours: float = 24.0

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, v.non_negative(f.name, getattr(self, f.name)))


@dataclass(frozen=True)
class OperatingPoints:
    """The operating-point grid and its schedule.

    ``speeds_rpm`` (pinion speeds, rpm; fs·60/rpm an integer, checked by the environment against its
    measurement) × ``loads`` (load torques, N m); ``op_change_prob`` in [0, 1], the probability of a new
    operating point at each step; load peaks: ``peak_fraction`` (in [0, 1)) of the load cycles of every
    operating hour run at ``peak_factor`` (in [1, 10]) × the load torque.
    """

    speeds_rpm: tuple = (2000.0, 2400.0, 3000.0)
    loads: tuple = (20.0, 30.0, 40.0)
    op_change_prob: float = 0.1
    peak_factor: float = 3.0
    peak_fraction: float = 0.01

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ("speeds_rpm", "loads"):
            val = getattr(self, name)
            if isinstance(val, (str, bytes)) or not hasattr(val, "__iter__"):
                raise TypeError(f"{name} = {val!r} must be a sequence of numbers")
            set_(self, name, tuple(val))
        set_(self, "op_change_prob", v.real("op_change_prob", self.op_change_prob, lo=0.0, hi=1.0))
        set_(self, "peak_factor", v.real("peak_factor", self.peak_factor, lo=1.0, hi=10.0))
        set_(self, "peak_fraction", v.real("peak_fraction", self.peak_fraction, lo=0.0, hi=1.0, hi_open=True))


@dataclass(frozen=True)
class Observation:
    """What the agent observes: features of a simulated measurement and the inspections' outcomes.

    ``features``: monitoring features (StandardFeatures names, NA4 excluded; checked by the environment);
    ``measurement``: a :class:`MeasurementSettings` or the dict of its keywords (``{"fs": 40e3}``);
    ``pod_a50`` (m), ``pod_beta`` (−): the log-logistic probability of detection of an inspection, > 0;
    ``n_reference``: healthy noise draws of the ``simulate`` fidelity's normalisation, ≥ 1.
    """

    features: tuple = DEFAULT_FEATURES
    measurement: MeasurementSettings = field(default_factory=MeasurementSettings)
    pod_a50: float = 0.3e-3
    pod_beta: float = 0.3
    n_reference: int = 8

    def __post_init__(self):
        set_ = object.__setattr__
        if isinstance(self.features, str):
            raise TypeError(f"features = {self.features!r} must be a sequence of feature names, e.g. "
                            f"({self.features!r},), not one string")
        set_(self, "features", tuple(self.features))
        if not self.features:
            raise ValueError("features = () must name at least one feature")
        m = self.measurement
        if m is None or isinstance(m, dict):
            set_(self, "measurement", MeasurementSettings(**(m or {})))
        elif not isinstance(m, MeasurementSettings):
            raise TypeError(f"measurement must be a MeasurementSettings or a dict, got {type(m).__name__} {m!r}")
        set_(self, "pod_a50", v.positive("pod_a50", self.pod_a50))
        set_(self, "pod_beta", v.positive("pod_beta", self.pod_beta))
        set_(self, "n_reference", v.integer("n_reference", self.n_reference, lo=1))


@dataclass(frozen=True)
class BankSettings:
    """The feature bank of the ``bank`` fidelity (see :class:`~gearbench.envs.measurement.FeatureBank`).

    ``n_depths`` depth grid points (≥ 2), ``n_draws`` noise draws per grid point (≥ 1; a policy tuned on one
    bank meets the same draws again and again, ``gearbench policy eval`` measures what that is worth),
    ``bank_seed`` the seed of its noise, ``cache_dir`` its cache folder (None: memory only; default
    ``<cache folder>/envs``, :func:`gearbench.paths.cache_dir`),
    ``bank_interpolation`` "linear" or "nearest" in depth, ``progress`` a progress bar while building.
    """

    n_depths: int = 53
    n_draws: int = 128
    bank_seed: int = 0
    cache_dir: object = paths.DEFAULT_CACHE
    bank_interpolation: str = "linear"
    progress: bool = True

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "n_depths", v.integer("n_depths", self.n_depths, lo=2))
        set_(self, "n_draws", v.integer("n_draws", self.n_draws, lo=1))
        set_(self, "bank_seed", v.integer("bank_seed", self.bank_seed, lo=0))
        set_(self, "cache_dir", paths.cache_or(self.cache_dir, "envs"))
        v.choice("bank_interpolation", self.bank_interpolation, set(INTERPOLATIONS))


GROUPS = {"costs": Costs, "operating": OperatingPoints, "observation": Observation, "bank": BankSettings}


def split_flat(flat: dict, given: dict) -> dict:
    """The four groups from the given group objects (or None) and flat keywords of their fields.

    ``TypeError`` for a keyword that is no group's field (with the closest names) or that is given twice
    (flat and inside its group object).
    """
    owner = {f.name: g for g, cls in GROUPS.items() for f in fields(cls)}
    routed: dict[str, dict] = {g: {} for g in GROUPS}
    for key, val in flat.items():
        if key not in owner:
            close = difflib.get_close_matches(key, list(owner), n=3)
            hint = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
            raise TypeError(f"GearInspectionEnv got an unexpected keyword argument {key!r}{hint}")
        routed[owner[key]][key] = val
    out = {}
    for g, cls in GROUPS.items():
        obj = given.get(g)
        if obj is not None and not isinstance(obj, cls):
            raise TypeError(f"{g} must be a {cls.__name__} or None, got {type(obj).__name__} {obj!r}")
        if obj is not None and routed[g]:
            raise TypeError(f"{sorted(routed[g])} given both as keywords and inside {g}={cls.__name__}(...)")
        out[g] = obj if obj is not None else cls(**routed[g])
    return out


def as_record(group) -> dict:
    """The fields of a group as a plain dict (the measurement as its flat record)."""
    d = {f.name: getattr(group, f.name) for f in fields(group)}
    if isinstance(group, Observation):
        d["measurement"] = group.measurement.as_dict()
    return d
