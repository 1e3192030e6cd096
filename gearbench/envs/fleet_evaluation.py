"""Evaluation of ``gearbench/GearFleet-v0`` policies: batched episodes, tuning, banked paired statistics.

Protocol
--------
* Episodes run on :class:`gearbench.envs.vector.GearFleetVectorEnv`, one fleet per episode seed, all of one
  call in parallel.  The environment's four counter-based random streams (material, operating point,
  inspection, measurement) give common random numbers: two policies on the same seed and bank see the same
  pinions, speeds, inspection draws and noise draws at every step.
* Tuning (grid search of every heuristic, the reference and the choice of the learned policy's checkpoint)
  uses only the tuning episodes (seeds from :data:`TUNE_SEED0`) on the tuning bank :data:`TUNING_BANK`.
* Evaluation: :data:`EVALUATION_BANKS` (feature banks of other noise seeds), each with its own episode seeds
  (``EVAL_SEED0 + 100000·b + i``).
* Standard errors include the bank-to-bank variance (one-way random-effects decomposition): for per-episode
  values x_bi (bank b of B, n episodes each), SE² = s_w² / (B n) + σ_b² / B with s_w² the pooled within-bank
  variance and σ_b² = max(0, var_b(x̄_b) − s_w²/n) the between-bank component.  Paired differences use the
  same formula on the per-episode differences.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import _validate as v
from .evaluation import EVAL_SEED0, MAX_TUNE_EPISODES, TUNE_SEED0

TUNING_BANK = 0
EVALUATION_BANKS = (1, 2, 3)


def tuning_seeds(n: int) -> list[int]:
    """The first ``n`` tuning episode seeds."""
    v.integer("n", n, lo=1, hi=MAX_TUNE_EPISODES)
    return list(range(TUNE_SEED0, TUNE_SEED0 + n))


def evaluation_seeds(bank: int, n: int) -> list[int]:
    """The ``n`` evaluation episode seeds of evaluation bank ``bank``."""
    v.integer("n", n, lo=1, hi=100_000)
    return [EVAL_SEED0 + 100_000 * int(bank) + i for i in range(n)]


def make_vector(n_envs: int, bank_seed: int, **env_kwargs):
    """A :class:`GearFleetVectorEnv` of ``n_envs`` fleets on feature bank ``bank_seed``."""
    from .vector import GearFleetVectorEnv

    return GearFleetVectorEnv(n_envs, bank_seed=bank_seed, **env_kwargs)


def rollout(policy, vec, seeds) -> dict:
    """Run one episode per seed on ``vec`` (num_envs = len(seeds)); per-episode costs and counts.

    Returns ``cost`` (E,) (cost units per episode), ``failures``, ``replacements``, ``inspections``,
    ``unserved``, ``down_steps`` (E,) (unit-steps down after a step) and the wall time.
    """
    if vec.num_envs != len(seeds):
        raise ValueError(f"seeds has {len(seeds)} entries, expected num_envs = {vec.num_envs}")
    policy.bind(vec)
    policy.reset(None, {})
    t0 = time.perf_counter()
    obs, _ = vec.reset(seed=list(seeds))
    cost = np.zeros(vec.num_envs)
    down = np.zeros(vec.num_envs)
    uses_state = getattr(policy, "uses_state", False)
    for _ in range(vec.model.horizon):
        a = policy.act_batch(obs, vec.depth.copy() if uses_state else None)
        obs, r, _, trunc, _ = vec.step(a)
        cost -= r
        down += vec.down.sum(axis=1)
    if not trunc.all():
        raise RuntimeError("an episode did not end at the horizon")
    c = vec.counts
    return {"cost": cost, "failures": c[:, 0].copy(), "replacements": c[:, 1].copy(),
            "inspections": c[:, 2].copy(), "unserved": c[:, 3].copy(), "down_steps": down,
            "wall_s": time.perf_counter() - t0}


def tune(entry, vec, seeds, build, grid=None) -> tuple[dict, list[dict]]:
    """Grid search of ``grid`` (None: ``entry.param_grid``) on ``seeds``: (best parameters, every (params, cost))."""
    grid = grid or entry.param_grid or [{}]
    scores = []
    for params in grid:
        res = rollout(build(entry.name, params), vec, seeds)
        scores.append({"params": params, "mean_cost": float(res["cost"].mean())})
    best = min(scores, key=lambda s: s["mean_cost"])
    return best["params"], scores


def banked_mean_se(x_by_bank) -> tuple[float, float]:
    """Mean and standard error with the between-bank variance (see the module doc)."""
    x = [np.asarray(b, dtype=float) for b in x_by_bank]
    n_b = len(x)
    if n_b < 1 or any(len(b) < 2 for b in x):
        raise ValueError("x_by_bank needs at least one bank of at least two episodes each")
    n = np.array([len(b) for b in x])
    means = np.array([b.mean() for b in x])
    s_w2 = sum(((b - b.mean()) ** 2).sum() for b in x) / (n.sum() - n_b)
    total = n.sum()
    mean = float(sum(b.sum() for b in x) / total)
    var = s_w2 / total
    if n_b > 1:
        sigma_b2 = max(0.0, float(means.var(ddof=1)) - s_w2 / float(n.mean()))
        var += sigma_b2 / n_b
    return mean, math.sqrt(var)


def paired(a_by_bank, b_by_bank) -> dict:
    """Paired difference a − b per episode: mean, SE (with bank variance), mean / SE, relative to b."""
    d = [np.asarray(a) - np.asarray(b) for a, b in zip(a_by_bank, b_by_bank, strict=True)]
    mean, se = banked_mean_se(d)
    ref, _ = banked_mean_se(b_by_bank)
    return {"mean": mean, "se": se, "z": mean / se if se > 0 else math.inf, "relative": mean / ref}
