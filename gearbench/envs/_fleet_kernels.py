"""numba kernels of ``gearbench/GearFleet-v0``: counter-based random streams and the batched fleet step.

The pure-Python oracle of every kernel is :class:`gearbench.envs.fleet.GearFleetEnv` (it advances the cracks
with :class:`gearbench.envs.degradation.CrackState` and ``numpy.interp``); the tests compare the two step
for step.  Layouts (all C-contiguous):

``fstate`` (E, U, 8) float64: depth (m), age (h), initiation hours, Paris C, initial depth (m), hours since
replacement, hours since inspection, inspected depth (m).
``istate`` (E, U, 5) int64: speed index, load index of the last run, down (0/1), pinion counter, inspection
(−1 none, 0 nothing found, 1 found).
``timers`` (E, S) int64: steps until each spare of the base stock is back (0: on hand).
``tstep`` (E,) int64 step counter; ``keys`` (E,) uint64 episode keys of the random streams.
``par`` (float64): see :data:`PAR`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._jit import JIT_OPTIONS

#: Random streams (one per random process, for common random numbers between policies).
MATERIAL, OPERATING, INSPECTION, MEASUREMENT = 0, 1, 2, 3
#: Indices of the parameter vector ``par``.
PAR = ("step_hours", "peak_fraction", "op_change_prob", "pod_a50", "pod_beta", "cost_inspection",
       "cost_replacement", "cost_failure", "price_per_hour", "lead_time", "crew_size", "paris_c_median",
       "paris_c_log_std", "initial_depth_median", "initial_depth_log_std", "a_min", "critical_depth",
       "initiation_scale_hours", "initiation_shape", "horizon", "bank_depth_step", "inspection_hours")
_STEP_HOURS = 0
_PEAK_FRACTION = 1
_OP_CHANGE_PROB = 2
_POD_A50 = 3
_POD_BETA = 4
_COST_INSPECTION = 5
_COST_REPLACEMENT = 6
_COST_FAILURE = 7
_PRICE_PER_HOUR = 8
_LEAD_TIME = 9
_CREW_SIZE = 10
_PARIS_C_MEDIAN = 11
_PARIS_C_LOG_STD = 12
_INITIAL_DEPTH_MEDIAN = 13
_INITIAL_DEPTH_LOG_STD = 14
_A_MIN = 15
_CRITICAL_DEPTH = 16
_INITIATION_SCALE_HOURS = 17
_INITIATION_SHAPE = 18
_HORIZON = 19
_BANK_DEPTH_STEP = 20
_INSPECTION_HOURS = 21
KEEP_FULL, INSPECT_ACTION, REPLACE_ACTION = 0, 3, 4
UNIT_OBS_EXTRA = 7  # speed, load, hours since replacement / inspection, inspection, inspected depth, down
FLEET_OBS = 3       # spares on hand, steps to the next arrival, time fraction

_M64 = (1 << 64) - 1
#: The per-env helpers are inlined into :func:`fleet_step` at numba-IR level: as separate functions each call
#: passed its ~20 arrays with a reference-count increment and decrement per array (atomic operations), which
#: cost more than the physics (measured: 0.67 → 1.09 million env-steps per CPU-second).
_INLINE = {**JIT_OPTIONS, "inline": "always"}


@njit(**JIT_OPTIONS)
def mix64(x):
    """SplitMix64 finaliser (Steele, Lea & Flood 2014) of a uint64."""
    z = x + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(**JIT_OPTIONS)
def uniform(key, stream, unit, counter, sub):
    """U[0, 1) of (episode key, stream < 16, unit < 2^16, counter < 2^40, sub < 16): 53 bits of a hash."""
    word = ((np.uint64(stream) << np.uint64(60)) | (np.uint64(unit) << np.uint64(44))
            | (np.uint64(counter) << np.uint64(4)) | np.uint64(sub))
    h = mix64(key ^ mix64(word))
    return float(h >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def mix64_py(x: int) -> int:
    """Pure-Python :func:`mix64` (the oracle of the kernel)."""
    z = (x + 0x9E3779B97F4A7C15) & _M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
    return z ^ (z >> 31)


def uniform_py(key: int, stream: int, unit: int, counter: int, sub: int) -> float:
    """Pure-Python :func:`uniform`."""
    word = (stream << 60) | (unit << 44) | (counter << 4) | sub
    return (mix64_py(key ^ mix64_py(word)) >> 11) * (1.0 / 9007199254740992.0)


@njit(**JIT_OPTIONS)
def _interp(x, xp, fp, k, n):
    """``numpy.interp(x, xp[k, :n], fp[k, :n])`` for a scalar x (same formula: slope·(x − xp[j]) + fp[j])."""
    if x < xp[k, 0]:
        return fp[k, 0]
    if x >= xp[k, n - 1]:
        return fp[k, n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if xp[k, mid] <= x:
            lo = mid
        else:
            hi = mid
    slope = (fp[k, lo + 1] - fp[k, lo]) / (xp[k, lo + 1] - xp[k, lo])
    return slope * (x - xp[k, lo]) + fp[k, lo]


@njit(**_INLINE)
def _table_advance(depth, c_cycles, k, tdep, tg, tlen, arrest, fail, grows):
    """:meth:`GrowthTable.advance` of table k: (new depth, share of c_cycles used)."""
    if depth >= fail[k]:
        return fail[k], 0.0
    if grows[k] == 0 or depth <= arrest[k]:
        return depth, 1.0
    n = tlen[k]
    g_now = _interp(depth, tdep, tg, k, n) if depth > tdep[k, 0] else tg[k, 0]
    g_new = g_now + c_cycles
    if g_new >= 0.0:
        return fail[k], (-g_now / c_cycles if c_cycles > 0 else 0.0)
    return _interp(g_new, tg, tdep, k, n), 1.0


@njit(**_INLINE)
def _crack_advance(fstate, e, u, hours, cph, k, tdep, tg, tlen, arrest, fail, grows):
    """:meth:`CrackState.advance` on fstate[e, u]: returns (failed, hours run)."""
    run = 0.0
    if fstate[e, u, 0] == 0.0:
        if fstate[e, u, 1] + hours <= fstate[e, u, 2]:
            fstate[e, u, 1] += hours
            return False, hours
        run = max(fstate[e, u, 2] - fstate[e, u, 1], 0.0)
        fstate[e, u, 0] = fstate[e, u, 4]
    remaining = hours - run
    c_cycles = fstate[e, u, 3] * cph * remaining
    d, used = _table_advance(fstate[e, u, 0], c_cycles, k, tdep, tg, tlen, arrest, fail, grows)
    fstate[e, u, 0] = d
    if used < 1.0:
        dt = used * remaining
        fstate[e, u, 1] += run + dt
        return True, run + dt
    fstate[e, u, 1] += hours
    return False, hours


@njit(**_INLINE)
def _run_unit(fstate, e, u, hours, pfrac, rate, lvl, n_loads, tdep, tg, tlen, arrest, fail, grows):
    """Run unit u of env e for ``hours`` at load index lvl, the first ``pfrac`` of it at the load peaks."""
    hp = hours * pfrac
    run = 0.0
    failed = False
    if hp > 0.0:
        failed, run = _crack_advance(fstate, e, u, hp, rate, n_loads + lvl, tdep, tg, tlen, arrest, fail, grows)
    if not failed:
        failed, rest = _crack_advance(fstate, e, u, hours - hp, rate, lvl, tdep, tg, tlen, arrest, fail, grows)
        run += rest
    return failed, run


@njit(**_INLINE)
def _new_pinion(key, e, u, fstate, istate, par):
    """Fresh material draws (stream MATERIAL, counter = pinion number) of unit u of env e."""
    k = istate[e, u, 3]
    u1 = uniform(key, MATERIAL, u, k, 0)
    u2 = uniform(key, MATERIAL, u, k, 1)
    u3 = uniform(key, MATERIAL, u, k, 2)
    u4 = uniform(key, MATERIAL, u, k, 3)
    w = uniform(key, MATERIAL, u, k, 4)
    z1 = math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)
    z2 = math.sqrt(-2.0 * math.log(1.0 - u3)) * math.cos(2.0 * math.pi * u4)
    c = par[_PARIS_C_MEDIAN] * math.exp(par[_PARIS_C_LOG_STD] * z1)
    a0 = par[_INITIAL_DEPTH_MEDIAN] * math.exp(par[_INITIAL_DEPTH_LOG_STD] * z2)
    a0 = min(max(a0, par[_A_MIN]), 0.5 * par[_CRITICAL_DEPTH])
    scale = par[_INITIATION_SCALE_HOURS]
    t = scale * (-math.log(1.0 - w)) ** (1.0 / par[_INITIATION_SHAPE]) if scale > 0 else 0.0
    fstate[e, u, 0] = 0.0
    fstate[e, u, 1] = 0.0
    fstate[e, u, 2] = t
    fstate[e, u, 3] = c
    fstate[e, u, 4] = a0
    fstate[e, u, 5] = 0.0
    fstate[e, u, 6] = 0.0
    istate[e, u, 2] = 0
    istate[e, u, 3] = k + 1


@njit(**_INLINE)
def _observe(e, key, counter, fstate, istate, timers, tstep, par, speeds_hz, loads, bank, feat_cols, obs):
    """Write the observation of env e (measurement stream counter ``counter``)."""
    n_units = fstate.shape[1]
    n_loads = loads.shape[0]
    nf = feat_cols.shape[0]
    n_draws = bank.shape[1]
    n_depths = bank.shape[2]
    dd = par[_BANK_DEPTH_STEP]
    width = nf + UNIT_OBS_EXTRA
    for u in range(n_units):
        op = istate[e, u, 0] * n_loads + istate[e, u, 1]
        j = min(int(uniform(key, MEASUREMENT, u, counter, 0) * n_draws), n_draws - 1)
        x = fstate[e, u, 0] / dd
        i = int(x)
        base = u * width
        for f in range(nf):
            c = feat_cols[f]
            if i >= n_depths - 1:
                val = bank[op, j, n_depths - 1, c]
            else:
                w = x - i
                val = bank[op, j, i, c] * (1.0 - w) + bank[op, j, i + 1, c] * w
            obs[e, base + f] = val
        obs[e, base + nf] = speeds_hz[istate[e, u, 0]]
        obs[e, base + nf + 1] = loads[istate[e, u, 1]]
        obs[e, base + nf + 2] = fstate[e, u, 5]
        obs[e, base + nf + 3] = fstate[e, u, 6]
        obs[e, base + nf + 4] = istate[e, u, 4]
        obs[e, base + nf + 5] = fstate[e, u, 7]
        obs[e, base + nf + 6] = istate[e, u, 2]
    on_hand = 0
    nxt = 0
    for s in range(timers.shape[1]):
        if timers[e, s] == 0:
            on_hand += 1
        elif nxt == 0 or timers[e, s] < nxt:
            nxt = timers[e, s]
    b = n_units * width
    obs[e, b] = on_hand
    obs[e, b + 1] = nxt
    obs[e, b + 2] = tstep[e] / par[_HORIZON]


@njit(**_INLINE)
def _reset_one(e, fstate, istate, timers, tstep, keys, par, n_speeds):
    key = keys[e]
    for u in range(fstate.shape[1]):
        istate[e, u, 3] = 0
        _new_pinion(key, e, u, fstate, istate, par)
        istate[e, u, 0] = min(int(uniform(key, OPERATING, u, 0, 1) * n_speeds), n_speeds - 1)
        istate[e, u, 1] = -1  # set by the caller (full load)
        istate[e, u, 4] = -1
        fstate[e, u, 7] = 0.0
    for s in range(timers.shape[1]):
        timers[e, s] = 0
    tstep[e] = 0


@njit(**_INLINE)
def _step_one(e, actions, fstate, istate, timers, tstep, keys, par, cph, action_load, loads, tdep, tg, tlen,
              arrest, fail, grows, counts, service):
    """One step of env e; returns its cost.  ``counts[e]``: failures, replacements, inspections, unserved.

    ``service[e]`` (scratch): 0 none, 1 corrective replacement, 2 preventive, 3 inspection, −1 unserved.
    """
    n_units = fstate.shape[1]
    n_loads = loads.shape[0]
    n_speeds = cph.shape[0]
    key = keys[e]
    c = tstep[e] + 1
    hours = par[_STEP_HOURS]
    pfrac = par[_PEAK_FRACTION]
    full = loads[action_load[0]]
    lead = int(par[_LEAD_TIME])
    for s in range(timers.shape[1]):
        if timers[e, s] > 0:
            timers[e, s] -= 1
    on_hand = 0
    for s in range(timers.shape[1]):
        if timers[e, s] == 0:
            on_hand += 1
    for u in range(n_units):
        if uniform(key, OPERATING, u, c, 0) < par[_OP_CHANGE_PROB]:
            istate[e, u, 0] = min(int(uniform(key, OPERATING, u, c, 1) * n_speeds), n_speeds - 1)
    cap = int(par[_CREW_SIZE])
    for u in range(n_units):
        service[e, u] = 0
    for u in range(n_units):
        if istate[e, u, 2] == 1 and cap > 0 and on_hand > 0:
            service[e, u] = 1
            cap -= 1
            on_hand -= 1
    for u in range(n_units):
        if istate[e, u, 2] == 0 and actions[e, u] == REPLACE_ACTION:
            if cap > 0 and on_hand > 0:
                service[e, u] = 2
                cap -= 1
                on_hand -= 1
            else:
                service[e, u] = -1
    for u in range(n_units):
        if istate[e, u, 2] == 0 and actions[e, u] == INSPECT_ACTION:
            if cap > 0:
                service[e, u] = 3
                cap -= 1
            else:
                service[e, u] = -1
    cost = 0.0
    for u in range(n_units):
        istate[e, u, 4] = -1
        fstate[e, u, 7] = 0.0
        sv = service[e, u]
        if sv == 1 or sv == 2:
            cost += par[_COST_REPLACEMENT]
            counts[e, 1] += 1
            for s in range(timers.shape[1]):
                if timers[e, s] == 0:
                    timers[e, s] = lead
                    break
            _new_pinion(key, e, u, fstate, istate, par)
            cost += par[_PRICE_PER_HOUR] * hours
            continue
        if istate[e, u, 2] == 1:  # down, waiting for a spare or the crew
            cost += par[_PRICE_PER_HOUR] * hours
            continue
        run_hours = hours
        if sv == 3:
            counts[e, 2] += 1
            depth = fstate[e, u, 0]
            pod = 0.0
            if depth > 0.0:
                pod = 1.0 / (1.0 + (depth / par[_POD_A50]) ** (-1.0 / par[_POD_BETA]))
            hit = depth > 0.0 and uniform(key, INSPECTION, u, c, 0) < pod
            istate[e, u, 4] = 1 if hit else 0
            fstate[e, u, 7] = depth if hit else 0.0
            fstate[e, u, 6] = 0.0
            run_hours = hours - par[_INSPECTION_HOURS]
            if run_hours <= 0.0 or hit:  # the inspection takes the whole step, or a find keeps the unit stopped
                cost += par[_COST_INSPECTION] + par[_PRICE_PER_HOUR] * hours
                continue
            cost += par[_COST_INSPECTION]
            lvl = action_load[0]  # the rest of the step at full load
        elif sv == -1:
            counts[e, 3] += 1
            lvl = action_load[2]
        else:
            lvl = action_load[actions[e, u]]
        istate[e, u, 1] = lvl
        rate = cph[istate[e, u, 0]]
        failed, run = _run_unit(fstate, e, u, run_hours, pfrac, rate, lvl, n_loads, tdep, tg, tlen, arrest, fail,
                                grows)
        cost += par[_PRICE_PER_HOUR] * (hours - run * loads[lvl] / full)
        fstate[e, u, 5] += run
        fstate[e, u, 6] += run
        if failed:
            cost += par[_COST_FAILURE]
            counts[e, 0] += 1
            istate[e, u, 2] = 1
    tstep[e] = c
    return cost


@njit(**JIT_OPTIONS)
def actions_in_range(actions, n_actions):
    """True if every entry of the int64 array ``actions`` is in 0..n_actions − 1."""
    ok = True
    for x in actions.flat:
        ok &= 0 <= x < n_actions
    return ok


@njit(**JIT_OPTIONS)
def fleet_step(lo, hi, actions, reset_mask, fstate, istate, timers, tstep, keys, par, cph, speeds_hz, action_load,
               loads, tdep, tg, tlen, arrest, fail, grows, bank, feat_cols, obs, reward, truncated, counts, service):
    """Step envs lo..hi−1 (or reset those of ``reset_mask``, the next-step autoreset), all in one call.

    Serial and ``nogil``: the vector env runs disjoint ranges on several Python threads at once.

    ``bank``: the feature bank's values as (op, draw, depth, feature) (neighbouring depths of one draw
    adjacent in memory).  Writes ``obs`` (E, D) float32, ``reward`` (E,) = −cost and ``truncated`` (E,)
    in place.
    """
    n_speeds = cph.shape[0]
    horizon = int(par[_HORIZON])
    for e in range(lo, hi):
        if reset_mask[e]:
            _reset_one(e, fstate, istate, timers, tstep, keys, par, n_speeds)
            for u in range(fstate.shape[1]):
                istate[e, u, 1] = action_load[0]
            for k in range(counts.shape[1]):
                counts[e, k] = 0.0
            reward[e] = 0.0
            truncated[e] = False
            _observe(e, keys[e], 0, fstate, istate, timers, tstep, par, speeds_hz, loads, bank, feat_cols, obs)
        else:
            cost = _step_one(e, actions, fstate, istate, timers, tstep, keys, par, cph, action_load, loads,
                             tdep, tg, tlen, arrest, fail, grows, counts, service)
            reward[e] = -cost
            truncated[e] = tstep[e] >= horizon
            _observe(e, keys[e], tstep[e], fstate, istate, timers, tstep, par, speeds_hz, loads, bank,
                     feat_cols, obs)
