"""``gearbench/GearFleet-v0``: a fleet of cracking gearboxes sharing one maintenance crew and a spare-part stock.

Each of ``n_units`` gearboxes carries a pinion whose tooth-root crack goes through the initiation period and
the threshold-aware Paris-law growth with load peaks of ``gearbench/GearInspection-v0``
(:mod:`gearbench.envs.degradation`, the same :class:`~gearbench.envs.degradation.CrackGrowth` and growth
tables), observed through the same precomputed vibration features
(:class:`~gearbench.envs.measurement.FeatureBank`, linear in depth between grid depths of one noise draw).
What the fleet adds: the operator chooses the load (derating slows the crack: the root stress and the load
peaks fall with the torque, and below the arrest depth of the derated peaks a crack stops; but the
production falls with the torque), the load and the speed set what the features show (the bank holds
every operating point), one crew serves at most ``crew_size`` units per step and a replacement takes a spare
from a base stock of ``spares`` parts, each re-ordered on use and back after ``lead_time`` steps.

MDP
---
=============  ===========================================================================================
state          per unit: crack depth (m), age and initiation time (h), Paris C, initial flaw, speed index,
               load of the last run, down flag (broken, waiting), hours since replacement / inspection;
               fleet: the ``spares`` re-order timers (steps), the step counter.  Hidden: depth, C,
               initiation time (seen only through the features and inspections).
observation    ``Box`` float32, ``n_units`` × (``len(features)`` + 7) + 3 values, per unit (``u`` = unit):
               features (ratio to the healthy mean at that operating point, −), speed (Hz), load of the last
               run (N m), hours since replacement (h), hours since inspection (h), inspection this step
               (−1 none, 0 nothing found, 1 found), inspected depth (m, 0 if none), down (0/1); then spares
               on hand (−), steps until the next spare arrives (0: none on order), step / horizon (−).
               ``observation_names`` lists them ("residual_rms_0", ..., "spares_on_hand", ...).
action         ``MultiDiscrete([5] * n_units)``: 0 run at full load (largest of ``loads``), 1 run at the
               second load, 2 run at the third (derate), 3 inspect (the unit stands still for
               ``inspection_hours``, by default the whole step; when they are shorter and nothing is found it
               runs the rest of the step at full load, a find keeps it stopped for the step),
               4 replace preventively (stands still; needs the crew and a spare).  The crew serves first
               the down units (corrective replacement, automatic), then replacements, then inspections, each
               in unit order; a request the crew or the stock cannot serve runs the unit at the lowest load
               (counted as ``unserved``).  A down unit stays down until it is served.
transition     op point: each unit's speed is redrawn with probability ``op_change_prob`` per step; a running
               unit runs ``step_hours`` at its load, the first ``peak_fraction`` of the cycles at
               ``peak_factor`` × the torque (:class:`~gearbench.envs.degradation.CrackState`); breaking at
               the failure depth stops it (down).  Inspection: found with PoD(a) = 1/(1 + (a/a50)^(−1/β)).
cost           per step, summed over units: ``cost_inspection`` per inspection, ``cost_replacement`` per
               replacement, ``cost_failure`` per breakage, and the lost production
               ``price_per_hour`` × (``step_hours`` − hours run × load / full load) (a unit that stands still,
               is down or is being repaired loses the whole step).  Reward = −cost (cost units).
horizon        ``horizon`` steps (truncation; never terminated).
=============  ===========================================================================================

Random streams
--------------
Four counter-based streams per episode (SplitMix64 of the episode key and (stream, unit, counter), see
:mod:`gearbench.envs._fleet_kernels`): material draws (counter = the unit's pinion number), operating
point and inspection outcome (counter = step), measurement noise draw (counter = step).  So two policies run
on the same seed see the same pinions, the same speeds and the same noise draws at the same step, whatever
they did before (common random numbers).  The episode key is drawn from ``self.np_random`` at ``reset``.

Feature bank
------------
The bank of the default measurement (noise seed 0, the bank of ``GearInspection-v0``) is shipped
(``gearbench/data/featurebanks/``, read with its metadata and digest checked, see
:mod:`gearbench.envs.measurement`); any other is built once (about a minute) and cached under ``cache_dir``
(``<cache folder>/envs`` by default, :func:`gearbench.paths.cache_dir`) by the hash of everything that
determines it (:meth:`FeatureBank.spec`).  ``bank_seed`` selects
the noise of the bank: tune on one, evaluate on others.

This module is the pure-Python reference implementation (one fleet); :mod:`gearbench.envs.vector` steps many
fleets in one numba kernel and equals this class step for step.
"""

from __future__ import annotations

import math
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .. import _validate as v
from .. import paths, presets
from . import _fleet_kernels as k
from .degradation import CrackGrowth, CrackState, EpisodeMaterial, root_stress
from .measurement import DEFAULT_FEATURES, FeatureBank, MeasurementSettings, available_features, check_speeds

N_ACTIONS = 5
ACTION_NAMES = ("full_load", "derate_1", "derate_2", "inspect", "replace")


class FleetModel:
    """Validated parameters, growth tables, feature bank and kernel arrays of one fleet configuration.

    Parameters: see :class:`GearFleetEnv`.
    """

    def __init__(self, n_units: int = 4, preset: str = "A", scenario: str = "depth_and_length",
                 step_hours: float = 2.0, horizon: int = 500, speeds_rpm=(2000.0, 2400.0, 3000.0),
                 loads=(20.0, 30.0, 40.0), op_change_prob: float = 0.1, peak_factor: float = 3.0,
                 peak_fraction: float = 0.01, cost_inspection: float = 0.05, cost_replacement: float = 1.0,
                 cost_failure: float = 10.0, price_per_hour: float = 0.1, crew_size: int = 1, spares: int = 1,
                 lead_time: int = 24, pod_a50: float = 0.3e-3, pod_beta: float = 0.3,
                 inspection_hours: float | None = None, growth: dict | None = None,
                 features=DEFAULT_FEATURES, measurement: dict | None = None, n_depths: int = 53,
                 n_draws: int = 128, bank_seed: int = 0, cache_dir=paths.DEFAULT_CACHE, progress: bool = False):
        self.n_units = v.integer("n_units", n_units, lo=1, hi=1024)
        self.system = presets.get(preset)
        self.step_hours = v.positive("step_hours", step_hours)
        self.horizon = v.integer("horizon", horizon, lo=1)
        self.op_change_prob = v.real("op_change_prob", op_change_prob, lo=0.0, hi=1.0)
        self.peak_factor = v.real("peak_factor", peak_factor, lo=1.0, hi=10.0)
        self.peak_fraction = v.real("peak_fraction", peak_fraction, lo=0.0, hi=1.0, hi_open=True)
        self.cost_inspection = v.non_negative("cost_inspection", cost_inspection)
        self.cost_replacement = v.non_negative("cost_replacement", cost_replacement)
        self.cost_failure = v.non_negative("cost_failure", cost_failure)
        self.price_per_hour = v.non_negative("price_per_hour", price_per_hour)
        self.crew_size = v.integer("crew_size", crew_size, lo=1, hi=self.n_units)
        self.spares = v.integer("spares", spares, lo=1, hi=64)
        self.lead_time = v.integer("lead_time", lead_time, lo=0, hi=10_000)
        self.pod_a50 = v.positive("pod_a50", pod_a50)
        self.pod_beta = v.positive("pod_beta", pod_beta)
        self.inspection_hours = (self.step_hours if inspection_hours is None else
                                 v.real("inspection_hours", inspection_hours, lo=0.0, hi=self.step_hours,
                                        lo_open=True))
        self.settings = MeasurementSettings(**(measurement or {}))
        self.speeds_rpm = check_speeds(speeds_rpm, self.settings.fs)
        lo = tuple(sorted(v.positive("loads", t) for t in loads))
        if len(lo) != 3 or len(set(lo)) != 3:
            raise ValueError(f"loads = {tuple(loads)!r} must hold three different positive torques (N m): "
                             "full load and two derated levels")
        self.loads = lo
        self.growth = CrackGrowth.for_system(self.system, scenario=scenario, **(growth or {}))
        allowed = available_features(self.system.pinion.n_teeth)
        features = tuple(features)
        if not features or any(f not in allowed for f in features):
            raise ValueError(f"features = {features!r}: each must be one of {allowed} (at least one)")
        self.features = features
        self.n_depths = v.integer("n_depths", n_depths, lo=2)
        self.n_draws = v.integer("n_draws", n_draws, lo=1)
        self.bank_seed = v.integer("bank_seed", bank_seed, lo=0)
        self.bank = FeatureBank.get(self.system, self.growth, self.settings, self.speeds_rpm, self.loads,
                                    n_depths=self.n_depths, n_draws=self.n_draws, feature_names=self.features,
                                    seed=self.bank_seed, cache_dir=paths.cache_or(cache_dir, "envs"),
                                    progress=progress)
        # growth tables: nominal stress of load l at index l, its peak stress at n_loads + l
        stresses = [root_stress(self.system, t) for t in self.loads]
        stresses += [root_stress(self.system, t * self.peak_factor) for t in self.loads]
        self.stresses = tuple(stresses)
        self.tables: dict = {}
        st = CrackState(self.growth, None, self.tables)
        tabs = [st.table(s) for s in stresses]
        n = max(len(t.depths) for t in tabs)
        self.tdep = np.zeros((len(tabs), n))
        self.tg = np.zeros((len(tabs), n))
        self.tlen = np.array([len(t.depths) for t in tabs], dtype=np.int64)
        for i, t in enumerate(tabs):
            self.tdep[i, :len(t.depths)] = t.depths
            self.tg[i, :len(t.g)] = t.g
        self.arrest = np.array([t.arrest_depth for t in tabs])
        self.fail = np.array([t.failure_depth for t in tabs])
        self.grows = np.array([int(t.grows) for t in tabs], dtype=np.int64)
        self.cph = np.array([60.0 * s for s in self.speeds_rpm])
        self.speeds_hz = np.array([s / 60.0 for s in self.speeds_rpm])
        self.load_arr = np.array(self.loads)
        self.action_load = np.array([2, 1, 0], dtype=np.int64)  # action 0, 1, 2 → load index
        self.feat_cols = np.arange(len(self.features), dtype=np.int64)
        self.values = self.bank.values
        self.values_by_draw = np.ascontiguousarray(self.values.transpose(0, 2, 1, 3))  # the kernel's layout
        self.dd = float(self.bank.depths[1] - self.bank.depths[0])
        g = self.growth
        par = {"step_hours": self.step_hours, "peak_fraction": self.peak_fraction,
               "op_change_prob": self.op_change_prob, "pod_a50": self.pod_a50, "pod_beta": self.pod_beta,
               "cost_inspection": self.cost_inspection, "cost_replacement": self.cost_replacement,
               "cost_failure": self.cost_failure, "price_per_hour": self.price_per_hour,
               "lead_time": self.lead_time, "crew_size": self.crew_size, "paris_c_median": g.paris_c_median,
               "paris_c_log_std": g.paris_c_log_std, "initial_depth_median": g.initial_depth_median,
               "initial_depth_log_std": g.initial_depth_log_std, "a_min": g.a_min,
               "critical_depth": g.critical_depth, "initiation_scale_hours": g.initiation_scale_hours,
               "initiation_shape": g.initiation_shape, "horizon": self.horizon, "bank_depth_step": self.dd,
               "inspection_hours": self.inspection_hours}
        self.par = np.array([float(par[name]) for name in k.PAR])
        self.unit_fields = (*self.features, "speed", "load", "hours_since_replacement", "hours_since_inspection",
                            "inspection", "inspected_depth", "down")
        self.fleet_fields = ("spares_on_hand", "steps_to_next_spare", "time_fraction")
        self.unit_width = len(self.unit_fields)
        self.obs_dim = self.n_units * self.unit_width + len(self.fleet_fields)

    def observation_names(self) -> list[str]:
        """Names of the observation entries, unit fields suffixed ``_u``."""
        return [f"{f}_{u}" for u in range(self.n_units) for f in self.unit_fields] + list(self.fleet_fields)

    def field(self, name: str) -> int:
        """Offset of unit field ``name`` inside a unit's block of the observation."""
        if name not in self.unit_fields:
            raise ValueError(f"field = {name!r} is not one of {self.unit_fields}")
        return self.unit_fields.index(name)

    def spaces(self):
        """(observation space, action space) of one fleet."""
        hmax = self.horizon * self.step_hours
        inf = np.inf
        nf = len(self.features)
        unit_lo = [0.0] * nf + [min(self.speeds_hz), self.loads[0], 0.0, 0.0, -1.0, 0.0, 0.0]
        unit_hi = [inf] * nf + [max(self.speeds_hz), self.loads[-1], hmax, hmax, 1.0, self.growth.critical_depth,
                                1.0]
        low = np.array(unit_lo * self.n_units + [0.0, 0.0, 0.0], dtype=np.float32)
        high = np.array(unit_hi * self.n_units + [self.spares, self.lead_time, 1.0], dtype=np.float32)
        return spaces.Box(low, high, dtype=np.float32), spaces.MultiDiscrete([N_ACTIONS] * self.n_units)


def check_actions(action, n_units: int) -> np.ndarray:
    """The action as an int64 array of shape (n_units,) with values in 0..4 (``TypeError`` / ``ValueError``)."""
    a = np.asarray(action)
    if a.dtype.kind not in "iu":
        raise TypeError(f"action = {action!r} has dtype {a.dtype}, not an integer array; allowed: integers 0..4")
    if a.shape != (n_units,):
        raise ValueError(f"action has shape {a.shape}, expected ({n_units},) (one action per unit)")
    if a.min() < 0 or a.max() >= N_ACTIONS:
        raise ValueError(f"action = {a.tolist()!r} holds values outside the allowed range 0..4 "
                         f"({', '.join(ACTION_NAMES)})")
    return a.astype(np.int64)


class GearFleetEnv(gym.Env):
    """A fleet of cracking gearboxes with a shared crew and spare stock (see the module doc).

    Parameters
    ----------
    n_units : int
        Gearboxes in the fleet, 1..1024.
    preset, scenario : str
        Gear set (:func:`gearbench.presets.get`) and crack scenario, as in ``GearInspection-v0``.
    step_hours : float
        Hours per step (h), > 0.
    horizon : int
        Steps per episode, ≥ 1.
    speeds_rpm, loads : sequences of float
        Speeds (rpm) drawn by the operation; three load torques (N m): the largest is full load.
    op_change_prob, peak_factor, peak_fraction : float
        Speed-change probability per step and unit; load peaks (see ``GearInspection-v0``).
    cost_inspection, cost_replacement, cost_failure : float
        Costs of the events (cost units), ≥ 0.
    price_per_hour : float
        Value of one hour of full-load production (cost units / h), ≥ 0.
    crew_size, spares, lead_time : int
        Units the crew can serve per step; base stock of spare pinions; re-order lead time (steps).
    pod_a50, pod_beta : float
        Log-logistic probability of detection (m, −).
    inspection_hours : float or None
        Stand-still of an inspection (h), in (0, ``step_hours``]; None: the whole step.
    growth, features, measurement, n_depths, n_draws, bank_seed, cache_dir, progress :
        Crack growth parameters, observed features and feature bank (see ``GearInspection-v0``).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, render_mode=None, **params):
        if render_mode is not None:
            raise ValueError(f"render_mode = {render_mode!r} is not one of [None]")
        self.render_mode = None
        self.model = m = FleetModel(**params)
        self.observation_space, self.action_space = m.spaces()
        self.observation_names = m.observation_names()
        self._tables = m.tables
        self._key = None

    # ------------------------------------------------------------------ helpers (pure Python)
    def _u(self, stream, unit, counter, sub=0) -> float:
        return k.uniform_py(self._key, stream, unit, counter, sub)

    def _new_pinion(self, u: int) -> None:
        m, g = self.model, self.model.growth
        n = self._pinions[u]
        u1, u2, u3, u4, w = (self._u(k.MATERIAL, u, n, s) for s in range(5))
        z1 = math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)
        z2 = math.sqrt(-2.0 * math.log(1.0 - u3)) * math.cos(2.0 * math.pi * u4)
        c = g.paris_c_median * math.exp(g.paris_c_log_std * z1)
        a0 = g.initial_depth_median * math.exp(g.initial_depth_log_std * z2)
        a0 = min(max(a0, g.a_min), 0.5 * g.critical_depth)
        t = (g.initiation_scale_hours * (-math.log(1.0 - w)) ** (1.0 / g.initiation_shape)
             if g.initiation_scale_hours > 0 else 0.0)
        self._crack[u] = CrackState(g, EpisodeMaterial(c, a0, t), m.tables)
        self._pinions[u] = n + 1
        self._since_repl[u] = self._since_insp[u] = 0.0
        self._down[u] = False
        del m

    def _features(self, u: int, counter: int) -> np.ndarray:
        m = self.model
        op = self._speed[u] * len(m.loads) + self._load[u]
        j = min(int(self._u(k.MEASUREMENT, u, counter) * m.n_draws), m.n_draws - 1)
        table = m.values[op]
        x = self._crack[u].depth / m.dd
        i = int(x)
        if i >= m.n_depths - 1:
            return table[-1, j]
        w = x - i
        return table[i, j] * (1.0 - w) + table[i + 1, j] * w

    def _obs(self, counter: int) -> np.ndarray:
        m = self.model
        nf = len(m.features)
        obs = np.empty(m.obs_dim, dtype=np.float32)
        for u in range(m.n_units):
            b = u * m.unit_width
            obs[b:b + nf] = self._features(u, counter)
            obs[b + nf:b + m.unit_width] = (m.speeds_hz[self._speed[u]], m.loads[self._load[u]], self._since_repl[u],
                                            self._since_insp[u], self._insp[u], self._found[u], float(self._down[u]))
        on_hand = sum(1 for t in self._timers if t == 0)
        nxt = min((t for t in self._timers if t > 0), default=0)
        obs[-3:] = (on_hand, nxt, self._t / m.horizon)
        return obs

    def _info(self, **kw) -> dict:
        info = {"depth": np.array([c.depth for c in self._crack]), "down": np.array(self._down),
                "failures": self._counts[0], "replacements": self._counts[1], "inspections": self._counts[2],
                "unserved": self._counts[3], "step": self._t}
        info.update(kw)
        return info

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: new pinions, random speeds, the whole spare stock on hand."""
        super().reset(seed=seed)
        m = self.model
        self._key = int(self.np_random.integers(0, 2**63))
        n_u = m.n_units
        self._pinions = [0] * n_u
        self._crack = [None] * n_u
        self._since_repl = [0.0] * n_u
        self._since_insp = [0.0] * n_u
        self._down = [False] * n_u
        self._speed = [min(int(self._u(k.OPERATING, u, 0, 1) * len(m.speeds_rpm)), len(m.speeds_rpm) - 1)
                       for u in range(n_u)]
        self._load = [int(m.action_load[0])] * n_u
        self._insp = [-1] * n_u
        self._found = [0.0] * n_u
        self._timers = [0] * m.spares
        self._counts = [0, 0, 0, 0]
        self._t = 0
        for u in range(n_u):
            self._new_pinion(u)
        return self._obs(0), self._info()

    def _run(self, u: int, lvl: int, hours: float) -> tuple[bool, float]:
        m = self.model
        crack, cph = self._crack[u], m.cph[self._speed[u]]
        hp = hours * m.peak_fraction
        failed, run = False, 0.0
        if hp > 0.0:
            failed, run = crack.advance(hp, cph, m.stresses[len(m.loads) + lvl])
        if not failed:
            failed, rest = crack.advance(hours - hp, cph, m.stresses[lvl])
            run += rest
        return failed, run

    def step(self, action):
        """Apply one action per unit; return (obs, −cost, False, truncated, info)."""
        if self._key is None:
            raise RuntimeError("call reset() before step()")
        m = self.model
        a = check_actions(action, m.n_units)
        c = self._t + 1
        hours, price = m.step_hours, m.price_per_hour
        self._timers = [t - 1 if t > 0 else 0 for t in self._timers]
        on_hand = sum(1 for t in self._timers if t == 0)
        for u in range(m.n_units):
            if self._u(k.OPERATING, u, c, 0) < m.op_change_prob:
                self._speed[u] = min(int(self._u(k.OPERATING, u, c, 1) * len(m.speeds_rpm)), len(m.speeds_rpm) - 1)
        cap = m.crew_size
        service = [0] * m.n_units
        for u in range(m.n_units):
            if self._down[u] and cap > 0 and on_hand > 0:
                service[u], cap, on_hand = 1, cap - 1, on_hand - 1
        for u in range(m.n_units):
            if not self._down[u] and a[u] == k.REPLACE_ACTION:
                if cap > 0 and on_hand > 0:
                    service[u], cap, on_hand = 2, cap - 1, on_hand - 1
                else:
                    service[u] = -1
        for u in range(m.n_units):
            if not self._down[u] and a[u] == k.INSPECT_ACTION:
                if cap > 0:
                    service[u], cap = 3, cap - 1
                else:
                    service[u] = -1
        cost = 0.0
        for u in range(m.n_units):
            self._insp[u], self._found[u] = -1, 0.0
            sv = service[u]
            if sv in (1, 2):
                cost += m.cost_replacement + price * hours
                self._counts[1] += 1
                self._timers[self._timers.index(0)] = m.lead_time
                self._new_pinion(u)
                continue
            if self._down[u]:
                cost += price * hours
                continue
            run_hours = hours
            if sv == 3:
                self._counts[2] += 1
                depth = self._crack[u].depth
                pod = 1.0 / (1.0 + (depth / m.pod_a50) ** (-1.0 / m.pod_beta)) if depth > 0.0 else 0.0
                hit = depth > 0.0 and self._u(k.INSPECTION, u, c) < pod
                self._insp[u], self._found[u] = (1 if hit else 0), (depth if hit else 0.0)
                self._since_insp[u] = 0.0
                run_hours = hours - m.inspection_hours
                if run_hours <= 0.0 or hit:  # the inspection takes the whole step, or a find keeps it stopped
                    cost += m.cost_inspection + price * hours
                    continue
                cost += m.cost_inspection
                lvl = int(m.action_load[0])  # the rest of the step at full load
            elif sv == -1:
                self._counts[3] += 1
                lvl = int(m.action_load[2])
            else:
                lvl = int(m.action_load[a[u]])
            self._load[u] = lvl
            failed, run = self._run(u, lvl, run_hours)
            cost += price * (hours - run * m.loads[lvl] / m.loads[-1])
            self._since_repl[u] += run
            self._since_insp[u] += run
            if failed:
                cost += m.cost_failure
                self._counts[0] += 1
                self._down[u] = True
        self._t = c
        return self._obs(c), -cost, False, self._t >= m.horizon, self._info(cost=cost)


#: Defaults of ``gearbench/GearFleet-v1`` that differ from ``GearFleet-v0`` (see :class:`GearFleetV1Env`).
V1_DEFAULTS = {"pod_a50": 0.15e-3, "inspection_hours": 0.5}


class GearFleetV1Env(GearFleetEnv):
    """``gearbench/GearFleet-v1``: the ``GearFleet-v0`` fleet, inspected by eddy current (not magnetic particles).

    Same state, observation, action, transition, cost and horizon as ``GearFleet-v0`` (the module doc's MDP
    table) but for the inspection; the defaults that differ, each with its reason:

    ====================  ========  ========  ===================================================================
    parameter             v0        v1        reason
    ====================  ========  ========  ===================================================================
    ``pod_a50``           0.3 mm    0.15 mm   Depth found with probability 1/2.  An eddy-current scan of the
                                              root fillet instead of a magnetic-particle inspection: the probe
                                              reads the crack's interruption of the induced current instead of
                                              a particle indication seen by eye, and the PoD curves published
                                              for surface-breaking fatigue cracks in steel put its a90 at a few
                                              tenths of a millimetre (log-logistic fits in the manner of
                                              MIL-HDBK-1823A).  With the v0 slope (``pod_beta`` = 0.3,
                                              a90/a50 = 9^0.3 = 1.9), a50 = 0.15 mm puts a90 at 0.29 mm.
    ``inspection_hours``  2 h       0.5 h     Stand-still of an inspection (the whole step in v0).  A probe
                                              scan of one pinion's fillets through the inspection cover needs
                                              no magnetising, particle bath, UV reading and demagnetising: half
                                              an hour of stand-still.  Nothing found: the unit runs the rest of
                                              the step at full load; a find keeps it stopped for the step.
    ====================  ========  ========  ===================================================================

    What v1 does *not* change, and why (``python experiments/fleet_diagnosis.py``,
    ``docs/policies/fleet_diagnosis.md``): a longer averaged diagnostic measurement lowers the feature noise
    by √n, but the vibration signature of a root crack stays below the noise up to ~0.6 mm even for n = 64
    records (the mesh-stiffness loss grows steeply with the depth), and from 0.6 mm a crack at full load
    breaks within 2 steps; a diagnostic-run action would buy about one step of warning at its production cost.
    The growth physics, the load levels, the crew, the spare stock and its lead time stay those of v0.
    """

    def __init__(self, render_mode=None, **params):
        super().__init__(render_mode, **{**V1_DEFAULTS, **params})
