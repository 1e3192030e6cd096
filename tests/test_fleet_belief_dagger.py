"""The learned policy ``fleet_belief_dagger`` (DAgger from the belief reference on belief features).

Small configuration of ``test_envs_fleet_v1`` (tiny feature bank, fast growth, short episodes), GearFleet-v1
physics (its inspection hours and probability of detection).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import baselines.policies  # noqa: F401  (registers the fleet policies)
from baselines import fleet_belief_dagger as dg
from baselines.fleet_belief import FleetBelief
from baselines.fleet_policies import INSPECT, REPLACE
from gearbench.envs import fleet_evaluation as fe
from gearbench.envs import model_files
from gearbench.envs import policies as registry
from gearbench.envs.fleet import V1_DEFAULTS

from .test_envs_fleet import TINY_MEAS

#: Faster initiation and growth than the defaults, slower than ``FAST``: the teacher inspects and replaces.
GROWTH = {"initiation_scale_hours": 20.0, "paris_c_median": 1e-11}


@pytest.fixture(scope="module")
def kw(tmp_path_factory):
    return {**V1_DEFAULTS, "speeds_rpm": (2400.0, 3000.0), "measurement": TINY_MEAS, "n_depths": 5,
            "n_draws": 16, "cache_dir": str(tmp_path_factory.mktemp("fleetcache")), "horizon": 40, "n_units": 3,
            "lead_time": 3, "growth": GROWTH}


@pytest.fixture(scope="module")
def trained(kw, tmp_path_factory):
    seeds = list(range(700, 712))
    tune = fe.make_vector(len(seeds), fe.TUNING_BANK, **kw)

    def score(policy):
        return float(fe.rollout(policy, tune, seeds)["cost"].mean())

    out = tmp_path_factory.mktemp("dagger")
    recs = [dg.train(out / name, env_kwargs=kw, select=score, iterations=3, episodes=6, seed=3, time_limit_s=600)
            for name in ("a", "b")]
    return out, recs, tune, score


def test_dagger_trains_deterministically_and_reloads_byte_identically(trained, tmp_path):
    out, (rec, rec2), tune, score = trained
    costs = [h["tuning_cost"] for h in rec["history"]]
    assert len(costs) == 3
    assert rec["selected"] == int(np.argmin(costs))
    assert [h["samples"] for h in rec["history"]] == [6 * 40 * 3 * (i + 1) for i in range(3)]  # aggregated
    # the same seed: the same weights, byte for byte, and the same training history (CPU times aside)
    assert (out / "a.npz").read_bytes() == (out / "b.npz").read_bytes()
    strip = [{k: v for k, v in h.items() if k != "cpu_s"} for h in rec["history"]]
    assert strip == [{k: v for k, v in h.items() if k != "cpu_s"} for h in rec2["history"]]
    # load → save: the same bytes; the reloaded policy scores what training selected
    arrays, meta = model_files.load(out / "a")
    model_files.save(tmp_path / "again", dg.Tree(arrays).arrays, meta)
    assert (tmp_path / "again.npz").read_bytes() == (out / "a.npz").read_bytes()
    pol = registry.build("fleet_belief_dagger", model=out / "a").fit(tune)
    assert math.isclose(score(pol), min(costs), rel_tol=1e-12)
    assert registry.get("fleet_belief_dagger").kind == "learned"


def test_dagger_agrees_with_the_reference_on_the_states_it_visits(trained, kw):
    """Agreement measured afresh: the saved tree acts on new episodes (its own states), the teacher labels them.

    The teacher's rule is a threshold rule on four of the tree's inputs, so a depth-12 tree fitted on ~2,000
    labelled states reproduces it nearly everywhere: measured 0.999 here (the same tree with its inspections
    turned into full load: 0.39).  Bound 0.95: misses only at states near a threshold that the training
    episodes never came close to.
    """
    out, *_ = trained
    tree = dg.FleetBeliefDAgger(model=out / "a").tree
    vec = fe.make_vector(8, fe.TUNING_BANK, **kw)
    lik = FleetBelief(**dg.TEACHER).fit(vec)._lik
    x, y, agree = dg._collect(vec, list(range(5000, 5008)), tree, lik)
    assert np.mean(tree.predict(x) == y) == pytest.approx(agree, abs=1e-12)
    assert agree >= 0.95
    # the teacher does inspect and replace there (agreement is not "always full load")
    assert np.isin(y, [INSPECT, REPLACE]).sum() >= 10


def test_dagger_bad_input_names_the_field(trained, kw):
    out, _, _, score = trained
    with pytest.raises(ValueError, match="max_depth = 0"):
        dg.train(out / "c", env_kwargs=kw, select=score, max_depth=0)
    with pytest.raises(ValueError, match="episodes"):
        dg.train(out / "c", env_kwargs=kw, select=score, episodes=1.5)
    with pytest.raises(ValueError, match="select"):
        dg.train(out / "c", env_kwargs=kw)
    arrays, _ = model_files.load(out / "a")
    bad = {**arrays, "feature": np.where(arrays["left"] >= 0, 99.0, 0.0)}
    with pytest.raises(ValueError, match="feature"):
        dg.Tree(bad)
    with pytest.raises(ValueError, match="action"):
        dg.Tree({**arrays, "action": np.full_like(arrays["action"], 7.0)})
    with pytest.raises(ValueError, match="threshold"):
        dg.Tree({k: v for k, v in arrays.items() if k != "threshold"})
    with pytest.raises(ValueError, match="model"):
        dg.FleetBeliefDAgger()


def test_shipped_v1_tree_encodes_the_teachers_thresholds():
    """The shipped GearFleet-v1 tree on hand-made inputs: the teacher's rule (:data:`TEACHER`: replace at a
    breakage probability ≥ 0.5, inspect at a find probability ≥ 0.05 once 8 h have run since the last
    inspection, else full load), at points well inside each region (a factor ≥ 2 from every threshold)."""
    from pathlib import Path

    import baselines

    path = Path(baselines.__file__).parents[1] / "gearbench" / "data" / "models" / "v1" / "fleet_belief_dagger"
    tree = dg.FleetBeliefDAgger(model=path).tree

    def inputs(p_fail, p_find, since_inspection_h):
        x = np.zeros(dg.N_INPUTS)
        x[[0, 1]] = p_fail, p_find
        x[[2, 3]] = np.log10([p_fail, p_find]) / 6.0
        x[6] = since_inspection_h / 1000.0
        x[[9, 12]] = 1.0
        return x

    cases = [((1e-4, 0.01, 100.0), 0), ((1e-3, 0.1, 100.0), INSPECT), ((1e-3, 0.1, 2.0), 0),
             ((0.9, 0.95, 100.0), REPLACE), ((0.9, 0.95, 2.0), REPLACE), ((0.2, 0.6, 40.0), INSPECT)]
    got = tree.predict(np.array([inputs(*c) for c, _ in cases]))
    assert got.tolist() == [want for _, want in cases]
