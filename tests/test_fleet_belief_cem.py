"""GearFleet-v0 policies: the belief-state reference's filter (against closed forms) and the CEM-trained policy.

Small configuration of ``test_envs_fleet`` (tiny feature bank, fast growth).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import weibull_min

import baselines.policies  # noqa: F401  (registers the fleet policies)
from baselines import fleet_belief as fb
from baselines import fleet_cem
from gearbench.envs import fleet_evaluation as fe
from gearbench.envs import policies as registry
from gearbench.envs.vector import GearFleetVectorEnv

from .test_envs_fleet import FAST, TINY_MEAS


@pytest.fixture(scope="module")
def kw(tmp_path_factory):
    return {"speeds_rpm": (2400.0, 3000.0), "measurement": TINY_MEAS, "n_depths": 5, "n_draws": 16,
            "cache_dir": str(tmp_path_factory.mktemp("fleetcache")), "horizon": 40, "n_units": 3,
            "lead_time": 3, "growth": FAST}


def _flat_filter(pol, n_e=1):
    """The bound policy's arrays with no growth, no breakage and a flat feature likelihood."""
    arrays = list(pol._arrays)
    n = pol.n_c * pol.n_depths
    arrays[4] = np.arange(n, dtype=np.int64).reshape(1, n).repeat(arrays[4].shape[0], axis=0)  # lo: stay
    arrays[4] = np.minimum(arrays[4], n - 2)
    arrays[5] = np.zeros_like(arrays[5])  # w
    arrays[5][:, n - 1] = 1.0             # the last cell stays in the last cell
    arrays[6] = np.ones_like(arrays[6])   # keep
    for i in (10, 13):                    # inverse covariances: 0 → flat likelihood
        arrays[i] = np.zeros_like(arrays[i])
    for i in (11, 14):
        arrays[i] = np.zeros_like(arrays[i])
    return arrays


def _run_filter(pol, arrays, units, fresh, st, ages):
    act = np.zeros(units.shape[:2], dtype=np.int64)
    pf = np.zeros((*units.shape[:2], 3))
    m = pol.model
    fb._filter_and_decide(units, fresh, st, ages, pf, act, pol._cols, pol._dec, pol.n_c, pol.n_depths,
                          m.speeds_hz, m.load_arr, *arrays)
    return act, pf[..., 0]


def _units(pol, age, inspection=-1.0):
    m = pol.model
    u = np.zeros((1, m.n_units, m.unit_width), dtype=np.float32)
    u[..., :len(m.features)] = 1.0
    u[..., m.field("speed")] = m.speeds_hz[0]
    u[..., m.field("load")] = m.loads[-1]
    u[..., m.field("hours_since_replacement")] = age
    u[..., m.field("inspection")] = inspection
    return u


def test_belief_initiation_is_the_weibull_survival_function(kw):
    """With a flat likelihood, no growth and no breakage, P(no crack yet | age t) = exp(−(t/λ)^k) (closed form)."""
    vec = GearFleetVectorEnv(1, **kw)
    pol = registry.build("fleet_belief", {}).fit(vec).bind(vec)
    arrays = _flat_filter(pol)
    g = vec.model.growth
    st = np.zeros((1, vec.model.n_units, 1 + pol.n_c * pol.n_depths))
    ages = np.zeros((1, vec.model.n_units))
    _run_filter(pol, arrays, _units(pol, 0.0), np.ones(1, dtype=bool), st, ages)
    assert st[0, 0, 0] == 1.0
    for t in (2.0, 4.0, 7.5, 12.0):
        _run_filter(pol, arrays, _units(pol, t), np.zeros(1, dtype=bool), st, ages)
        want = weibull_min.sf(t, g.initiation_shape, scale=g.initiation_scale_hours)
        assert math.isclose(st[0, 0, 0], want, rel_tol=1e-12), (t, st[0, 0, 0], want)
        np.testing.assert_allclose(st[0, :, 1:].sum(axis=1), 1.0 - want, rtol=1e-12)


def test_belief_missed_inspection_multiplies_by_one_minus_pod(kw):
    """A "nothing found" inspection: posterior ∝ prior × (1 − PoD(a)) (Bayes' rule, computed here by hand)."""
    vec = GearFleetVectorEnv(1, **kw)
    pol = registry.build("fleet_belief", {}).fit(vec).bind(vec)
    arrays = _flat_filter(pol)
    n_u, n = vec.model.n_units, pol.n_c * pol.n_depths
    rng = np.random.default_rng(0)
    st = rng.random((1, n_u, 1 + n))
    st /= st.sum(axis=2, keepdims=True)
    before = st.copy()
    ages = np.full((1, n_u), 5.0)
    _run_filter(pol, arrays, _units(pol, 5.0, inspection=0.0), np.zeros(1, dtype=bool), st, ages)
    pod = np.concatenate([[0.0], np.tile(arrays[2], pol.n_c)])
    want = before * (1.0 - pod)
    want /= want.sum(axis=2, keepdims=True)
    np.testing.assert_allclose(st, want, rtol=1e-12)


def test_belief_beats_run_to_failure_and_checks_its_input(kw):
    """On the same episodes (common random numbers) acting on the belief costs less than never acting."""
    seeds = list(range(500, 532))
    vec = GearFleetVectorEnv(len(seeds), **kw)
    pol = registry.build("fleet_belief", {"replace_threshold": 0.3, "lookahead": 4}).fit(vec)
    belief = fe.rollout(pol, vec, seeds)
    rtf = fe.rollout(registry.build("fleet_run_to_failure"), vec, seeds)
    assert belief["failures"].sum() < 0.7 * rtf["failures"].sum()
    assert belief["cost"].mean() < rtf["cost"].mean()
    with pytest.raises(ValueError, match="fit"):
        registry.build("fleet_belief", {}).bind(vec)
    with pytest.raises(ValueError, match="replace_threshold"):
        registry.build("fleet_belief", {"replace_threshold": 0.0})
    with pytest.raises(ValueError, match="lookahead"):
        registry.build("fleet_belief", {"lookahead": 0})


def test_cem_trains_selects_on_tuning_episodes_and_reloads(kw, tmp_path):
    """The saved weights are the iteration mean of the lowest tuning cost, and reloading them reproduces it."""
    seeds = list(range(900, 916))
    tune = GearFleetVectorEnv(len(seeds), **kw)

    def score(policy):
        return float(fe.rollout(policy, tune, seeds)["cost"].mean())

    rec = fleet_cem.train(tmp_path / "cem", env_kwargs=kw, select=score, population=6, elite=2, episodes=4,
                          iterations=3, time_limit_s=600)
    costs = [h["tuning_cost"] for h in rec["history"]]
    assert len(costs) == 3
    assert rec["selected"] == int(np.argmin(costs))
    pol = registry.build("fleet_cem", model=tmp_path / "cem")
    assert math.isclose(score(pol), min(costs), rel_tol=1e-12)
    with pytest.raises(ValueError, match="inputs"):
        fleet_cem.FleetCEM(weights=np.zeros((3, 5))).bind(tune)
