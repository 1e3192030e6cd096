"""``gearbench/GearFleet-v0`` as a gymnasium ``VectorEnv``: every fleet stepped in one numba kernel call.

``GearFleetVectorEnv(num_envs, **params)`` (or ``gymnasium.make_vec("gearbench/GearFleet-v0", num_envs,
vectorization_mode="vector_entry_point", **params)``) holds ``num_envs`` fleets of
:class:`gearbench.envs.fleet.GearFleetEnv` with the same parameters in arrays and advances all of them with
:func:`gearbench.envs._fleet_kernels.fleet_step` (numba, serial and GIL-free).  Several Python threads run the
kernel on disjoint ranges of fleets (``threads``).  Seeding follows gymnasium's ``SyncVectorEnv``: ``reset(seed=s)``
seeds sub-environment i with s + i (a list seeds each one), each sub-environment keeps its own ``np_random`` for the
episode keys, and the autoreset mode is ``NEXT_STEP`` (the step after a truncation resets that fleet and returns its
first observation with reward 0).  With the same seeds and actions it returns the observations, rewards and flags of
``SyncVectorEnv([GearFleetEnv(**params)] * num_envs)`` step for step (tested).

``copy`` (as in ``SyncVectorEnv``): True returns fresh arrays from ``reset`` and ``step``; False returns the env's
own preallocated buffers, overwritten in place by the next call (no allocation per step; what training loops that
consume each batch at once want).
``infos`` is empty at every step (building per-fleet dicts would cost more than the step); the state is
readable instead: :attr:`depth` (true crack depths, m, for references that know the state),
:attr:`down` and :attr:`counts` (failures, replacements, inspections, unserved requests of the episode).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import ClassVar

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _fleet_kernels as k
from .fleet import N_ACTIONS, V1_DEFAULTS, FleetModel


class GearFleetVectorEnv(VectorEnv):
    """``num_envs`` fleets stepped together (see the module doc); parameters of :class:`GearFleetEnv`.

    ``threads``: Python threads that each run the (serial, GIL-free) kernel on a contiguous share of the
    fleets (None: ``min(2, os.cpu_count())``; 1 for a single thread).  Own threads rather than numba's
    ``parallel=True``: its OpenMP workers spin while waiting, which on a shared machine burns the other
    core; the results do not depend on the thread count (each fleet is independent).
    """

    metadata: ClassVar[dict] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, render_mode=None, threads: int | None = None, copy: bool = True,
                 **params):
        if render_mode is not None:
            raise ValueError(f"render_mode = {render_mode!r} is not one of [None]")
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} is outside the allowed range: an integer >= 1")
        self.num_envs = int(num_envs)
        if not isinstance(copy, (bool, np.bool_)):
            raise TypeError(f"copy = {copy!r} is not a bool")
        self.copy = bool(copy)
        self.render_mode = None
        self.model = m = FleetModel(**params)
        self.single_observation_space, self.single_action_space = m.spaces()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_names = m.observation_names()
        e, u = self.num_envs, m.n_units
        self._fstate = np.zeros((e, u, 8))
        self._istate = np.zeros((e, u, 5), dtype=np.int64)
        self._timers = np.zeros((e, m.spares), dtype=np.int64)
        self._tstep = np.zeros(e, dtype=np.int64)
        self._keys = np.zeros(e, dtype=np.uint64)
        self._obs = np.zeros((e, m.obs_dim), dtype=np.float32)
        self._reward = np.zeros(e)
        self._trunc = np.zeros(e, dtype=np.bool_)
        self._term = np.zeros(e, dtype=np.bool_)
        self.counts = np.zeros((e, 4))
        self._needs_reset = np.zeros(e, dtype=np.bool_)
        self._service = np.zeros((e, u), dtype=np.int64)
        self._no_actions = np.zeros((e, u), dtype=np.int64)
        self._rngs = [seeding.np_random()[0] for _ in range(e)]
        self._started = False
        n_th = min(2, os.cpu_count() or 1) if threads is None else threads
        if not isinstance(n_th, (int, np.integer)) or isinstance(n_th, bool) or not 1 <= n_th <= 256:
            raise ValueError(f"threads = {threads!r} is outside the allowed range: an integer in 1..256 or None")
        n_th = int(min(n_th, max(e // 64, 1)))  # at least 64 fleets per thread
        bounds = np.linspace(0, e, n_th + 1).round().astype(int)
        self._ranges = list(zip(bounds[:-1].tolist(), bounds[1:].tolist(), strict=True))
        self._pool = ThreadPoolExecutor(n_th) if n_th > 1 else None

    @property
    def depth(self) -> np.ndarray:
        """True crack depths (m), shape (num_envs, n_units)."""
        return self._fstate[:, :, 0]

    @property
    def down(self) -> np.ndarray:
        """Down flags (broken, waiting for repair), shape (num_envs, n_units)."""
        return self._istate[:, :, 2].astype(bool)

    def _draw_keys(self, mask: np.ndarray) -> None:
        for i in np.flatnonzero(mask):
            self._keys[i] = np.uint64(int(self._rngs[i].integers(0, 2**63)))

    def _kernel(self, actions, mask) -> None:
        if self._pool is None:
            self._run(0, self.num_envs, actions, mask)
            return
        for f in [self._pool.submit(self._run, lo, hi, actions, mask) for lo, hi in self._ranges]:
            f.result()

    def _run(self, lo, hi, actions, mask) -> None:
        m = self.model
        k.fleet_step(lo, hi, actions, mask, self._fstate, self._istate, self._timers, self._tstep, self._keys, m.par,
                     m.cph, m.speeds_hz, m.action_load, m.load_arr, m.tdep, m.tg, m.tlen, m.arrest, m.fail,
                     m.grows, m.values_by_draw, m.feat_cols, self._obs, self._reward, self._trunc, self.counts,
                     self._service)

    def reset(self, *, seed=None, options=None):
        """Reset every fleet; ``seed`` an int (sub-env i gets seed + i), a list of ints/None, or None."""
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed has {len(seeds)} entries, expected num_envs = {self.num_envs}")
        for i, s in enumerate(seeds):
            if s is not None or not self._started:
                self._rngs[i], _ = seeding.np_random(s)
        self._started = True
        mask = np.ones(self.num_envs, dtype=np.bool_)
        self._draw_keys(mask)
        self._kernel(self._no_actions, mask)
        self._needs_reset[:] = False
        return (self._obs.copy() if self.copy else self._obs), {}

    def close_extras(self, **kwargs) -> None:
        """Stop the worker threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
            self._ranges = [(0, self.num_envs)]

    def step(self, actions):
        """Step every fleet (those truncated at the last step are reset instead: next-step autoreset)."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = actions if isinstance(actions, np.ndarray) else np.asarray(actions)
        n_u = self.model.n_units
        if a.dtype.kind not in "iu":
            raise TypeError(f"actions have dtype {a.dtype}, not integers; allowed: integers 0..4")
        if a.shape != (self.num_envs, n_u):
            raise ValueError(f"actions have shape {a.shape}, expected ({self.num_envs}, {n_u})")
        if a.dtype != np.int64 or not a.flags.c_contiguous:
            a = np.ascontiguousarray(a, dtype=np.int64)
        if not k.actions_in_range(a, N_ACTIONS):
            raise ValueError("actions hold values outside the allowed range 0..4")
        mask = self._needs_reset  # read by the kernel before the flags are updated below
        if mask.any():
            self._draw_keys(mask)
        self._kernel(a, mask)
        self._needs_reset[:] = self._trunc
        if not self.copy:
            return self._obs, self._reward, self._term, self._trunc, {}
        return self._obs.copy(), self._reward.copy(), self._term.copy(), self._trunc.copy(), {}


class GearFleetV1VectorEnv(GearFleetVectorEnv):
    """``gearbench/GearFleet-v1`` (:class:`gearbench.envs.fleet.GearFleetV1Env`) as a vector env."""

    def __init__(self, num_envs: int = 1, render_mode=None, threads: int | None = None, copy: bool = True,
                 **params):
        super().__init__(num_envs, render_mode, threads, copy, **{**V1_DEFAULTS, **params})
