"""Learned policy on belief features of ``gearbench/GearFleet-v*``: DAgger from the belief-state reference.

Imitation learning (DAgger, Ross, Gordon & Bagnell 2011, "A reduction of imitation learning and structured
prediction to no-regret online learning"): a classifier shared by every gearbox learns the action of the
belief-state reference :class:`baselines.fleet_belief.FleetBelief` (the teacher) from the per-unit belief
inputs of :class:`baselines.fleet_belief_cem.BeliefInputs` (the grid filter's summary with the fleet's
resources; 13 numbers per gearbox).  The teacher's action is a label, never an input.

Training (:func:`train`, on the vectorised environment, tuning bank): iteration 0 runs the teacher on
``episodes`` fresh training episodes (seeds from ``TRAIN_SEED0``) and records (inputs, teacher action) of every
gearbox-step; iteration i ≥ 1 runs the classifier of iteration i − 1 (the learner's own state distribution)
on new training episodes, labels every visited state with the teacher's action, adds them to the data set and
refits.  The classifier is a CART decision tree (``sklearn.tree.DecisionTreeClassifier``, Gini impurity, depth
≤ ``max_depth``, leaves ≥ ``min_samples_leaf``); the tree of every iteration is scored on the tuning episodes
(``select``) and the best is saved (evaluation episodes are never seen).  Model file
(:mod:`gearbench.envs.model_files`, no pickle): the tree as float arrays ``left``, ``right`` (child node, −1
at a leaf), ``feature``, ``threshold`` (go left when input ≤ threshold, inputs as float32 as CART fits them),
``action`` (the leaf's action), and JSON metadata (teacher, filter, agreement per iteration).

The teacher's parameters (:data:`TEACHER`) are those ``fleet_belief`` was tuned to on the v1 tuning episodes
(``docs/policies/fleet_v1.md``); its lookahead is the inputs' filter's (6 steps), so the teacher decides on
the very summary the learner sees.
"""

from __future__ import annotations

import time

import numpy as np

from gearbench.envs import FLEET_ENV_ID, model_files
from gearbench.envs.evaluation import TRAIN_SEED0
from gearbench.envs.policies import register

from .fleet_belief import FleetBelief
from .fleet_belief_cem import FILTER, N_INPUTS, BeliefInputs, OnBeliefFeatures
from .fleet_cem import N_ACTIONS

#: The teacher: ``fleet_belief`` with its parameters tuned on the GearFleet-v1 tuning episodes.
TEACHER = {"replace_threshold": 0.5, "derate_threshold": 2.0, "inspect_threshold": 0.05, "inspect_gap_hours": 8.0,
           **FILTER}
DEFAULTS = {"iterations": 6, "episodes": 32, "max_depth": 12, "min_samples_leaf": 5}
_ARRAYS = ("left", "right", "feature", "threshold", "action")


def _check_hyper(hp: dict) -> None:
    for name, lo, hi in (("iterations", 1, 100), ("episodes", 1, 4096), ("max_depth", 1, 40),
                         ("min_samples_leaf", 1, 100_000)):
        x = hp[name]
        if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or not lo <= x <= hi:
            raise ValueError(f"{name} = {x!r} is outside the allowed range {lo}..{hi} (an integer)")


class Tree:
    """A fitted CART tree as plain arrays; ``predict(x)`` → actions (see the module doc for the arrays)."""

    def __init__(self, arrays: dict):
        missing = [k for k in _ARRAYS if k not in arrays]
        if missing:
            raise ValueError(f"tree arrays: {missing} missing (expected {list(_ARRAYS)})")
        a = {k: np.asarray(arrays[k], dtype=float) for k in _ARRAYS}
        n = a["left"].shape
        if len(n) != 1 or n[0] < 1 or any(a[k].shape != n for k in _ARRAYS):
            raise ValueError(f"tree arrays: shapes {[a[k].shape for k in _ARRAYS]}, expected one common (nodes,)")
        ints = {k: a[k].astype(np.int64) for k in ("left", "right", "feature", "action")}
        for k, v in ints.items():
            if not np.array_equal(v, a[k]):
                raise ValueError(f"tree arrays: {k} holds non-integer values")
        leaf = ints["left"] < 0
        inner = ~leaf
        nodes = n[0]
        for k, lo, hi, rows in (("left", 1, nodes - 1, inner), ("right", 1, nodes - 1, inner),
                                ("feature", 0, N_INPUTS - 1, inner), ("action", 0, N_ACTIONS - 1, leaf)):
            v = ints[k][rows]
            if v.size and not (v.min() >= lo and v.max() <= hi):
                raise ValueError(f"tree arrays: {k} = {v.min()}..{v.max()} is outside the allowed range {lo}..{hi}")
        if np.any(ints["right"][leaf] >= 0) or np.any(ints["left"][inner] <= np.flatnonzero(inner)):
            raise ValueError("tree arrays: left/right do not describe a tree (children after their parent)")
        self.arrays = a
        self.left, self.right, self.feature, self.action = (ints[k] for k in ("left", "right", "feature", "action"))
        self.threshold = a["threshold"]
        self.depth = _depth(self.left, self.right)

    @classmethod
    def from_sklearn(cls, clf) -> Tree:
        t = clf.tree_
        classes = clf.classes_.astype(float)
        return cls({"left": t.children_left.astype(float), "right": t.children_right.astype(float),
                    "feature": np.where(t.children_left < 0, 0, t.feature).astype(float),
                    "threshold": np.where(t.children_left < 0, 0.0, t.threshold),
                    "action": classes[t.value[:, 0, :].argmax(axis=1)]})

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Actions of inputs ``x`` (..., N_INPUTS)."""
        flat = np.asarray(x, dtype=np.float32).reshape(-1, N_INPUTS).astype(np.float64)
        node = np.zeros(len(flat), dtype=np.int64)
        rows = np.arange(len(flat))
        for _ in range(self.depth):
            inner = self.left[node] >= 0
            go_left = flat[rows, self.feature[node]] <= self.threshold[node]
            node = np.where(inner, np.where(go_left, self.left[node], self.right[node]), node)
        return self.action[node].reshape(np.shape(x)[:-1])


def _depth(left, right) -> int:
    depth = np.zeros(len(left), dtype=np.int64)
    for i in range(len(left)):  # children come after their parent (checked)
        if left[i] >= 0:
            depth[left[i]] = depth[right[i]] = depth[i] + 1
    return int(depth.max())


class FleetBeliefDAgger(OnBeliefFeatures):
    """Learned (DAgger from the belief reference) per-unit tree on belief inputs; model file of :func:`train`.

    ``fit(tuning_env)`` learns the filter's feature likelihoods (as :class:`FleetBelief` does) before use.
    """

    name = "fleet_belief_dagger"

    def __init__(self, model=None, tree: Tree | None = None, meta: dict | None = None):
        if tree is None:
            if model is None:
                raise ValueError("model = None and tree = None: give a model file written by train()")
            arrays, meta = model_files.load(model)
            tree = Tree(arrays)
        self.tree, self.meta = tree, dict(meta or {})
        self.model_path = None if model is None else str(model)
        self.belief = FleetBelief(**TEACHER)

    def decide(self, obs, depth):
        return self.tree.predict(self.inputs(obs)).astype(np.int64)

    def params(self):
        return {"model": self.model_path, **{k: self.meta.get(k) for k in ("iterations", "selected")}}


def _collect(vec, seeds, learner: Tree | None, lik) -> tuple[np.ndarray, np.ndarray, float]:
    """One episode per seed: (inputs, teacher actions) of every gearbox-step, learner–teacher agreement.

    ``learner`` None: the teacher acts (DAgger's first iteration); else the tree acts.
    """
    teacher = FleetBelief(**TEACHER)
    teacher._lik = lik
    inputs = BeliefInputs(teacher, vec.model)
    inputs.bind(vec)
    inputs.start(vec.num_envs)
    obs, _ = vec.reset(seed=list(seeds))
    xs, ys, agree = [], [], 0
    for _ in range(vec.model.horizon):
        x = inputs(obs)
        y = inputs.action
        a = y if learner is None else learner.predict(x).astype(np.int64)
        agree += int((a == y).sum())
        xs.append(x.reshape(-1, N_INPUTS).astype(np.float32))
        ys.append(y.reshape(-1).astype(np.int8))
        obs, *_ = vec.step(a)
    x, y = np.concatenate(xs), np.concatenate(ys)
    return x, y, agree / len(y)


def train(out, env_kwargs: dict | None = None, seed: int = 0, time_limit_s: float = 600.0, select=None,
          **hyper) -> dict:
    """DAgger from the belief reference (see the module doc); save the tree that ``select`` ranks best to ``out``.

    ``time_limit_s``: CPU seconds of this process (checked after each iteration); ``select(policy) -> mean
    tuning cost`` (required; it gets fitted policies).  Hyper-parameters: :data:`DEFAULTS` (others ignored).
    Returns the training record (also in the model's metadata).
    """
    from sklearn.tree import DecisionTreeClassifier

    from gearbench.envs.fleet_evaluation import TUNING_BANK, make_vector

    if select is None:
        raise ValueError("select = None: give the function that scores a policy on the tuning episodes")
    hp = {**DEFAULTS, **{k: v for k, v in hyper.items() if k in DEFAULTS}}
    _check_hyper(hp)
    n_ep = hp["episodes"]
    t0, w0 = time.process_time(), time.perf_counter()
    vec = make_vector(n_ep, TUNING_BANK, **(env_kwargs or {}))
    lik = FleetBelief(**TEACHER).fit(vec)._lik
    xs, ys, history, best, learner = [], [], [], None, None
    for it in range(hp["iterations"]):
        seeds = [TRAIN_SEED0 + it * n_ep + i for i in range(n_ep)]
        x, y, agree = _collect(vec, seeds, learner, lik)
        xs.append(x)
        ys.append(y)
        clf = DecisionTreeClassifier(max_depth=hp["max_depth"], min_samples_leaf=hp["min_samples_leaf"],
                                     random_state=seed).fit(np.concatenate(xs), np.concatenate(ys))
        learner = Tree.from_sklearn(clf)
        pol = FleetBeliefDAgger(tree=learner)
        pol.belief._lik = lik
        score = float(select(pol))
        history.append({"iteration": it, "samples": int(sum(len(v) for v in ys)), "nodes": int(clf.tree_.node_count),
                        "agreement_on_visited": round(agree, 5), "tuning_cost": score,
                        "cpu_s": round(time.process_time() - t0, 1)})
        if best is None or score < best[0]:
            best = (score, it, learner)
        if time.process_time() - t0 >= time_limit_s:
            break
    record = {"env": FLEET_ENV_ID, "env_kwargs": env_kwargs or {}, "hyper": hp, "seed": seed, "teacher": TEACHER,
              "filter": FILTER, "iterations": len(history), "history": history, "selected": best[1],
              "total_timesteps": int(len(history) * vec.num_envs * vec.model.horizon),
              "train_cpu_s": round(time.process_time() - t0, 1), "train_wall_s": round(time.perf_counter() - w0, 1)}
    model_files.save(out, best[2].arrays, record)
    return record


register("fleet_belief_dagger", FleetBeliefDAgger, model=True, trainer=train, kind="learned", env=FLEET_ENV_ID,
         description="learned: DAgger from the belief reference, on belief features (a decision tree shared by "
                     "every gearbox)")
