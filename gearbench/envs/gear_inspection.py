"""``gearbench/GearInspection-v0``: inspect / replace a spur-gear pinion whose tooth-root crack grows.

One step is ``step_hours`` operating hours of the transmission (gear set ``preset``), or an inspection
with the machine at rest (action 1).  The pinion's tooth 0 goes through a random initiation period and
then a threshold-aware Paris-law crack growth (:mod:`gearbench.envs.degradation`: a flaw too small for
the stress is arrested), its depth mapped to a crack of the ``scenario`` of :func:`gearbench.crack.along`.
At the end of every step a vibration measurement is taken at the current crack and operating point and
reduced to monitoring features (:mod:`gearbench.envs.measurement`).

Fidelities
----------
``"bank"``      features drawn from a precomputed :class:`~gearbench.envs.measurement.FeatureBank`
                (linear interpolation in depth between the two neighbouring grid depths of one noise
                draw, ``bank_interpolation="linear"``, or the nearest grid depth, ``"nearest"``).
``"simulate"``  the simulator runs at every step (one noise-free batch of one case, white noise at
                ``snr_db`` from the measurement stream), normalised by a healthy reference of the same
                operating point (``n_reference`` noise draws, fixed seed, computed once per point).

Operating point
---------------
Pinion speed from ``speeds_rpm`` and load torque on the driven gear from ``loads`` (N m), drawn
uniformly from their grid at ``reset`` and, with probability ``op_change_prob``, again at the start of
each step — of every step, inspections included: the operating schedule is exogenous (the plant's, not
the maintainer's), so that two policies meet the same schedule.  The speed sets the load cycles (one
per pinion revolution), the load the root stress.
Load peaks: ``peak_fraction`` of the cycles of every operating hour run at ``peak_factor`` × the load
torque (starts, stops and shocks; ISO 6336-1's application factor K_A, 1.0–2.25 and more, expresses the
same thing as an equivalent steady overload); within a step the peak cycles come first.  The observed
features are those of the nominal load.

Actions (``Discrete(3)``)
-------------------------
0 keep running.
1 inspect: the machine stands still for the step (no operating hours, no crack growth; the schedule
  of operating points goes on), which costs ``cost_inspection`` and ``inspection_hours`` of downtime; a crack of
  depth a is found with probability PoD(a) = 1/(1 + (a/a50)^(−1/β)) (log-logistic, MIL-HDBK-1823A
  "log-odds" model; ``pod_a50`` = 0.3 mm and ``pod_beta`` = 0.3, so a90 = a50·9^β ≈ 0.58 mm: values
  assumed for a magnetic-particle inspection of the tooth root, not measured).  A found crack reveals
  its depth (observation 10–11 and ``info``), so that the next action can act on it before the gear
  runs again (an inspection that let the gear run on for a step before its outcome could be acted on
  made "alarm → inspect → replace" useless at these growth rates).  The vibration measurement of an
  inspection step is a new record at the same crack and operating point.
2 replace the pinion preventively before running the step: ``cost_replacement`` and
  ``replacement_hours`` of downtime; the new pinion gets fresh material draws (initiation time, C, a_i).
A tooth breakage during a step (depth ≥ the failure depth, see :class:`CrackGrowth`) stops the step
there and costs ``cost_failure`` (corrective replacement and consequential damage) and
``failure_hours`` of downtime; the pinion is replaced.  Every hour of downtime also costs
``cost_downtime_per_hour``.  Reward = −(cost of the step).  Cost unit: arbitrary ("cost units", e.g.
k€); only ratios matter.

An episode ends by truncation after ``horizon`` steps (never terminated: a failure is repaired).

Random streams
--------------
``reset(seed=s)`` splits s into one independent stream per random process — pinion materials, the
operating schedule, the inspections' luck, the measurement noise — and indexes every draw by pinion,
step or observation (:mod:`gearbench.envs.streams`), so common random numbers hold between policies
for the whole episode.  ``reset()`` without a seed takes the episode seed from ``self.np_random``.

Defaults (choices of this benchmark, all parameters)
----------------------------------------------------
Step 1 h, horizon 500 steps; speeds 2000 / 2400 / 3000 rpm (33.3 / 40 / 50 Hz: fs / shaft frequency
an integer at 50 kHz); loads 20 / 30 / 40 N m with peaks of 3 × the torque on 1 % of the cycles;
``op_change_prob`` 0.1.  Why these loads: with the ΔK threshold a 50 µm flaw does not grow at any
steady load below about 110 N m (the environment would be trivial: nothing ever breaks), and at
steady loads that do grow it the tooth breaks within about an hour of initiation (hopeless for
hourly decisions); with rare peaks the flaw grows step by step during the peaks until the crack is
deep enough to grow at the nominal load, and breaks hours to days later
(``python experiments/degradation_life.py``, docs/policies/life.md, gives the numbers).
Costs: inspection 0.05 + 0.5 h, preventive replacement 1.0 + 4 h, failure 10.0 + 24 h, downtime 0.1 per
hour (so an inspection costs 0.1, a replacement 1.4, a breakage 12.4 cost units).  Measurement: 6-DOF
model, 50 kHz, 6 revolutions of which 5 are kept, 10 dB SNR (see ``MeasurementSettings``: at 20 dB
a single residual-RMS threshold already comes close to a policy that sees the true depth).  The
segment-STFT shift is not observed: at 50 kHz a single-contact block is ~18 samples, far too short to
resolve the tens-of-hertz shifts (see :mod:`gearbench.features.stft`), and 200 kHz would cost 4×.

Observation (``Box`` float32, 12 values)
----------------------------------------
==  ==========================  ===========================================================  ==========
 i  name                        meaning                                                      unit
==  ==========================  ===========================================================  ==========
 0  raw_rms                     RMS of the raw record / healthy mean at this operating point  −
 1  residual_rms                RMS of the residual (TSA minus regular meshing) / healthy      −
 2  residual_kurtosis           kurtosis of the residual / healthy                             −
 3  sb_peak_h1                  largest sideband around the 1st mesh harmonic / healthy        −
 4  tsa_crest_factor            crest factor of the TSA / healthy                              −
 5  difference_fm4              FM4 (kurtosis of the difference signal) / healthy              −
 6  speed                       pinion speed                                                   Hz
 7  load                        load torque on the driven gear                                 N m
 8  hours_since_replacement     operating hours since the last (preventive or corrective)     h
                                replacement
 9  hours_since_inspection      operating hours since the last inspection or replacement       h
10  inspection                  −1 no inspection this step, 0 inspected and nothing found,     −
                                1 crack found
11  inspected_depth             depth found by this step's inspection (0 if none)              m
==  ==========================  ===========================================================  ==========

(Rows 0–5 follow ``features``; another feature list changes them.)  ``info`` carries the true
``depth`` (m), ``failed``, ``inspection``, ``found_depth``, ``cost``, ``operating_hours`` and
``downtime_hours`` of the step, ``speed_rpm``, ``load`` and the running totals.
"""

from __future__ import annotations

import math
from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .. import _validate as v
from .. import presets
from .config import BankSettings, Costs, Observation, OperatingPoints, split_flat
from .degradation import CrackGrowth, CrackState, EpisodeMaterial, root_stress
from .measurement import (
    FeatureBank,
    available_features,
    check_speeds,
    clean_signals,
    monitoring_features,
    noisy,
)
from .streams import episode_draws, spawn

FIDELITIES = ("bank", "simulate")
#: The actions (``Discrete(3)``); the one definition of the package.
KEEP, INSPECT, REPLACE = 0, 1, 2
ACTION_NAMES = ("keep", "inspect", "replace")



def check_action(action) -> int:
    """The action as an int: a Python or NumPy integer (or 0-d integer array) in {0, 1, 2}.

    ``TypeError`` for anything else (floats such as 1.7 or 1.0, strings, booleans), ``ValueError`` for an
    integer outside {0, 1, 2}; both name the action and the allowed values.
    """
    allowed = "0 (keep), 1 (inspect), 2 (replace)"
    ok = isinstance(action, (int, np.integer)) and not isinstance(action, (bool, np.bool_))
    if not ok and isinstance(action, np.ndarray) and action.shape == () and action.dtype.kind in "iu":
        ok, action = True, action[()]
    if not ok:
        raise TypeError(f"action = {action!r} ({type(action).__name__}) is not an integer; allowed: {allowed}")
    a = int(action)
    if a not in (KEEP, INSPECT, REPLACE):
        raise ValueError(f"action = {a!r} is not one of the allowed actions {allowed}")
    return a


_COSTS = ("cost_inspection", "cost_replacement", "cost_failure", "cost_downtime_per_hour",
          "inspection_hours", "replacement_hours", "failure_hours")


class GearInspectionEnv(gym.Env):
    """Maintenance of a cracking spur-gear pinion under vibration monitoring (see the module doc).

    Parameters
    ----------
    fidelity : {"bank", "simulate"}
    preset : str
        Gear set of :func:`gearbench.presets.get` ("A").
    scenario : str
        Crack propagation scenario (``gearbench.crack.SCENARIOS``).
    step_hours : float
        Operating hours per step (h), > 0.
    horizon : int
        Steps per episode (truncation), ≥ 1.
    costs : Costs or None
        Costs and downtimes of the events (:class:`~gearbench.envs.config.Costs`).
    operating : OperatingPoints or None
        Speed × load grid, its changes and the load peaks (:class:`~gearbench.envs.config.OperatingPoints`).
    observation : Observation or None
        Features, measurement (its :class:`~gearbench.envs.measurement.MeasurementSettings` contains the
        :class:`gearbench.SimulationSettings`), probability of detection, healthy reference draws
        (:class:`~gearbench.envs.config.Observation`).
    bank : BankSettings or None
        The feature bank of the ``bank`` fidelity (:class:`~gearbench.envs.config.BankSettings`).
    growth : dict or None
        Parameters of :class:`~gearbench.envs.degradation.CrackGrowth` (critical_depth, paris_c_median,
        initiation_scale_hours, ...).
    **flat
        Any field of the four groups as a keyword (``cost_failure=20.0``, ``speeds_rpm=(2400.0,)``,
        ``measurement={"fs": 40e3}``, ``n_draws=64``; the group's defaults for the others); a field given
        both ways is a ``TypeError``.  None: every group at its defaults (see each class).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, fidelity: str = "bank", preset: str = "A", scenario: str = "depth_and_length",
                 step_hours: float = 1.0, horizon: int = 500, *, costs: Costs | None = None,
                 operating: OperatingPoints | None = None, observation: Observation | None = None,
                 bank: BankSettings | None = None, growth: dict | None = None, render_mode=None, **flat):
        groups = split_flat(flat, {"costs": costs, "operating": operating, "observation": observation,
                                   "bank": bank})
        costs, operating, observation, bank = (groups[g] for g in ("costs", "operating", "observation", "bank"))
        self.config = groups
        self.fidelity = v.choice("fidelity", fidelity, set(FIDELITIES))
        self.system = presets.get(preset)
        self.step_hours = v.positive("step_hours", step_hours)
        self.horizon = v.integer("horizon", horizon, lo=1)
        for name in _COSTS:
            setattr(self, name, getattr(costs, name))
        self.op_change_prob = operating.op_change_prob
        self.peak_factor = operating.peak_factor
        self.peak_fraction = operating.peak_fraction
        self.pod_a50 = observation.pod_a50
        self.pod_beta = observation.pod_beta
        self.settings = observation.measurement
        self.speeds_rpm = check_speeds(operating.speeds_rpm, self.settings.fs)
        self.loads = presets.check_loads("loads", operating.loads, self.system, self.peak_factor)
        self.growth = CrackGrowth.for_system(self.system, scenario=scenario, **(growth or {}))
        allowed = available_features(self.system.pinion.n_teeth)
        features = observation.features
        for f in features:
            if f not in allowed:
                raise ValueError(f"features: {f!r} is not one of {allowed}")
        self.features = features
        self.bank_interpolation = bank.bank_interpolation
        self.n_depths = bank.n_depths
        self.n_draws = bank.n_draws
        self.bank_seed = bank.bank_seed
        self.n_reference = observation.n_reference
        self.cache_dir = cache_dir = bank.cache_dir
        progress = bank.progress
        if render_mode is not None:
            raise ValueError(f"render_mode = {render_mode!r} is not one of [None]")
        self.render_mode = None

        self._ops = [(s, t) for s in self.speeds_rpm for t in self.loads]
        self._stress = [root_stress(self.system, t) for _, t in self._ops]
        self._peak_stress = [root_stress(self.system, t * self.peak_factor) for _, t in self._ops]
        self._tables: dict = {}  # GrowthTable per root stress, shared by the pinions of this env
        self._cph = [60.0 * s for s, _ in self._ops]  # load cycles (pinion revolutions) per hour
        nf = len(features)
        self._nf = nf
        if self.fidelity == "bank":
            self.bank = FeatureBank.get(self.system, self.growth, self.settings, self.speeds_rpm, self.loads,
                                        n_depths=self.n_depths, n_draws=self.n_draws, feature_names=features,
                                        seed=self.bank_seed, cache_dir=cache_dir, progress=progress)
            self._values = self.bank.values
            self._dd = float(self.bank.depths[1] - self.bank.depths[0])
        else:
            self.bank = None
            self._reference: dict[int, np.ndarray] = {}
        smin, smax = min(self.speeds_rpm) / 60.0, max(self.speeds_rpm) / 60.0
        inf = np.inf
        hmax = self.horizon * self.step_hours
        low = np.array([0.0] * nf + [smin, min(self.loads), 0.0, 0.0, -1.0, 0.0], dtype=np.float32)
        high = np.array([inf] * nf + [smax, max(self.loads), hmax, hmax, 1.0, self.growth.critical_depth],
                        dtype=np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Discrete(3)
        self.observation_names = [*features, "speed", "load", "hours_since_replacement", "hours_since_inspection",
                                  "inspection", "inspected_depth"]
        self._crack: CrackState | None = None

    # ------------------------------------------------------------------ parameters and helpers
    def parameters(self) -> dict:
        """Every parameter of this environment (JSON-ready), for result records."""
        from dataclasses import asdict

        p = {"fidelity": self.fidelity, "preset": self.system.name, "step_hours": self.step_hours,
             "horizon": self.horizon, "speeds_rpm": list(self.speeds_rpm), "loads": list(self.loads),
             "op_change_prob": self.op_change_prob, "peak_factor": self.peak_factor,
             "peak_fraction": self.peak_fraction, "pod_a50": self.pod_a50, "pod_beta": self.pod_beta,
             "features": list(self.features), "measurement": self.settings.as_dict(),
             "growth": asdict(self.growth), "n_depths": self.n_depths, "n_draws": self.n_draws,
             "bank_seed": self.bank_seed, "bank_interpolation": self.bank_interpolation,
             "bank_key": self.bank.key if self.bank is not None else None}
        for name in _COSTS:
            p[name] = getattr(self, name)
        return p

    def pod(self, depth: float) -> float:
        """Probability of detecting a crack of ``depth`` (m) at an inspection."""
        if depth <= 0.0:
            return 0.0
        return 1.0 / (1.0 + (depth / self.pod_a50) ** (-1.0 / self.pod_beta))

    def _new_pinion(self) -> None:
        d, k = self._draws, self._pinion
        self._pinion += 1
        material = EpisodeMaterial(float(d.paris_c[0, k]), float(d.initial_depth[0, k]),
                                   float(d.initiation_hours[0, k]))
        self._crack = CrackState(self.growth, material, self._tables)
        self._since_repl = 0.0
        self._since_insp = 0.0

    def growth_tables(self, op: int):
        """(peak, nominal) :class:`~gearbench.envs.degradation.GrowthTable` of operating point ``op``."""
        st = CrackState(self.growth, None, self._tables)
        return st.table(self._peak_stress[op]), st.table(self._stress[op])

    def cycles_per_hour(self, op: int) -> float:
        """Load cycles of the cracked tooth per operating hour at operating point ``op``."""
        return self._cph[op]

    @property
    def operating_points(self) -> tuple:
        """The operating points ((pinion speed rpm, load torque N m), ...) in the order of their index."""
        return tuple(self._ops)

    @property
    def n_ops(self) -> int:
        """Number of operating points (speed × load grid)."""
        return len(self._ops)

    def _run(self, op: int, hours: float) -> tuple[bool, float]:
        """Operate ``hours`` at operating point ``op``; return (failed, hours run).

        First the peak share of the cycles at the peak stress, then the rest at the nominal stress.
        Returns (failed, hours run).
        """
        cph = self._cph[op]
        hp = hours * self.peak_fraction
        failed, run = False, 0.0
        if hp > 0.0:
            failed, run = self._crack.advance(hp, cph, self._peak_stress[op])
        if not failed:
            failed, rest = self._crack.advance(hours - hp, cph, self._stress[op])
            run += rest
        return failed, run

    def _measure(self) -> np.ndarray:
        depth = self._crack.depth
        if self.fidelity == "bank":
            j = int(self._draws.draw[0, self._t])
            table = self._values[self._op]
            u = depth / self._dd
            i = int(u)
            if i >= self.n_depths - 1:
                return table[-1, j]
            if self.bank_interpolation == "nearest":
                return table[int(u + 0.5), j]
            w = u - i
            return table[i, j] * (1.0 - w) + table[i + 1, j] * w
        return self._simulate_features(depth)

    def _system_at(self, op: int):
        s, t = self._ops[op]
        return self.system.with_(speed_p=s * 2 * math.pi / 60.0, load_torque=float(t))

    def _simulate_features(self, depth: float) -> np.ndarray:
        op = self._op
        speed = self._ops[op][0]
        sysop = self._system_at(op)
        n_teeth = self.system.pinion.n_teeth
        if op not in self._reference:
            x0 = clean_signals(sysop, [self.growth.crack(0.0)], self.settings)
            z = np.random.default_rng([self.bank_seed, op, 7]).standard_normal((self.n_reference, x0.shape[1]))
            xr = noisy(np.repeat(x0, self.n_reference, axis=0), self.settings.snr_db, z)
            self._reference[op] = monitoring_features(xr, self.settings.fs, speed, n_teeth,
                                                      self.features).mean(axis=0)
        x = clean_signals(sysop, [self.growth.crack(depth)], self.settings)
        xn = noisy(x, self.settings.snr_db, self._noise.standard_normal(x.shape))
        return monitoring_features(xn, self.settings.fs, speed, n_teeth, self.features)[0] / self._reference[op]

    def _obs(self, inspection: float, found: float) -> np.ndarray:
        obs = np.empty(self._nf + 6, dtype=np.float32)
        obs[:self._nf] = self._measure()
        s, t = self._ops[self._op]
        obs[self._nf:] = (s / 60.0, t, self._since_repl, self._since_insp, inspection, found)
        return obs

    def _info(self, **step) -> dict:
        s, t = self._ops[self._op]
        info = {"depth": self._crack.depth, "speed_rpm": s, "load": t, "step": self._t,
                "total_cost": self._total_cost, "total_operating_hours": self._total_op,
                "total_downtime_hours": self._total_down, "failures": self._failures,
                "replacements": self._replacements, "inspections": self._inspections}
        info.update(step)
        return info

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode with a new pinion at a random operating point; return (observation, info)."""
        super().reset(seed=seed)
        episode = int(seed) if seed is not None else int(self.np_random.integers(2 ** 63 - 1))
        self._draws = episode_draws([episode], self.horizon, len(self._ops), self.n_draws, self.op_change_prob,
                                    self.growth)
        self._noise = spawn(episode)["measurement"] if self.fidelity == "simulate" else None
        self._pinion = 0
        self._t = 0
        self._total_cost = 0.0
        self._total_op = 0.0
        self._total_down = 0.0
        self._failures = self._replacements = self._inspections = 0
        self._op = int(self._draws.op[0, 0])
        self._new_pinion()
        return self._obs(-1.0, 0.0), self._info()

    def step(self, action):
        """Apply ``action`` (0 keep, 1 inspect, 2 replace); return (obs, −cost, terminated, truncated, info)."""
        if self._crack is None:
            raise RuntimeError("call reset() before step()")
        if self._t >= self.horizon:
            raise RuntimeError(f"step() after the episode was truncated (step {self._t} of horizon "
                               f"{self.horizon}): call reset() first")
        a = check_action(action)
        cost = 0.0
        down = 0.0
        inspection, found = -1.0, 0.0
        if a == INSPECT:
            cost += self.cost_inspection
            down += self.inspection_hours
            self._inspections += 1
            depth = self._crack.depth
            hit = depth > 0.0 and self._draws.inspection_u[0, self._t] < self.pod(depth)
            inspection = 1.0 if hit else 0.0
            found = depth if hit else 0.0
            self._since_insp = 0.0
        elif a == REPLACE:
            cost += self.cost_replacement
            down += self.replacement_hours
            self._replacements += 1
            self._new_pinion()
        self._op = int(self._draws.op[0, self._t + 1])  # the exogenous schedule, inspections included
        if a == INSPECT:  # the machine stands still for the inspection: no operation, no growth
            failed, run = False, 0.0
        else:
            failed, run = self._run(self._op, self.step_hours)
        if failed:
            cost += self.cost_failure
            down += self.failure_hours
            self._failures += 1
            depth_at_failure = self._crack.depth
            self._new_pinion()
        else:
            depth_at_failure = None
            self._since_repl += run
            self._since_insp += run
        cost += self.cost_downtime_per_hour * down
        self._t += 1
        self._total_cost += cost
        self._total_op += run
        self._total_down += down
        obs = self._obs(inspection, found)
        truncated = self._t >= self.horizon
        info = self._info(failed=failed, inspection=inspection, found_depth=found, cost=cost,
                          operating_hours=run, downtime_hours=down, depth_at_failure=depth_at_failure,
                          action=a)
        return obs, -cost, False, truncated, info
