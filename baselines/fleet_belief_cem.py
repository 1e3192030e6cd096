"""Learned policy on belief features of ``gearbench/GearFleet-v*``: a shared linear per-gearbox policy, CEM.

A belief-MDP learned policy: its input is not the raw observation but the summary of each gearbox's belief
that the grid filter of :class:`baselines.fleet_belief.FleetBelief` keeps (the filter's likelihoods learnt on
the tuning bank, :meth:`FleetBeliefCEM.fit`), with the fleet's resources.  What it learns is the decision
rule on that summary, by the cross-entropy method of :mod:`baselines.fleet_cem` on the vectorised
environment (:func:`baselines.fleet_cem.cross_entropy`); the filter itself is not learned.

Input per gearbox (:class:`BeliefInputs`): posterior probability of a breakage within the filter's lookahead
at full load, posterior probability that an inspection finds the crack, both also as log10 (floored at
1e−6) / 6, posterior mean depth / 1 mm, hours since replacement and since inspection / 1000 h, inspection
found (0/1), down (0/1), spares on hand / stock, steps to the next spare / lead time, time fraction, 1.
Action: argmax of the five logits x·W (W shared by every gearbox).  Model file: ``W`` and JSON metadata
(:mod:`gearbench.envs.model_files`, no pickle), with the filter's settings.
"""

from __future__ import annotations

import numpy as np

from gearbench.envs import FLEET_ENV_ID, model_files
from gearbench.envs.policies import register

from .fleet_belief import FleetBelief
from .fleet_cem import DEFAULTS as CEM_DEFAULTS
from .fleet_cem import N_ACTIONS, cross_entropy, load_weights
from .fleet_policies import FleetPolicy

N_INPUTS = 13
#: The filter of the inputs: its settings of the tuned reference on GearFleet-v0 (lookahead 6 steps).
FILTER = {"lookahead": 6, "n_c": 5, "n_depths": 120}
#: CEM settings: a smaller population and episode batch than the raw-observation CEM (the filter costs more
#: per step than the raw transform; the input has fewer dimensions).
DEFAULTS = {**CEM_DEFAULTS, "population": 16, "elite": 4, "episodes": 16}


class BeliefInputs:
    """Per-unit inputs from a fitted :class:`FleetBelief` (see the module doc); stateful per fleet."""

    def __init__(self, belief: FleetBelief, model):
        self.belief, self.m = belief, model

    def bind(self, env) -> None:
        self.belief.bind(env)

    def start(self, n_envs: int) -> None:
        self.belief._state_for = None

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        m, b = self.m, self.belief
        self.action = b.act_batch(obs)  # advances the filter; its own decision (the reference's) is kept aside
        s = b.summary
        u = b.units(obs)
        n = len(obs)
        out = np.empty((n, m.n_units, N_INPUTS))
        out[:, :, 0] = s[:, :, 0]
        out[:, :, 1] = s[:, :, 1]
        out[:, :, 2] = np.log10(np.maximum(s[:, :, 0], 1e-6)) / 6.0
        out[:, :, 3] = np.log10(np.maximum(s[:, :, 1], 1e-6)) / 6.0
        out[:, :, 4] = s[:, :, 2] / 1e-3
        out[:, :, 5] = u[:, :, m.field("hours_since_replacement")] / 1000.0
        out[:, :, 6] = u[:, :, m.field("hours_since_inspection")] / 1000.0
        out[:, :, 7] = u[:, :, m.field("inspection")] > 0.5
        out[:, :, 8] = u[:, :, m.field("down")]
        out[:, :, 9] = obs[:, None, -3] / m.spares
        out[:, :, 10] = obs[:, None, -2] / max(m.lead_time, 1)
        out[:, :, 11] = obs[:, None, -1]
        out[:, :, 12] = 1.0
        return out


class OnBeliefFeatures(FleetPolicy):
    """A fleet policy deciding on the belief filter's per-unit summary (:class:`BeliefInputs`) of ``self.belief``."""

    def fit(self, env):
        """The filter's feature likelihoods from the feature bank of ``env`` (the tuning bank)."""
        self.belief.fit(env)
        return self

    def bind(self, env):
        super().bind(env)
        self.inputs = BeliefInputs(self.belief, self.model)
        self.inputs.bind(env)
        return self

    def start(self, n_envs):
        self.inputs.start(n_envs)


class FleetBeliefCEM(OnBeliefFeatures):
    """Learned (on belief features) shared linear per-unit policy; model file of :func:`train` or weights ``W``.

    ``fit(tuning_env)`` learns the filter's feature likelihoods (as :class:`FleetBelief` does) before use.
    """

    name = "fleet_belief_cem"

    def __init__(self, model=None, weights: np.ndarray | None = None, meta: dict | None = None):
        w, self.meta = load_weights(model, weights, meta)
        if w.shape != (N_INPUTS, N_ACTIONS):
            raise ValueError(f"weights have shape {w.shape}, expected ({N_INPUTS}, {N_ACTIONS})")
        self.W = w
        self.model_path = None if model is None else str(model)
        self.belief = FleetBelief(**FILTER)

    def decide(self, obs, depth):
        return (self.inputs(obs) @ self.W).argmax(axis=2).astype(np.int64)

    def params(self):
        return {"model": self.model_path, **{k: self.meta.get(k) for k in ("iterations", "selected")}}


def train(out, env_kwargs: dict | None = None, seed: int = 0, time_limit_s: float = 600.0, select=None,
          **hyper) -> dict:
    """Cross-entropy method on the belief inputs; save the iteration mean that ``select`` ranks best to ``out``.

    ``time_limit_s``: CPU seconds of this process; ``select(policy) -> mean tuning cost`` (required; it gets
    fitted policies).  Returns the training record (also in the model's metadata).
    """
    from gearbench.envs.fleet_evaluation import TUNING_BANK, make_vector

    if select is None:
        raise ValueError("select = None: give the function that scores a policy on the tuning episodes")
    hp = {**DEFAULTS, **{k: v for k, v in hyper.items() if k in DEFAULTS}}
    vec = make_vector(int(hp["population"]) * int(hp["episodes"]), TUNING_BANK, **(env_kwargs or {}))
    fitted = FleetBelief(**FILTER).fit(vec)

    def make_inputs(model):
        b = FleetBelief(**FILTER)
        b._lik = fitted._lik
        return BeliefInputs(b, model)

    class _Bound:  # the population's inputs bind their filter to the training env on first use
        def __init__(self, model):
            self.inner = make_inputs(model)
            self.inner.bind(vec)

        def start(self, n_envs):
            self.inner.start(n_envs)

        def __call__(self, obs):
            return self.inner(obs)

    def mean_policy(w):
        pol = FleetBeliefCEM(weights=w)
        pol.belief._lik = fitted._lik
        return pol

    history, best, cpu, wall = cross_entropy(vec, N_INPUTS, _Bound, mean_policy, select, hp, seed, time_limit_s)
    record = {"env": FLEET_ENV_ID, "env_kwargs": env_kwargs or {}, "hyper": hp, "seed": seed, "filter": FILTER,
              "iterations": len(history), "history": history, "selected": best[1],
              "total_timesteps": int(len(history) * vec.num_envs * vec.model.horizon),
              "train_cpu_s": cpu, "train_wall_s": wall}
    model_files.save(out, {"W": best[2]}, record)
    return record


register("fleet_belief_cem", FleetBeliefCEM, model=True, trainer=train, kind="learned", env=FLEET_ENV_ID,
         description="learned, on belief features: shared linear per-gearbox policy on the grid filter's summary, "
                     "cross-entropy method")
