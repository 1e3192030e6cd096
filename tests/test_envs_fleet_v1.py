"""gearbench/GearFleet-v1: registration, conformance, vector = scalar step for step, the partial-step inspection,
the fleet allocation of the coordinated reference and the learned policy on belief features.

Small configurations of ``test_envs_fleet`` (tiny feature bank, fast growth).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import baselines.policies  # noqa: F401  (registers the fleet policies)
from baselines import fleet_belief as fb
from baselines import fleet_belief_cem
from baselines.fleet_policies import DERATE, FULL, INSPECT, REPLACE
from gearbench.envs import FLEET_V1_ENV_ID
from gearbench.envs import fleet_evaluation as fe
from gearbench.envs import policies as registry
from gearbench.envs.fleet import V1_DEFAULTS, GearFleetEnv, GearFleetV1Env
from gearbench.envs.vector import GearFleetV1VectorEnv

from .test_envs_fleet import FAST, TINY_MEAS


@pytest.fixture(scope="module")
def kw(tmp_path_factory):
    return {"speeds_rpm": (2400.0, 3000.0), "measurement": TINY_MEAS, "n_depths": 5, "n_draws": 4,
            "cache_dir": str(tmp_path_factory.mktemp("fleetcache")), "horizon": 12, "n_units": 3,
            "lead_time": 3, "growth": FAST}


def test_v1_registered_with_its_defaults(kw):
    spec = gym.spec(FLEET_V1_ENV_ID)
    assert spec.entry_point == "gearbench.envs.fleet:GearFleetV1Env"
    assert spec.vector_entry_point == "gearbench.envs.vector:GearFleetV1VectorEnv"
    env = gym.make(FLEET_V1_ENV_ID, **kw).unwrapped
    assert env.model.pod_a50 == V1_DEFAULTS["pod_a50"]
    assert env.model.inspection_hours == V1_DEFAULTS["inspection_hours"] < env.model.step_hours
    check_env(env, skip_render_check=True)
    assert GearFleetV1Env(**{**kw, "pod_a50": 0.3e-3}).model.pod_a50 == 0.3e-3  # an override wins
    assert GearFleetEnv(**kw).model.inspection_hours == GearFleetEnv(**kw).model.step_hours  # v0 unchanged


def test_v1_vector_equals_sync_vector_env_step_for_step(kw):
    """The numba kernel against N pure-Python v1 envs; many inspections so that partial ones and finds occur.

    Tolerances as in ``test_envs_fleet``: rewards 1e-9 relative, observations equal up to float32 rounding.
    """
    n = 5
    vec = gym.make_vec(FLEET_V1_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    sync = gym.vector.SyncVectorEnv([lambda: GearFleetV1Env(**kw) for _ in range(n)])
    o1, _ = vec.reset(seed=11)
    o2, _ = sync.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(4)
    found = ran_after = 0
    f_insp = sync.envs[0].model.field("inspection")
    width = sync.envs[0].model.unit_width
    for _ in range(40):
        a = rng.choice(5, size=(n, 3), p=[0.4, 0.1, 0.1, 0.3, 0.1]).astype(np.int64)
        r1, r2 = vec.step(a), sync.step(a)
        np.testing.assert_allclose(r1[0], r2[0], rtol=1e-6, atol=0)
        np.testing.assert_allclose(r1[1], r2[1], rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(r1[3], r2[3])
        insp = r2[0][:, f_insp:3 * width:width]
        found += int((insp == 1).sum())
        ran_after += int((insp == 0).sum())
    assert found > 0, found
    assert ran_after > 0, ran_after


def test_partial_inspection_runs_the_rest_of_the_step_or_stops_on_a_find(kw):
    """Nothing found: cost c_i + price·t_i and the unit runs step − t_i hours; a find: c_i + price·step, no run."""
    one = {**kw, "n_units": 1, "crew_size": 1}
    env = GearFleetV1Env(**one)
    m = env.model
    env.reset(seed=0)
    h = m.field("hours_since_replacement")
    obs, r, *_ = env.step(np.array([INSPECT]))  # a new pinion: depth 0, never found
    assert obs[m.field("inspection")] == 0
    assert math.isclose(obs[h], m.step_hours - m.inspection_hours, rel_tol=1e-6)
    assert math.isclose(-r, m.cost_inspection + m.price_per_hour * m.inspection_hours, rel_tol=1e-12)
    env._crack[0].depth = 0.8 * m.growth.critical_depth  # PoD ~ 1
    before = env._since_repl[0]
    obs, r, *_ = env.step(np.array([INSPECT]))
    assert obs[m.field("inspection")] == 1
    assert env._since_repl[0] == before
    assert math.isclose(-r, m.cost_inspection + m.price_per_hour * m.step_hours, rel_tol=1e-12)


def test_bad_inspection_hours_names_the_field(kw):
    for bad in (0.0, 3.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="inspection_hours"):
            GearFleetV1Env(**{**kw, "inspection_hours": bad})
    with pytest.raises(TypeError, match="inspection_hours"):
        GearFleetV1Env(**{**kw, "inspection_hours": "1"})


def test_allocate_serves_the_most_urgent_within_crew_and_spares():
    """Down units first; then the replacement of highest urgency; inspections by find probability; the requests
    left over run derated."""
    act = np.array([[REPLACE, REPLACE, INSPECT, INSPECT, FULL]])
    urgency = np.array([[0.3, 0.9, 0.0, 0.0, 0.0]])
    find = np.array([[0.0, 0.0, 0.1, 0.4, 0.0]])
    down = np.zeros((1, 5), dtype=bool)
    out = fb.allocate(act, urgency, find, down, np.array([1]), crew_size=2)
    np.testing.assert_array_equal(out, [[DERATE, REPLACE, DERATE, INSPECT, FULL]])
    down[0, 4] = True  # a broken unit takes a crew member and the spare
    out = fb.allocate(act, urgency, find, down, np.array([1]), crew_size=2)
    np.testing.assert_array_equal(out, [[DERATE, DERATE, DERATE, INSPECT, FULL]])
    out = fb.allocate(act, urgency, find, down, np.array([2]), crew_size=3)
    np.testing.assert_array_equal(out, [[DERATE, REPLACE, DERATE, INSPECT, FULL]])


def test_belief_partial_inspection_updates_before_the_run(kw):
    """A nothing-found partial inspection: (1 − PoD) at the depths *before* the run, then the run's growth.

    With the flat filter (no growth, flat likelihood) of ``test_fleet_belief_cem`` and the partial-step moves
    also set to stay, the posterior is ∝ prior × (1 − PoD(a)) (Bayes' rule by hand); with the real moves it
    differs (the order matters), which the test also checks.
    """
    from .test_fleet_belief_cem import _flat_filter, _run_filter, _units

    vec = GearFleetV1VectorEnv(1, **{**kw, "n_draws": 16})
    pol = registry.build("fleet_belief", {}).fit(vec).bind(vec)
    arrays = _flat_filter(pol)
    n = pol.n_c * pol.n_depths
    arrays[15] = np.minimum(np.arange(n, dtype=np.int64), n - 2)[None].repeat(arrays[15].shape[0], axis=0)
    arrays[16] = np.zeros_like(arrays[16])
    arrays[16][:, n - 1] = 1.0
    arrays[17] = np.ones_like(arrays[17])
    n_u = vec.model.n_units
    rng = np.random.default_rng(1)
    st = rng.random((1, n_u, 1 + n))
    st[..., 0] = 0.0  # every unit cracked: no initiation mass to move
    st /= st.sum(axis=2, keepdims=True)
    before = st.copy()
    ages = np.full((1, n_u), 5.0)
    _run_filter(pol, arrays, _units(pol, 6.5, inspection=0.0), np.zeros(1, dtype=bool), st, ages)
    pod = np.concatenate([[0.0], np.tile(arrays[2], pol.n_c)])
    want = before * (1.0 - pod)
    want /= want.sum(axis=2, keepdims=True)
    np.testing.assert_allclose(st, want, rtol=1e-10)


def test_belief_cem_trains_on_belief_features_and_reloads(kw, tmp_path):
    """The learned policy on belief features: trains, selects on the tuning episodes, reloads to the same cost."""
    big = {**kw, "n_draws": 16, "horizon": 30}
    seeds = list(range(700, 708))
    tune = fe.make_vector(len(seeds), fe.TUNING_BANK, **big)

    def score(policy):
        return float(fe.rollout(policy, tune, seeds)["cost"].mean())

    rec = fleet_belief_cem.train(tmp_path / "bcem", env_kwargs=big, select=score, population=4, elite=2,
                                 episodes=2, iterations=2, time_limit_s=600)
    costs = [h["tuning_cost"] for h in rec["history"]]
    assert rec["selected"] == int(np.argmin(costs))
    pol = registry.build("fleet_belief_cem", model=tmp_path / "bcem").fit(tune)
    assert math.isclose(score(pol), min(costs), rel_tol=1e-12)
    x = pol.inputs(np.zeros((1, tune.model.obs_dim), dtype=np.float32))
    assert x.shape == (1, tune.model.n_units, fleet_belief_cem.N_INPUTS)
    with pytest.raises(ValueError, match="weights"):
        fleet_belief_cem.FleetBeliefCEM(weights=np.zeros((3, 5)))


def test_coordinated_reference_runs_and_requests_what_can_be_served(kw):
    """The coordinated reference never leaves a request unserved (it asks only for what the crew and stock
    can serve), unlike the per-unit reference with the same thresholds."""
    seeds = list(range(300, 316))
    vec = GearFleetV1VectorEnv(len(seeds), **{**kw, "n_draws": 16, "horizon": 40})
    params = {"replace_threshold": 0.5, "inspect_threshold": 0.01, "inspect_gap_hours": 0.0}
    coord = fe.rollout(registry.build("fleet_belief_coordinated", params).fit(vec), vec, seeds)
    plain = fe.rollout(registry.build("fleet_belief", params).fit(vec), vec, seeds)
    assert coord["unserved"].sum() == 0
    assert plain["unserved"].sum() > 0
    assert coord["inspections"].sum() > 0
