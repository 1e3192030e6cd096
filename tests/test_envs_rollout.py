"""Batched episodes in numba against the gymnasium loop, common random numbers of the per-process streams,
and the crossed banks × episodes standard error against the random-effects model it estimates."""

from __future__ import annotations

import numpy as np
import pytest

from baselines import belief as B
from baselines import policies as P
from gearbench.envs import evaluation as E
from gearbench.envs import streams
from gearbench.envs.gear_inspection import INSPECT, KEEP, REPLACE
from tests._tiny_env import env_fixtures, tiny_config

#: 2 speeds × 2 loads, frequent operating changes, a short initiation: every branch of the step is taken
TINY = tiny_config(speeds_rpm=(2400.0, 3000.0), loads=(30.0, 40.0), horizon=150, op_change_prob=0.2)
cache, env, tuning_env = env_fixtures(TINY, other="tuning_env")


POLICIES = [P.RunToFailure(), P.PeriodicReplacement(15.0), P.PeriodicInspection(4.0, 0.4e-3),
            P.FeatureThreshold("residual_rms", 1.04, 0.5), P.FeatureInspection("residual_rms", 1.03, 1.0, 0.4e-3),
            P.FeatureInspection("residual_kurtosis", 1.02, 0.25, 0.0)]


@pytest.mark.parametrize("policy", POLICIES, ids=lambda p: f"{p.name}-{len(p.params())}")
def test_batched_heuristics_equal_the_gym_loop(env, policy):
    """Every total of every episode is the same number (exact equality), and the policy did act."""
    seeds = range(12)
    gym = E.run_episodes(policy, env, seeds, engine="gym")
    fast = E.run_episodes(policy, env, seeds)
    assert fast == gym
    s = E.summarize(gym)
    if policy.name != "run_to_failure":
        assert s["mean_replacements"] + s["mean_inspections"] > 0


@pytest.mark.parametrize("params", [{"replace_threshold": 0.3, "lookahead": 10},
                                    {"replace_threshold": 0.2, "inspect_threshold": 0.05, "lookahead": 5}])
def test_batched_belief_state_equals_the_gym_loop(env, tuning_env, params):
    pol = B.BeliefState(**params).fit(tuning_env)
    seeds = range(8)
    gym = E.run_episodes(pol, env, seeds, engine="gym")
    assert E.run_episodes(pol, env, seeds) == gym
    assert E.summarize(gym)["mean_replacements"] > 0


def _schedule(env, seed, actions):
    _, info = env.reset(seed=seed)
    ops, materials = [(info["speed_rpm"], info["load"])], [env._crack.material]
    for a in actions:
        _, _, _, _, info = env.step(a)
        ops.append((info["speed_rpm"], info["load"]))
        if info["failed"] or a == REPLACE:
            materials.append(env._crack.material)
    return ops, materials


def test_common_random_numbers_hold_after_the_policies_differ(env):
    """Two action sequences that differ from step 3 on (inspections, a replacement, breakages) meet the same
    operating schedule at every step and the same sequence of pinions; a single stream consumed in call order
    (the design this replaces) would desynchronise at the first extra draw."""
    keep = [KEEP] * TINY["horizon"]
    other = [KEEP, KEEP, KEEP, INSPECT, REPLACE, INSPECT] + [KEEP, INSPECT] * ((TINY["horizon"] - 6) // 2)
    ops_a, mat_a = _schedule(env, 5, keep)
    ops_b, mat_b = _schedule(env, 5, other)
    assert ops_a == ops_b
    assert len(set(ops_a)) > 1  # the schedule did change
    n = min(len(mat_a), len(mat_b))
    assert n >= 2
    assert mat_a[:n] == mat_b[:n]
    ops_c, _ = _schedule(env, 6, keep)
    assert ops_c != ops_a  # another seed, another schedule


def test_streams_are_independent_of_each_other():
    """Changing the operating-change probability changes the schedule only: the materials, the inspection
    uniforms and the measurement draws of the same seeds are unchanged."""
    from gearbench import presets
    from gearbench.envs.degradation import CrackGrowth

    g = CrackGrowth.for_system(presets.get("A"))
    a = streams.episode_draws(range(4), 50, 9, 128, 0.1, g)
    b = streams.episode_draws(range(4), 50, 9, 128, 0.5, g)
    for field in ("paris_c", "initial_depth", "initiation_hours", "inspection_u", "draw"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.array_equal(a.op, b.op)
    assert a.paris_c.shape == (4, 101)


# ------------------------------------------------------------------------------------ crossed standard error
def test_crossed_se_estimates_the_random_effects_variance():
    """Oracle: the model x_be = β_b + ε_e + r_be with known σ's, whose mean has the exact variance
    σβ²/B + σε²/n + σr²/(nB).  Over 2000 simulated tables the mean of SE² is within 8 % of it (the Monte-Carlo
    error of that mean is 1.6 %: the bank term has B − 1 = 4 degrees of freedom), and the episode SE without
    the bank term is within 8 % of σε²/n + σr²/(nB)."""
    rng = np.random.default_rng(0)
    nb, n, sb, se_, sr = 5, 40, 1.0, 2.0, 1.0
    exact = sb ** 2 / nb + se_ ** 2 / n + sr ** 2 / (n * nb)
    exact_ep = se_ ** 2 / n + sr ** 2 / (n * nb)
    se2, ep2 = [], []
    for _ in range(2000):
        x = (sb * rng.standard_normal((nb, 1)) + se_ * rng.standard_normal((1, n))
             + sr * rng.standard_normal((nb, n)))
        c = E.crossed_mean_se(x)
        se2.append(c["se"] ** 2)
        ep2.append(c["episode_se"] ** 2)
    assert abs(np.mean(se2) / exact - 1) < 0.08
    assert abs(np.mean(ep2) / exact_ep - 1) < 0.08
    # the bank term matters here: ignoring it understates the SE by a factor > 1.5
    assert np.sqrt(exact / exact_ep) > 1.5


def test_crossed_se_of_one_bank_is_the_episode_se_and_bad_tables_are_refused():
    x = np.array([[1.0, 2.0, 4.0, 7.0]])
    c = E.crossed_mean_se(x)
    assert c["se"] == pytest.approx(np.std(x, ddof=1) / 2.0)
    assert np.isnan(c["bank_se"])
    with pytest.raises(ValueError, match="at least 2 episodes"):
        E.crossed_mean_se([[1.0], [2.0]])
    with pytest.raises(ValueError, match="non-finite"):
        E.crossed_mean_se([[1.0, np.nan], [2.0, 3.0]])
    d = E.paired_banks([[1.0, 2.0, 3.0], [1.5, 2.0, 3.5]], [[0.5, 2.0, 2.0], [1.0, 1.0, 3.0]])
    assert d["mean"] == pytest.approx(np.mean([0.5, 0.0, 1.0, 0.5, 1.0, 0.5]))
    assert d["z"] == pytest.approx(d["mean"] / d["se"])


# ------------------------------------------------------------------------------------ learned policy, batched
def test_batched_learned_policy_equals_the_gym_loop(tmp_path, env, cache):
    pytest.importorskip("stable_baselines3")
    from baselines import rl

    out = tmp_path / "m"
    rl.train(out, env_kwargs={**TINY, "cache_dir": cache}, total_timesteps=256, n_envs=1, n_steps=128,
             batch_size=64, n_epochs=1, progress=False)
    pol = rl.LearnedPolicy(out)
    seeds = range(6)
    gym = E.run_episodes(pol, env, seeds, engine="gym")
    assert E.run_episodes(pol, env, seeds) == gym
