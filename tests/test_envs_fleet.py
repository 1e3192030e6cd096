"""gearbench/GearFleet-v0: gymnasium conformance, the vector env against gymnasium's SyncVectorEnv, streams.

Small configurations (a 5-depth bank of 4 noise draws, 3 simulated revolutions, fast crack growth so that
failures, replacements, unserved requests and autoresets all happen within tens of steps).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from gearbench.envs import FLEET_ENV_ID, fleet_evaluation, measurement
from gearbench.envs import _fleet_kernels as k
from gearbench.envs import policies as registry
from gearbench.envs.fleet import FleetModel, GearFleetEnv
from gearbench.envs.vector import GearFleetVectorEnv

TINY_MEAS = {"revolutions": 3.0, "drop_revolutions": 1.0, "points_per_mesh": 20, "n_slices": 5}
FAST = {"initiation_scale_hours": 6.0, "paris_c_median": 4e-11}


@pytest.fixture(scope="module")
def kw(tmp_path_factory):
    return {"speeds_rpm": (2400.0, 3000.0), "measurement": TINY_MEAS, "n_depths": 5, "n_draws": 4,
            "cache_dir": str(tmp_path_factory.mktemp("fleetcache")), "horizon": 12, "n_units": 3,
            "lead_time": 3, "growth": FAST}


def test_registered_with_vector_entry_point():
    spec = gym.spec(FLEET_ENV_ID)
    assert spec.entry_point == "gearbench.envs.fleet:GearFleetEnv"
    assert spec.vector_entry_point == "gearbench.envs.vector:GearFleetVectorEnv"


def test_check_env_scalar(kw):
    env = gym.make(FLEET_ENV_ID, **kw)
    check_env(env.unwrapped, skip_render_check=True)


def _actions(rng, n_envs, n_units):
    return rng.choice(5, size=(n_envs, n_units), p=[0.55, 0.1, 0.1, 0.15, 0.1]).astype(np.int64)


def test_vector_equals_sync_vector_env_step_for_step(kw):
    """The numba kernel against N pure-Python envs (CrackState + numpy.interp) in gymnasium's SyncVectorEnv.

    Seeded per sub-env (seed + i), 40 steps over three horizons (next-step autoresets), random actions.
    Tolerance: rewards 1e-9 relative (the same IEEE operations in both; only libm calls may differ in the
    last bit), observations exactly equal after the float32 cast up to 1 ulp.
    """
    n = 5
    vec = GearFleetVectorEnv(n, **kw)
    sync = gym.vector.SyncVectorEnv([lambda: GearFleetEnv(**kw) for _ in range(n)])
    o1, _ = vec.reset(seed=7)
    o2, _ = sync.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    seen = np.zeros(4)
    for _ in range(40):
        a = _actions(rng, n, 3)
        r1, r2 = vec.step(a), sync.step(a)
        np.testing.assert_allclose(r1[0], r2[0], rtol=1e-6, atol=0)
        np.testing.assert_allclose(r1[1], r2[1], rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(r1[2], r2[2])
        np.testing.assert_array_equal(r1[3], r2[3])
        counts = np.array([[e._counts[i] for i in range(4)] for e in sync.envs])
        np.testing.assert_array_equal(vec.counts, counts)
        if r1[3].all():
            seen += counts.sum(axis=0)
    assert (seen > 0).all(), f"failures, replacements, inspections, unserved: {seen}"


def test_make_vec_and_gymnasium_vector_contract(kw):
    """The checks gymnasium's vector API implies: batched spaces, seeding, NEXT_STEP autoreset, bad input."""
    vec = gym.make_vec(FLEET_ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kw)
    base = vec.unwrapped if hasattr(vec, "unwrapped") else vec
    assert base.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert vec.observation_space == gym.vector.utils.batch_space(vec.single_observation_space, 3)
    assert vec.action_space == gym.vector.utils.batch_space(vec.single_action_space, 3)
    o, info = vec.reset(seed=1)
    assert vec.observation_space.contains(o)
    assert isinstance(info, dict)
    o_again, _ = vec.reset(seed=1)
    np.testing.assert_array_equal(o, o_again)
    assert not np.array_equal(o, vec.reset(seed=2)[0])
    vec.action_space.seed(0)
    h = base.model.horizon
    for t in range(h):
        obs, r, term, trunc, _ = vec.step(vec.action_space.sample())
        assert vec.observation_space.contains(obs)
        assert r.dtype == np.float64
        assert not term.any()
        assert trunc.all() == (t == h - 1)
    obs, r, term, trunc, _ = vec.step(vec.action_space.sample())  # the autoreset step
    assert (r == 0).all()
    assert not trunc.any()
    assert (obs[:, -1] == 0).all()
    with pytest.raises(TypeError, match="dtype"):
        vec.step(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((2, 3), dtype=int))
    with pytest.raises(ValueError, match=r"0\.\.4"):
        vec.step(np.full((3, 3), 5))


def test_scalar_action_errors(kw):
    env = GearFleetEnv(**kw)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="integer"):
        env.step(np.array([0.5, 0, 0]))
    with pytest.raises(ValueError, match=r"allowed range 0\.\.4"):
        env.step(np.array([0, 7, 0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.array([0, 0]))
    with pytest.raises(ValueError, match="loads"):
        GearFleetEnv(**{**kw, "loads": (20.0, 30.0)})
    with pytest.raises(ValueError, match="crew_size"):
        GearFleetEnv(**{**kw, "crew_size": 4})


def test_kernel_uniform_equals_python_oracle():
    rng = np.random.default_rng(3)
    for _ in range(200):
        key = int(rng.integers(0, 2**63))
        s, u, c, sub = int(rng.integers(4)), int(rng.integers(1000)), int(rng.integers(10**9)), int(rng.integers(16))
        x = k.uniform(np.uint64(key), s, u, c, sub)
        assert x == k.uniform_py(key, s, u, c, sub)
        assert 0.0 <= x < 1.0


def test_uniform_streams_are_uniform():
    """Kolmogorov–Smirnov of 20,000 draws against U(0, 1) (p > 1e-3 for a correct generator)."""
    from scipy.stats import kstest

    x = [k.uniform_py(12345, 3, 1, c, 0) for c in range(20_000)]
    assert kstest(x, "uniform").pvalue > 1e-3


def test_common_random_numbers_across_policies(kw):
    """Unit 1 sees the same pinion, speeds and noise draws whatever unit 0 does (one stream per process).

    Default (slow) growth, so that no breakage couples the units through the crew within the 6 steps.
    """
    slow = {**kw, "growth": None}
    a, b = GearFleetEnv(**slow), GearFleetEnv(**slow)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    w = a.model.unit_width
    for t in range(6):
        oa, *_ = a.step(np.array([0, 0, 0]))
        ob, *_ = b.step(np.array([3 if t % 2 else 2, 0, 0]))  # unit 0 inspected or derated in b only
        np.testing.assert_array_equal(oa[w:2 * w], ob[w:2 * w])
    assert a._crack[0].material == b._crack[0].material


def test_derating_slows_the_crack(kw):
    """Same crack, same hours: a lower load grows it less (Paris law with threshold, lower root stress)."""
    m = FleetModel(**{**kw, "growth": None})
    depth = 0.5e-3
    grown = []
    for lvl in range(3):  # load index 0 = lowest torque
        st = m.tables
        from gearbench.envs.degradation import CrackState, EpisodeMaterial

        c = CrackState(m.growth, EpisodeMaterial(5e-12, 50e-6, 0.0), st)
        c.depth = depth
        c.advance(0.02, m.cph[0], m.stresses[3 + lvl])
        c.advance(2.0, m.cph[0], m.stresses[lvl])
        grown.append(c.depth - depth)
    assert 0.0 < grown[0] < grown[1] < grown[2] < m.growth.critical_depth - depth, grown


def test_shipped_bank_tier(kw, tmp_path, monkeypatch):
    """A bank in SHIPPED_BANKS is used before the cache; a damaged shipped file is ignored (rebuilt)."""
    m = FleetModel(**{**kw, "bank_seed": 9})
    src = m.bank.path
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    target = shipped / src.name
    target.write_bytes(src.read_bytes())
    monkeypatch.setattr(measurement, "SHIPPED_BANKS", shipped)
    monkeypatch.setattr(measurement, "_BANKS", {})
    assert FleetModel(**{**kw, "bank_seed": 9}).bank.path == target
    raw = bytearray(target.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    target.write_bytes(bytes(raw))
    monkeypatch.setattr(measurement, "_BANKS", {})
    bank = FleetModel(**{**kw, "bank_seed": 9}).bank
    assert bank.path != target
    np.testing.assert_array_equal(bank.values, m.bank.values)


def test_fleet_policies_registered_for_their_env_only(kw):
    import baselines.policies  # noqa: F401

    fleet = registry.names(FLEET_ENV_ID)
    assert {"fleet_run_to_failure", "fleet_condition", "fleet_true_state", "fleet_ppo"} <= set(fleet)
    assert not set(fleet) & set(registry.names())


def test_policy_scalar_equals_batch(kw):
    """A fleet policy acting through ``act`` on the scalar env gives the costs of ``act_batch`` on the vector."""
    import baselines.policies  # noqa: F401

    params = {"threshold": 1.02, "derate_threshold": 1.01}
    vec = GearFleetVectorEnv(2, **kw)
    res = fleet_evaluation.rollout(registry.build("fleet_condition", params), vec, [11, 12])
    for i, seed in enumerate([11, 12]):
        env = GearFleetEnv(**kw)
        pol = registry.build("fleet_condition", params).bind(env)
        obs, info = env.reset(seed=seed)
        pol.reset(obs, info)
        total = 0.0
        for _ in range(env.model.horizon):
            obs, r, _, _, info = env.step(pol.act(obs, info))
            total -= r
        assert math.isclose(total, res["cost"][i], rel_tol=1e-9)


def test_banked_standard_error():
    """One bank: the usual SE; banks that differ add their variance (hand-computed components)."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=50)
    mean, se = fleet_evaluation.banked_mean_se([x])
    assert math.isclose(mean, x.mean())
    assert math.isclose(se, x.std(ddof=1) / math.sqrt(50))
    banks = [rng.normal(size=40) + off for off in (0.0, 2.0, 4.0)]
    _, se = fleet_evaluation.banked_mean_se(banks)
    s_w2 = np.mean([b.var(ddof=1) for b in banks])
    sigma_b2 = np.var([b.mean() for b in banks], ddof=1) - s_w2 / 40
    assert math.isclose(se, math.sqrt(s_w2 / 120 + sigma_b2 / 3), rel_tol=1e-9)
    assert se > np.concatenate(banks).std(ddof=1) / math.sqrt(120) * 2


def test_threads_do_not_change_results(kw):
    """Two worker threads (each over half of the fleets) give the one-thread arrays exactly."""
    one, two = GearFleetVectorEnv(130, threads=1, **kw), GearFleetVectorEnv(130, threads=2, **kw)
    assert len(two._ranges) == 2
    np.testing.assert_array_equal(one.reset(seed=3)[0], two.reset(seed=3)[0])
    rng = np.random.default_rng(1)
    for _ in range(30):
        a = _actions(rng, 130, 3)
        r1, r2 = one.step(a), two.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    two.close()
    with pytest.raises(ValueError, match="threads"):
        GearFleetVectorEnv(4, threads=0, **kw)


def test_copy_false_returns_the_buffers_with_the_same_values(kw):
    """``copy=False`` hands out the env's own buffers (no allocation per step), with the values of ``copy=True``."""
    a_env, b_env = GearFleetVectorEnv(4, **kw), GearFleetVectorEnv(4, copy=False, **kw)
    o1, o2 = a_env.reset(seed=5)[0], b_env.reset(seed=5)[0]
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(2)
    first = None
    for _ in range(15):
        act = _actions(rng, 4, 3)
        r1, r2 = a_env.step(act), b_env.step(act.astype(np.int32))
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        first = r2[0] if first is None else first
        assert r2[0] is first  # the same buffer every step
    with pytest.raises(TypeError, match="copy"):
        GearFleetVectorEnv(2, copy="no", **kw)
