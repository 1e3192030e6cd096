"""Learned policy of ``gearbench/GearFleet-v0``: PPO (stable-baselines3) on the vectorised environment.

Observation transform (:class:`FleetFeatures`, the policy's own, also at evaluation): per unit the log of
every feature ratio and two exponentially weighted averages of it (weights :data:`EWMA`, restarted on a new
pinion), speed / max speed, load / full load, hours / (horizon hours), inspection, inspected depth / 1 mm,
down; then spares / stock, steps to the next spare / lead time, time fraction.

Training (:func:`train`): ``n_envs`` fleets of one :class:`~gearbench.envs.vector.GearFleetVectorEnv` on the
tuning bank, episode seeds from ``TRAIN_SEED0`` (:mod:`gearbench.envs.evaluation`), one torch thread, rewards
× ``reward_scale``; the action logits start with ``full_load_prior`` added to "full load" (a random policy
would inspect, replace or derate 60 % of the time and learn first to stop doing so). ``n_checkpoints`` copies
of the network are kept during training; the one with the lowest mean cost on the tuning episodes is saved
(the evaluation episodes are never seen).  The model file is :mod:`gearbench.envs.model_files` (``.npz``
weights + ``.json``; no pickle); :class:`FleetLearned` runs the network in NumPy (tanh MLP, argmax of each
unit's logits).
"""

from __future__ import annotations

import time

import numpy as np

from gearbench.envs import FLEET_ENV_ID, model_files
from gearbench.envs.evaluation import TRAIN_SEED0
from gearbench.envs.policies import register

from .fleet_policies import EwmaInputs, FleetPolicy

EWMA = (0.3, 0.05)
REQUIRES = ("torch", "stable_baselines3")
DEFAULTS = {"net_arch": (64, 64), "n_steps": 32, "batch_size": 1024, "n_epochs": 4, "gamma": 0.99,
            "gae_lambda": 0.95, "learning_rate": 1e-3, "ent_coef": 0.01, "clip_range": 0.2, "reward_scale": 0.1,
            "full_load_prior": 1.5}


class FleetFeatures(EwmaInputs):
    """The learned policy's observation transform (see the module doc); stateful per fleet."""

    def __init__(self, model):
        super().__init__(model)
        self.ewma_shape = (self.nf, len(EWMA))
        self.dim = model.n_units * (self.nf * (1 + len(EWMA)) + 7) + 3

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        m, nf, n = self.m, self.nf, len(obs)
        u, _, x = self.advance(obs)
        for i, a in enumerate(EWMA):
            self._ew[:, :, :, i] = (1 - a) * self._ew[:, :, :, i] + a * x
        hmax = m.horizon * m.step_hours
        rest = u[:, :, nf:] / np.array([max(m.speeds_hz), m.loads[-1], hmax, hmax, 1.0, 1e-3, 1.0])
        units = np.concatenate([x, self._ew.reshape(n, m.n_units, -1), rest], axis=2).reshape(n, -1)
        fleet = obs[:, -3:] / np.array([m.spares, max(m.lead_time, 1), 1.0])
        return np.concatenate([units, fleet], axis=1).astype(np.float32)


def _mlp_actions(arrays: dict, n_layers: int, x: np.ndarray, n_units: int) -> np.ndarray:
    h = x.astype(np.float64)
    for i in range(n_layers):
        h = np.tanh(h @ arrays[f"mlp_extractor.policy_net.{2 * i}.weight"].T
                    + arrays[f"mlp_extractor.policy_net.{2 * i}.bias"])
    logits = h @ arrays["action_net.weight"].T + arrays["action_net.bias"]
    return logits.reshape(len(x), n_units, -1).argmax(axis=2).astype(np.int64)


class FleetLearned(FleetPolicy):
    """PPO policy network (NumPy forward pass) from a model file written by :func:`train`."""

    name = "fleet_ppo"

    def __init__(self, model=None, arrays: dict | None = None, meta: dict | None = None):
        if arrays is None:
            arrays, meta = model_files.load(model)
        n_layers = meta.get("n_layers")
        if not isinstance(n_layers, int) or not 1 <= n_layers <= 8:
            raise ValueError(f"model metadata: n_layers = {n_layers!r} is outside 1..8")
        for i in range(n_layers):
            if f"mlp_extractor.policy_net.{2 * i}.weight" not in arrays:
                raise ValueError(f"model file: layer {i} of the policy network is missing")
        self.arrays, self.meta, self.n_layers = arrays, meta, n_layers
        self.model_path = None if model is None else str(model)

    def bind(self, env):
        super().bind(env)
        self.features = FleetFeatures(self.model)
        want = self.arrays["mlp_extractor.policy_net.0.weight"].shape[1]
        if want != self.features.dim:
            raise ValueError(f"model expects {want} inputs, this environment gives {self.features.dim}")
        return self

    def start(self, n_envs):
        self.features.start(n_envs)

    def decide(self, obs, depth):
        return _mlp_actions(self.arrays, self.n_layers, self.features(obs), self.n_units)

    def params(self):
        return {"model": self.model_path, **{k: self.meta.get(k) for k in ("total_timesteps", "selected")}}


def _sb3_venv(vec, reward_scale: float):
    from gymnasium import spaces
    from stable_baselines3.common.vec_env import VecEnv

    class FleetVecEnv(VecEnv):
        """stable-baselines3 view of a :class:`GearFleetVectorEnv` (all fleets end at the horizon together)."""

        def __init__(self):
            self.vec = vec
            self.tr = FleetFeatures(vec.model)
            box = spaces.Box(-np.inf, np.inf, (self.tr.dim,), np.float32)
            super().__init__(vec.num_envs, box, vec.single_action_space)
            self._seeded = False

        def reset(self):
            obs, _ = self.vec.reset(seed=None if self._seeded else TRAIN_SEED0)
            self._seeded = True
            self.tr.start(self.num_envs)
            return self.tr(obs)

        def step_async(self, actions):
            self._a = np.asarray(actions, dtype=np.int64).reshape(self.num_envs, -1)

        def step_wait(self):
            obs, r, _, trunc, _ = self.vec.step(self._a)
            x = self.tr(obs)
            infos = [{} for _ in range(self.num_envs)]
            if trunc.any():
                for i in range(self.num_envs):
                    infos[i] = {"TimeLimit.truncated": True, "terminal_observation": x[i]}
                x = self.reset()
            return x, (r * reward_scale).astype(np.float32), trunc.copy(), infos

        def close(self):
            pass

        def get_attr(self, attr_name, indices=None):
            return [getattr(self, attr_name)] * self.num_envs

        def set_attr(self, attr_name, value, indices=None):
            setattr(self, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [None] * self.num_envs

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * self.num_envs

    return FleetVecEnv()


def train(out, env_kwargs: dict | None = None, total_timesteps: int = 2_000_000, n_envs: int = 64,
          seed: int = 0, time_limit_s: float = 600.0, n_checkpoints: int = 6, select=None, **hyper) -> dict:
    """Train PPO and save the checkpoint that ``select(policy) -> mean tuning cost`` ranks best to ``out``.

    ``time_limit_s``: training budget in CPU seconds of this process (``time.process_time``).

    ``select`` (required): scores a :class:`FleetLearned` on the tuning episodes.  Returns the training
    record (also in the model's metadata).
    """
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
    except ModuleNotFoundError as exc:
        raise ModuleNotFoundError(f"fleet_ppo needs {exc.name}: pip install \"gearbench[rl]\"") from exc
    from gearbench.envs.fleet_evaluation import TUNING_BANK, make_vector

    if select is None:
        raise ValueError("select = None: give the function that scores a checkpoint on the tuning episodes")
    hp = {**DEFAULTS, **hyper}
    torch.set_num_threads(1)
    vec = make_vector(n_envs, TUNING_BANK, **(env_kwargs or {}))
    venv = _sb3_venv(vec, hp["reward_scale"])
    arch = list(hp["net_arch"])
    model = PPO("MlpPolicy", venv, n_steps=hp["n_steps"], batch_size=hp["batch_size"], n_epochs=hp["n_epochs"],
                gamma=hp["gamma"], gae_lambda=hp["gae_lambda"], learning_rate=hp["learning_rate"],
                ent_coef=hp["ent_coef"], clip_range=hp["clip_range"], seed=seed, device="cpu", verbose=0,
                policy_kwargs={"net_arch": {"pi": arch, "vf": arch}, "activation_fn": torch.nn.Tanh})
    with torch.no_grad():  # prior: start near "run at full load" (logit + full_load_prior for action 0)
        model.policy.action_net.bias.view(vec.model.n_units, -1)[:, 0] += hp["full_load_prior"]
    checkpoints = []
    t0, w0 = time.process_time(), time.perf_counter()
    every = max(time_limit_s / n_checkpoints, 1.0)

    class Clock(BaseCallback):
        def _on_step(self) -> bool:
            elapsed = time.process_time() - t0
            if elapsed >= every * (len(checkpoints) + 1):
                sd = {k: v.detach().cpu().numpy().astype(np.float64) for k, v in model.policy.state_dict().items()}
                checkpoints.append((self.num_timesteps, elapsed, sd))
            return elapsed < time_limit_s

    model.learn(total_timesteps=total_timesteps, callback=Clock())
    if not checkpoints or checkpoints[-1][0] != model.num_timesteps:
        sd = {k: v.detach().cpu().numpy().astype(np.float64) for k, v in model.policy.state_dict().items()}
        checkpoints.append((model.num_timesteps, time.process_time() - t0, sd))
    meta = {"n_layers": len(arch), "net_arch": arch, "ewma": list(EWMA), "hyper": {k: (list(v) if isinstance(
        v, tuple) else v) for k, v in hp.items()}, "seed": seed, "n_envs": n_envs, "env": FLEET_ENV_ID,
        "env_kwargs": env_kwargs or {}}
    scored = []
    for steps, elapsed, arrays in checkpoints:
        pol = FleetLearned(arrays=arrays, meta=meta)
        scored.append({"timesteps": int(steps), "cpu_s": round(elapsed, 1), "tuning_cost": float(select(pol))})
    best = min(range(len(scored)), key=lambda i: scored[i]["tuning_cost"])
    record = {**meta, "checkpoints": scored, "selected": scored[best]["timesteps"],
              "total_timesteps": int(model.num_timesteps), "train_cpu_s": round(time.process_time() - t0, 1),
              "train_wall_s": round(time.perf_counter() - w0, 1)}
    model_files.save(out, checkpoints[best][2], record)
    return record


register("fleet_ppo", FleetLearned, model=True, trainer=train, requires=REQUIRES, extra="rl", kind="learned",
         env=FLEET_ENV_ID, description="PPO (stable-baselines3) on the vectorised fleet environment")
