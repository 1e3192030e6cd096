"""Evaluation of maintenance policies: seeds, banks, episodes, statistics, paired comparisons, tuning, protocol.

Seeds (declared here only)
--------------------------
Episode seeds (``env.reset(seed=s)``) and feature-bank noise seeds (``bank_seed``) of the three uses:

================  ===============================  ==========================================
use               episode seeds                    feature bank(s)
================  ===============================  ==========================================
tuning            ``TUNE_SEED0 + i``               ``TUNING_BANK_SEED``
training          streams of ``TRAIN_SEED0 + k``    ``TRAINING_BANK_SEEDS`` (one per environment)
evaluation        ``EVAL_SEED0 + i``               ``EVALUATION_BANK_SEED + b``, b < ``banks``
================  ===============================  ==========================================

The episode-seed ranges are disjoint for up to ``MAX_TUNE_EPISODES`` tuning episodes and
``MAX_TRAIN_ENVS`` training environments (:func:`check_seed_ranges`); the bank seeds are distinct, so an
evaluation bank is never one a policy was tuned or trained on.  A training environment is seeded once
(``TRAIN_SEED0 + k``) and then runs on its own random stream.  Within an episode every random process
has its own stream (:mod:`gearbench.envs.streams`): common random numbers hold between policies.

Metrics per episode: cost per operating hour (total cost / operating hours), failures per 1000 operating
hours, availability = operating hours / (operating + downtime hours).

Protocol (:func:`evaluate_policies`)
------------------------------------
1. Tune every policy with a grid on the tuning seeds and the tuning bank (:func:`tune`); the *best
   heuristic* is the heuristic cheapest on the tuning episodes — chosen before any evaluation episode.
2. Evaluate every policy on the same evaluation seeds on each of ``banks`` evaluation banks (a crossed
   design, episodes × banks).  Mean and standard error (:func:`crossed_mean_se`) are those of the two-way
   random-effects model x_be = μ + β_b + ε_e + r_be: Var(x̄) = σ²_β/B + σ²_ε/n + σ²_r/(nB), every
   component from the ANOVA mean squares (negative estimates set to 0), so the stated SE includes the
   bank-to-bank variance.  A comparison of two policies is the same estimate on the per-(bank, episode)
   differences (paired: same episode seeds, same banks).
3. Bank bias: each tuned or trained policy on the bank it was tuned or trained on, minus its mean over the
   evaluation banks, paired over the evaluation seeds.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np

from .. import _validate as v

log = logging.getLogger(__name__)

TUNE_SEED0 = 10_000
MAX_TUNE_EPISODES = 10_000
TRAIN_SEED0 = 20_000
MAX_TRAIN_ENVS = 1_000
EVAL_SEED0 = 1_000_000
TUNING_BANK_SEED = 0
TRAINING_BANK_SEEDS = (1, 2, 3, 4)
EVALUATION_BANK_SEED = 100
#: at most this many evaluation banks (seeds EVALUATION_BANK_SEED, +1, ...)
MAX_EVAL_BANKS = 100


def _check_declarations() -> None:
    """The declared ranges are disjoint (checked at import: a wrong edit of the constants fails loudly)."""
    banks = [TUNING_BANK_SEED, *evaluation_banks(MAX_EVAL_BANKS), *TRAINING_BANK_SEEDS]
    if (TUNE_SEED0 + MAX_TUNE_EPISODES > TRAIN_SEED0 or TRAIN_SEED0 + MAX_TRAIN_ENVS > EVAL_SEED0
            or len(set(banks)) != len(banks)):
        raise RuntimeError("gearbench.envs.evaluation: the declared seed ranges or bank seeds overlap")


def evaluation_banks(n: int) -> list[int]:
    """The bank seeds of ``n`` evaluation banks (from ``EVALUATION_BANK_SEED``)."""
    v.integer("banks", n, lo=1, hi=MAX_EVAL_BANKS)
    return list(range(EVALUATION_BANK_SEED, EVALUATION_BANK_SEED + n))


_check_declarations()


def check_seed_ranges(n_tune: int = 0, n_eval: int = 0, n_train_envs: int = 0) -> None:
    """Check that the seeds asked for stay within their declared ranges (else ``ValueError``).

    ``ValueError`` when more tuning episodes or training environments are asked for than their declared
    ranges hold (the seeds would reach the next range).
    """
    v.integer("n_tune", n_tune, lo=0, hi=MAX_TUNE_EPISODES)
    v.integer("n_train_envs", n_train_envs, lo=0, hi=MAX_TRAIN_ENVS)
    v.integer("n_eval", n_eval, lo=0)


def tuning_seeds(n: int) -> list[int]:
    """The first ``n`` tuning episode seeds (from ``TUNE_SEED0``)."""
    check_seed_ranges(n_tune=n)
    return list(range(TUNE_SEED0, TUNE_SEED0 + n))


def evaluation_seeds(n: int) -> list[int]:
    """The first ``n`` evaluation episode seeds (from ``EVAL_SEED0``)."""
    check_seed_ranges(n_eval=n)
    return list(range(EVAL_SEED0, EVAL_SEED0 + n))


def make_env(**env_kwargs):
    """``gymnasium.make("gearbench/GearInspection-v0", **env_kwargs)``."""
    import gymnasium as gym

    from . import ENV_ID

    return gym.make(ENV_ID, **env_kwargs)


@dataclass
class EpisodeResult:
    """Totals of one episode."""

    seed: int
    cost: float
    operating_hours: float
    downtime_hours: float
    failures: int
    replacements: int
    inspections: int

    @property
    def cost_per_hour(self) -> float:
        """Cost per operating hour."""
        return self.cost / max(self.operating_hours, 1e-9)

    @property
    def availability(self) -> float:
        """Availability: operating hours over operating plus downtime hours."""
        return self.operating_hours / (self.operating_hours + self.downtime_hours)

    @property
    def failures_per_1000h(self) -> float:
        """Failures per 1000 operating hours."""
        return 1000.0 * self.failures / max(self.operating_hours, 1e-9)


def run_episodes(policy, env, seeds, progress: bool = False, desc: str | None = None,
                 engine: str = "auto") -> list[EpisodeResult]:
    """Run ``policy`` on ``env`` once per seed (``env.reset(seed=s)``).

    ``engine``: "auto" runs the episodes batched in numba (:mod:`gearbench.envs.rollout`: the same
    numbers) when the environment has the bank fidelity and the policy a batch form, else "gym": the
    gymnasium loop, one step at a time.
    """
    v.choice("engine", engine, {"auto", "gym"})
    policy.bind(env)
    if engine == "auto":
        from .rollout import can_batch, run_batch

        if can_batch(policy, env):
            return run_batch(policy, env, seeds)
    out = []
    it = list(seeds)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc=desc or policy.name, leave=False)
    for s in it:
        obs, info = env.reset(seed=int(s))
        policy.reset(obs, info)
        info = {}
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(policy.act(obs, info))
            done = term or trunc
        out.append(EpisodeResult(int(s), info["total_cost"], info["total_operating_hours"],
                                 info["total_downtime_hours"], info["failures"], info["replacements"],
                                 info["inspections"]))
    return out


def _mean_se(x) -> tuple[float, float]:
    x = np.asarray(x, dtype=float)
    se = float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else float("nan")
    return float(x.mean()), se


def summarize(results: list[EpisodeResult]) -> dict:
    """Mean and standard error (std/√n) of the per-episode metrics, and mean counts."""
    out = {"episodes": len(results)}
    for key in ("cost_per_hour", "failures_per_1000h", "availability"):
        out[key], out[key + "_se"] = _mean_se([getattr(r, key) for r in results])
    out["failure_fraction"] = float(np.mean([r.failures > 0 for r in results]))
    for key in ("failures", "replacements", "inspections"):
        out["mean_" + key] = float(np.mean([getattr(r, key) for r in results]))
    return out


def paired_difference(a, b) -> dict:
    """Mean ± standard error of the per-episode difference a − b (same episode seeds, same order).

    ``a`` and ``b``: sequences of :class:`EpisodeResult` or of per-episode costs per hour.  Returns
    ``{"mean", "se", "n", "z"}`` with z = mean / se (how many paired standard errors apart).
    """
    xa = np.array([getattr(r, "cost_per_hour", r) for r in a], dtype=float)
    xb = np.array([getattr(r, "cost_per_hour", r) for r in b], dtype=float)
    if xa.shape != xb.shape or xa.size < 2:
        raise ValueError(f"paired_difference needs two equal-length series of ≥ 2 episodes, got {xa.size} "
                         f"and {xb.size}")
    ra = [getattr(r, "seed", None) for r in a]
    rb = [getattr(r, "seed", None) for r in b]
    if ra != rb:
        raise ValueError("paired_difference: the two series were not run on the same episode seeds")
    m, se = _mean_se(xa - xb)
    z = m / se if se > 0 else (0.0 if m == 0 else math.copysign(math.inf, m))
    return {"mean": m, "se": se, "n": int(xa.size), "z": z}


def tune(entry, env, seeds, progress: bool = False, fit_env=None) -> tuple[dict, list[dict], float]:
    """Grid search of policy ``entry`` on ``env`` over ``seeds``.

    ``entry`` is a :class:`~gearbench.envs.policies.PolicyEntry`; every point of ``entry.param_grid``
    is fitted on ``fit_env`` (default ``env``) and run; the lowest mean cost per hour wins.  Returns
    (best params, table of every point, wall time in s).
    """
    from .policies import build

    if not entry.param_grid:
        return dict(entry.defaults), [], 0.0
    t0 = time.perf_counter()
    grid = list(entry.param_grid)
    it = grid
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(grid, desc=f"tuning {entry.name}", leave=False)
    best, best_cost, table = None, math.inf, []
    for params in it:
        policy = build(entry.name, params).fit(fit_env if fit_env is not None else env)
        s = summarize(run_episodes(policy, env, seeds))
        table.append({"params": params, "cost_per_hour": s["cost_per_hour"],
                      "cost_per_hour_se": s["cost_per_hour_se"]})
        if s["cost_per_hour"] < best_cost:
            best, best_cost = params, s["cost_per_hour"]
    return dict(best), table, time.perf_counter() - t0


# ---------------------------------------------------------------------------------------- banks × episodes
def crossed_mean_se(x) -> dict:
    """Mean and standard error of a crossed banks × episodes table ``x`` (B, n) (see the module doc).

    Two-way random-effects ANOVA without replication: MS_bank = n·Σ(x̄_b − x̄)²/(B−1), MS_episode =
    B·Σ(x̄_e − x̄)²/(n−1), MS_res = ΣΣ(x − x̄_b − x̄_e + x̄)²/((B−1)(n−1)); σ²_β = (MS_bank − MS_res)/n,
    σ²_ε = (MS_episode − MS_res)/B, σ²_r = MS_res (negative estimates set to 0);
    SE² = σ²_β/B + σ²_ε/n + σ²_r/(nB).  One bank: the episode standard error std/√n (no bank term, and
    ``bank_se`` is NaN).  Returns ``{"mean", "se", "episode_se", "bank_se", "banks", "n"}``: ``episode_se``
    is the SE without the bank component, ``bank_se`` = σ_β/√B.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    b, n = x.shape
    if n < 2:
        raise ValueError(f"crossed_mean_se needs at least 2 episodes per bank, got {n}")
    if not np.all(np.isfinite(x)):
        raise ValueError("crossed_mean_se: the table holds non-finite values")
    m = float(x.mean())
    if b == 1:
        se = float(x[0].std(ddof=1) / math.sqrt(n))
        return {"mean": m, "se": se, "episode_se": se, "bank_se": float("nan"), "banks": 1, "n": n}
    mb, me = x.mean(axis=1), x.mean(axis=0)
    ms_b = n * float(((mb - m) ** 2).sum()) / (b - 1)
    ms_e = b * float(((me - m) ** 2).sum()) / (n - 1)
    ms_r = float(((x - mb[:, None] - me[None, :] + m) ** 2).sum()) / ((b - 1) * (n - 1))
    var_bank = max((ms_b - ms_r) / n, 0.0) / b
    var_rest = max((ms_e - ms_r) / b, 0.0) / n + ms_r / (n * b)
    return {"mean": m, "se": math.sqrt(var_bank + var_rest), "episode_se": math.sqrt(var_rest),
            "bank_se": math.sqrt(var_bank), "banks": b, "n": n}


def summarize_banks(per_bank: list[list[EpisodeResult]]) -> dict:
    """:func:`summarize` over banks × episodes: means and crossed SEs (:func:`crossed_mean_se`)."""
    seeds = [[r.seed for r in res] for res in per_bank]
    if any(s != seeds[0] for s in seeds):
        raise ValueError("summarize_banks: the banks were not run on the same episode seeds")
    out = {"episodes": len(per_bank[0]), "banks": len(per_bank)}
    for key in ("cost_per_hour", "failures_per_1000h", "availability"):
        c = crossed_mean_se([[getattr(r, key) for r in res] for res in per_bank])
        out[key], out[key + "_se"], out[key + "_bank_se"] = c["mean"], c["se"], c["bank_se"]
    flat = [r for res in per_bank for r in res]
    out["failure_fraction"] = float(np.mean([r.failures > 0 for r in flat]))
    for key in ("failures", "replacements", "inspections"):
        out["mean_" + key] = float(np.mean([getattr(r, key) for r in flat]))
    return out


def paired_banks(a, b) -> dict:
    """Paired difference a − b of two banks × episodes tables of costs per hour (same banks, same seeds).

    Mean and crossed SE (:func:`crossed_mean_se`) of the per-(bank, episode) differences, with
    z = mean / se.
    """
    xa, xb = np.atleast_2d(np.asarray(a, dtype=float)), np.atleast_2d(np.asarray(b, dtype=float))
    if xa.shape != xb.shape:
        raise ValueError(f"paired_banks: tables of shapes {xa.shape} and {xb.shape}")
    c = crossed_mean_se(xa - xb)
    m, se = c["mean"], c["se"]
    c["z"] = m / se if se > 0 else (0.0 if m == 0 else math.copysign(math.inf, m))
    return c


# ---------------------------------------------------------------------------------------- the protocol
def env_kwargs(bank_seed: int, config: dict | None = None, progress: bool = True) -> dict:
    """Environment of the evaluation: the registered defaults (or ``config``), bank fidelity, the bank seed."""
    return {**(config or {}), "fidelity": "bank", "bank_seed": int(bank_seed), "progress": progress}


def _jsonable(x):
    import json

    return json.loads(json.dumps(x, default=str))


def _read_json(path):
    import json
    from pathlib import Path

    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def _bank_missing(kwargs: dict) -> bool:
    """Whether the feature bank of the environment ``kwargs`` is not yet in its disk cache (nothing is built)."""
    from pathlib import Path

    from .gear_inspection import GearInspectionEnv
    from .measurement import FeatureBank

    e = GearInspectionEnv(**{**kwargs, "fidelity": "simulate", "progress": False})
    if e.cache_dir is None:
        return False  # memory only: built where it is used
    spec = FeatureBank.spec(e.system, e.growth, e.settings, e.speeds_rpm, e.loads, e.n_depths, e.n_draws,
                            e.features, kwargs["bank_seed"])
    return not (Path(e.cache_dir) / f"featurebank-{FeatureBank.key_of(spec)}.npz").exists()


def _build_bank(kwargs: dict) -> str:
    return make_env(**kwargs).unwrapped.bank.key


def prebuild_banks(bank_seeds, config: dict | None = None, workers: int = 2) -> list[int]:
    """Build the banks of ``bank_seeds`` missing from the disk cache in ``workers`` spawned processes.

    Each worker writes its bank to the cache (content-keyed, atomic), where the environments then read it;
    if the workers die (a calling script without a main guard re-run by spawned workers), the banks are
    left to be built where they are used.  Returns the bank seeds that were missing.
    """
    todo = [b for b in bank_seeds if _bank_missing(env_kwargs(b, config, False))]
    if len(todo) > 1 and workers > 1:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        from concurrent.futures.process import BrokenProcessPool

        try:
            with ProcessPoolExecutor(min(workers, len(todo)), mp_context=mp.get_context("spawn")) as ex:
                list(ex.map(_build_bank, [env_kwargs(b, config, False) for b in todo]))
        except BrokenProcessPool:  # e.g. a calling script without `if __name__ == "__main__":`
            log.warning("the bank-building processes died; the missing banks are built in this process instead")
    return todo


def evaluate_policies(names, out, *, episodes: int = 1000, tune_episodes: int = 200, banks: int = 3,
                      loaded: dict | None = None, config: dict | None = None, force: bool = False,
                      tuning_file=None, bias: bool = True, progress: bool = True, workers: int = 2) -> dict:
    """Tune, evaluate and compare the registered policies ``names`` (the protocol of the module doc).

    Writes ``<out>/tuning.json`` (after each tuned policy: resumable) and one record per policy
    (``<out>/<policy>.json``; ``<policy>@bank<seed>.json`` for the bank bias), each reused when its
    environments, seeds, parameters and model are unchanged.  ``loaded``: learned policies already built
    from their model files, by name; ``tuning_file``: a tuning.json to take the parameters from instead of
    tuning; ``workers``: processes building the feature banks missing from the cache.  Returns
    ``{"records", "bias", "best_heuristic", "tuning", "banks", "timings"}``.
    """
    from pathlib import Path

    from .. import __version__
    from .._io import write_json
    from . import ENV_ID
    from . import policies as registry

    out, loaded = Path(out), dict(loaded or {})
    t_seeds, e_seeds = tuning_seeds(tune_episodes), evaluation_seeds(episodes)
    bank_seeds = evaluation_banks(banks)
    t0 = time.perf_counter()
    needed = [TUNING_BANK_SEED, *bank_seeds] + ([TRAINING_BANK_SEEDS[0]] if bias and loaded else [])
    built = prebuild_banks(needed, config, workers=workers)
    if built:
        log.info("built feature banks %s in %.0f s", built, time.perf_counter() - t0)
    tune_env = make_env(**env_kwargs(TUNING_BANK_SEED, config, progress))
    eval_envs = [make_env(**env_kwargs(b, config, progress)) for b in bank_seeds]
    tune_params = _jsonable(tune_env.unwrapped.parameters())
    t_banks = time.perf_counter() - t0

    # ---------------------------------------------------------------- tuning (tuning seeds, tuning bank)
    t0 = time.perf_counter()
    tuning_path = out / "tuning.json"
    heuristics = [n for n in names if registry.get(n).kind == "heuristic"]
    if tuning_file:
        tuning = _read_json(tuning_file)
        if not isinstance(tuning, dict) or not isinstance(tuning.get("policies"), dict):
            raise ValueError(f"tuning = {str(tuning_file)!r} is not a tuning.json written by `gearbench policy eval`")
    else:
        tuning = None if force else _read_json(tuning_path)
        if (not isinstance(tuning, dict) or tuning.get("env") != tune_params
                or tuning.get("seeds") != [t_seeds[0], t_seeds[-1]] or not isinstance(tuning.get("policies"), dict)):
            tuning = {"version": __version__, "env": tune_params, "seeds": [t_seeds[0], t_seeds[-1]], "policies": {}}
        for n in names:
            entry = registry.get(n)
            if not entry.param_grid and n not in heuristics:
                continue
            grid = _jsonable(list(entry.param_grid or []))
            old = tuning["policies"].get(n)
            if isinstance(old, dict) and old.get("grid_points") == grid and "cost_per_hour" in old:
                continue
            if entry.param_grid:
                best, table, wall = tune(entry, tune_env, t_seeds, progress=progress)
                cost = min(row["cost_per_hour"] for row in table)
            else:  # a heuristic without parameters: its cost on the tuning episodes, for the choice of the best
                t1 = time.perf_counter()
                from .policies import build

                best, table = dict(entry.defaults), []
                cost = summarize(run_episodes(build(n, best).fit(tune_env), tune_env, t_seeds))["cost_per_hour"]
                wall = time.perf_counter() - t1
            tuning["policies"][n] = {"params": best, "grid": table, "grid_points": grid, "wall_time_s": wall,
                                     "cost_per_hour": cost}
            write_json(tuning_path, tuning, indent=1, default=str)  # after each policy: resumable
            log.info("tuned %s in %.0f s: %s", n, wall, best)
        write_json(tuning_path, tuning, indent=1, default=str)
    costs = {n: tuning["policies"][n]["cost_per_hour"] for n in heuristics
             if "cost_per_hour" in tuning["policies"].get(n, {})}
    best_heuristic = min(costs, key=costs.get) if costs else None
    t_tune = time.perf_counter() - t0

    # ---------------------------------------------------------------- evaluation (evaluation seeds, banks)
    def policy_of(n):
        if n in loaded:
            return loaded[n]
        params = tuning["policies"].get(n, {}).get("params") if registry.get(n).param_grid else None
        return registry.build(n, params).fit(tune_env)

    def evaluate(n, envs, tag):
        path = out / f"{n}{tag}.json"
        policy = policy_of(n)
        ident = {"envs": [_jsonable(env.unwrapped.parameters()) for env in envs],
                 "seeds": [e_seeds[0], e_seeds[-1]], "policy_params": _jsonable(policy.params()),
                 "model_sha256": getattr(policy, "meta", {}).get("weights_sha256")}
        old = None if force else _read_json(path)
        if isinstance(old, dict) and all(old.get(k) == val for k, val in ident.items()):
            return old
        t1 = time.perf_counter()
        per_bank = [run_episodes(policy, env, e_seeds, progress=progress, desc=f"{n}{tag}") for env in envs]
        rec = {"policy": n, "kind": registry.get(n).kind, **ident, "package": "gearbench", "version": __version__,
               "env_id": ENV_ID, "banks": [env.unwrapped.bank_seed for env in envs],
               "tuning_seeds": tuning.get("seeds"), "metrics": summarize_banks(per_bank),
               "per_bank": [summarize(r) for r in per_bank],
               "cost_per_hour_episodes": [[r.cost_per_hour for r in res] for res in per_bank],
               "wall_time_s": time.perf_counter() - t1, "created": time.strftime("%Y-%m-%dT%H:%M:%S")}
        if n in loaded:
            rec["training"] = policy.meta.get("training")
        write_json(path, rec, indent=1, default=str)
        return rec

    t0 = time.perf_counter()
    records = {n: evaluate(n, eval_envs, "") for n in names}
    t_eval = time.perf_counter() - t0

    # ---------------------------------------------------------------- bank bias: the bank it was tuned/trained on
    t0 = time.perf_counter()
    bias_out = {}
    if bias:
        train_env = None
        for n in names:
            entry = registry.get(n)
            if entry.model:
                if train_env is None:
                    train_env = make_env(**env_kwargs(TRAINING_BANK_SEEDS[0], config, progress))
                env, bank = train_env, TRAINING_BANK_SEEDS[0]
            elif entry.param_grid:
                env, bank = tune_env, TUNING_BANK_SEED
            else:
                continue
            own = evaluate(n, [env], f"@bank{bank}")
            diff = np.asarray(own["cost_per_hour_episodes"][0]) - np.mean(records[n]["cost_per_hour_episodes"], axis=0)
            m, se = _mean_se(diff)
            bias_out[n] = {"bank_seed": bank, "record": own, "mean": m, "se": se}
    t_bias = time.perf_counter() - t0
    return {"records": records, "bias": bias_out, "best_heuristic": best_heuristic, "tuning": tuning,
            "banks": bank_seeds, "timings": {"banks_s": t_banks, "tuning_s": t_tune, "evaluation_s": t_eval,
                                             "bias_s": t_bias}}
