"""Learned policy of ``gearbench/GearFleet-v0``: a shared linear per-gearbox policy, cross-entropy method.

One linear policy shared by every gearbox of the fleet, trained by the cross-entropy method on the
vectorised environment.

Policy (:class:`FleetCEM`): every unit of the fleet uses the same weights W (parameter sharing over the fleet).
Its input (:class:`UnitInputs`, the policy's own transform, also at evaluation) is the unit's block of the
observation with the fleet state: log of every feature ratio and their exponentially weighted average
(weight :data:`EWMA`, restarted on a new pinion), hours since replacement and since inspection (/ 1000 h),
inspection found (0/1), inspected depth (/ 1 mm), down (0/1), spares on hand (/ stock), steps to the next
spare (/ lead time), time fraction, 1.  Action of the unit: argmax of the five logits x·W.

Training (:func:`train`): the cross-entropy method (Rubinstein 1999; a derivative-free policy search over
W ~ N(μ, diag σ²)).  Each iteration draws ``population`` weight sets, runs every one on the same
``episodes`` training episodes (one :class:`~gearbench.envs.vector.GearFleetVectorEnv` of population ×
episodes fleets on the tuning bank, fresh episode seeds from ``TRAIN_SEED0`` each iteration, common random
numbers within it), refits μ, σ to the ``elite`` cheapest, with σ floored at ``sigma_floor``.  The mean of
every iteration is scored on the tuning episodes (``select``); the best is saved (evaluation episodes are
never seen).  Model file: :mod:`gearbench.envs.model_files` (``W`` + JSON metadata; no pickle).
"""

from __future__ import annotations

import time

import numpy as np

from gearbench.envs import FLEET_ENV_ID, model_files
from gearbench.envs.evaluation import TRAIN_SEED0
from gearbench.envs.policies import register

from .fleet_policies import EwmaInputs, FleetPolicy

EWMA = 0.3
N_ACTIONS = 5
DEFAULTS = {"population": 32, "elite": 6, "episodes": 32, "iterations": 200, "sigma0": 0.5, "sigma_floor": 0.05,
            "full_load_prior": 1.0}


def n_inputs(model) -> int:
    """Length of one unit's input vector."""
    return 2 * len(model.features) + 9


class UnitInputs(EwmaInputs):
    """The policy's input transform (see the module doc); stateful per fleet (the EWMA)."""

    def __init__(self, model):
        super().__init__(model)
        self.ewma_shape = (self.nf,)
        self.cols = [model.field(n) for n in ("hours_since_replacement", "hours_since_inspection", "inspection",
                                              "inspected_depth", "down")]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        m, nf, n = self.m, self.nf, len(obs)
        u, age, x = self.advance(obs)
        self._ew = (1 - EWMA) * self._ew + EWMA * x
        out = np.empty((n, m.n_units, n_inputs(m)))
        out[:, :, :nf] = x
        out[:, :, nf:2 * nf] = self._ew
        out[:, :, 2 * nf] = age / 1000.0
        out[:, :, 2 * nf + 1] = u[:, :, self.cols[1]] / 1000.0
        out[:, :, 2 * nf + 2] = u[:, :, self.cols[2]] > 0.5
        out[:, :, 2 * nf + 3] = u[:, :, self.cols[3]] / 1e-3
        out[:, :, 2 * nf + 4] = u[:, :, self.cols[4]]
        out[:, :, 2 * nf + 5] = obs[:, None, -3] / m.spares
        out[:, :, 2 * nf + 6] = obs[:, None, -2] / max(m.lead_time, 1)
        out[:, :, 2 * nf + 7] = obs[:, None, -1]
        out[:, :, 2 * nf + 8] = 1.0
        return out


def load_weights(model, weights, meta) -> tuple[np.ndarray, dict]:
    """``(W, meta)``: the given weights, else the array ``W`` of the model file ``model`` and its metadata."""
    if weights is None:
        arrays, meta = model_files.load(model)
        if "W" not in arrays:
            raise ValueError(f"model file {model!r} holds no weights 'W'")
        weights = arrays["W"]
    return np.asarray(weights, dtype=float), dict(meta or {})


class FleetCEM(FleetPolicy):
    """Shared linear per-unit policy from a model file written by :func:`train` (or its weights ``W``)."""

    name = "fleet_cem"

    def __init__(self, model=None, weights: np.ndarray | None = None, meta: dict | None = None):
        w, self.meta = load_weights(model, weights, meta)
        if w.ndim != 2 or w.shape[1] != N_ACTIONS:
            raise ValueError(f"weights have shape {w.shape}, expected (n_inputs, {N_ACTIONS})")
        self.W = w
        self.model_path = None if model is None else str(model)

    def bind(self, env):
        super().bind(env)
        self.inputs = UnitInputs(self.model)
        if self.W.shape[0] != n_inputs(self.model):
            raise ValueError(f"model expects {self.W.shape[0]} inputs per unit, this environment gives "
                             f"{n_inputs(self.model)}")
        return self

    def start(self, n_envs):
        self.inputs.start(n_envs)

    def forget(self, rows):
        self.inputs._ew[rows] = 0.0
        self.inputs._age[rows] = 0.0

    def decide(self, obs, depth):
        return (self.inputs(obs) @ self.W).argmax(axis=2).astype(np.int64)

    def params(self):
        return {"model": self.model_path, **{k: self.meta.get(k) for k in ("iterations", "selected")}}


class _Population(FleetPolicy):
    """``P`` weight sets acting on P consecutive blocks of fleets of one vector env (training only).

    ``inputs``: the per-unit input transform (a callable (E, D) → (E, U, n_inputs) with ``start``).
    """

    def __init__(self, weights: np.ndarray, make_inputs=UnitInputs):
        self.Ws = weights  # (P, n_inputs, 5)
        self.make_inputs = make_inputs

    def bind(self, env):
        super().bind(env)
        self.inputs = self.make_inputs(self.model)
        return self

    def start(self, n_envs):
        self.inputs.start(n_envs)

    def decide(self, obs, depth):
        x = self.inputs(obs)
        p = len(self.Ws)
        xb = x.reshape(p, len(obs) // p, self.n_units, -1)
        return np.einsum("peui,pia->peua", xb, self.Ws).argmax(axis=3).reshape(len(obs), self.n_units)


def cross_entropy(vec, dim: int, make_inputs, mean_policy, select, hp: dict, seed: int, time_limit_s: float):
    """The cross-entropy method over shared linear per-unit weights (see the module doc).

    ``vec``: a vector env of population × episodes fleets; ``make_inputs(model)``: the input transform;
    ``mean_policy(W)``: the policy of an iteration mean, scored by ``select``.  Returns (history, (best
    tuning cost, iteration, W), CPU s, wall s).
    """
    from gearbench.envs.fleet_evaluation import rollout

    n_pop, n_elite, n_ep = int(hp["population"]), int(hp["elite"]), int(hp["episodes"])
    if not 2 <= n_elite < n_pop:
        raise ValueError(f"elite = {n_elite} must be in 2..population − 1 = {n_pop - 1}")
    rng = np.random.default_rng(seed)
    mu = np.zeros((dim, N_ACTIONS))
    mu[-1, 0] = hp["full_load_prior"]  # bias: start near "full load"
    sigma = np.full((dim, N_ACTIONS), hp["sigma0"])
    t0, w0 = time.process_time(), time.perf_counter()
    history, best = [], None
    for it in range(int(hp["iterations"])):
        pop = mu + sigma * rng.standard_normal((n_pop, dim, N_ACTIONS))
        seeds = [TRAIN_SEED0 + it * n_ep + i for i in range(n_ep)] * n_pop
        cost = rollout(_Population(pop, make_inputs), vec, seeds)["cost"].reshape(n_pop, n_ep).mean(axis=1)
        elite = pop[np.argsort(cost)[:n_elite]]
        mu = elite.mean(axis=0)
        sigma = np.maximum(elite.std(axis=0), hp["sigma_floor"])
        score = float(select(mean_policy(mu)))
        history.append({"iteration": it, "train_cost_best": float(cost.min()), "train_cost_mean": float(cost.mean()),
                        "tuning_cost": score, "cpu_s": round(time.process_time() - t0, 1)})
        if best is None or score < best[0]:
            best = (score, it, mu.copy())
        if time.process_time() - t0 >= time_limit_s:
            break
    return history, best, round(time.process_time() - t0, 1), round(time.perf_counter() - w0, 1)


def train(out, env_kwargs: dict | None = None, seed: int = 0, time_limit_s: float = 600.0, select=None,
          **hyper) -> dict:
    """Run the cross-entropy method and save the iteration mean that ``select`` ranks best to ``out``.

    ``time_limit_s``: budget in CPU seconds of this process; ``select(policy) -> mean tuning cost``
    (required).  Returns the training record (also in the model's metadata).
    """
    from gearbench.envs.fleet_evaluation import TUNING_BANK, make_vector

    if select is None:
        raise ValueError("select = None: give the function that scores a policy on the tuning episodes")
    hp = {**DEFAULTS, **{k: v for k, v in hyper.items() if k in DEFAULTS}}
    vec = make_vector(int(hp["population"]) * int(hp["episodes"]), TUNING_BANK, **(env_kwargs or {}))
    history, best, cpu, wall = cross_entropy(vec, n_inputs(vec.model), UnitInputs, lambda w: FleetCEM(weights=w),
                                             select, hp, seed, time_limit_s)
    record = {"env": FLEET_ENV_ID, "env_kwargs": env_kwargs or {}, "hyper": hp, "seed": seed, "ewma": EWMA,
              "iterations": len(history), "history": history, "selected": best[1],
              "total_timesteps": int(len(history) * vec.num_envs * vec.model.horizon),
              "train_cpu_s": cpu, "train_wall_s": wall}
    model_files.save(out, {"W": best[2]}, record)
    return record


register("fleet_cem", FleetCEM, model=True, trainer=train, kind="learned", env=FLEET_ENV_ID,
         description="shared linear per-gearbox policy, cross-entropy method on the vectorised fleet env")
