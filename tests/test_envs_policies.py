"""Maintenance policies, the evaluation harness, the policy registry and the `gearbench policy` command
(tiny bank, short episodes)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from baselines import belief as B
from baselines import policies as P
from gearbench.cli import build_parser, main
from gearbench.envs import cli as envcli
from gearbench.envs import evaluation as E
from gearbench.envs import policies as R
from gearbench.envs import policy_report
from gearbench.envs.gear_inspection import INSPECT, KEEP, REPLACE, GearInspectionEnv
from tests._tiny_env import MEAS, env_fixtures, tiny_config

#: one operating point at 40 N m; flaws of 150 µm are arrested at 40 N m and grow under the 120 N m peaks
TINY = tiny_config(speeds_rpm=(2400.0,), loads=(40.0,), horizon=200)
cache, env, env_other_bank = env_fixtures(TINY)


def test_run_to_failure_fails_and_replacement_prevents(env):
    seeds = range(5)
    rtf = E.summarize(E.run_episodes(P.RunToFailure(), env, seeds))
    assert rtf["mean_failures"] >= 1
    assert rtf["mean_replacements"] == 0
    often = E.summarize(E.run_episodes(P.PeriodicReplacement(5.0), env, seeds))
    assert often["mean_failures"] == 0  # every 5 h: initiation (scale 20 h) + growth outlast it
    assert often["mean_replacements"] >= 200 / 6 - 1


def test_feature_threshold_beats_run_to_failure(env):
    """A residual-RMS alarm at 1.04 × its healthy mean (1.7 noise σ of this tiny bank) replaces before most
    breakages (fails if the feature carried no information about the crack: at the 2.6 mm critical depth
    the residual RMS is up by 22 %, at 1.95 mm by 5 %, with SIMULATOR_VERSION 3)."""
    seeds = range(10)
    rtf = E.summarize(E.run_episodes(P.RunToFailure(), env, seeds))
    ft = E.summarize(E.run_episodes(P.FeatureThreshold("residual_rms", 1.04, 1.0), env, seeds))
    assert ft["mean_failures"] < 0.5 * rtf["mean_failures"]
    assert ft["cost_per_hour"] < rtf["cost_per_hour"]


def test_periodic_inspection_replaces_after_a_find(env):
    res = E.summarize(E.run_episodes(P.PeriodicInspection(2.0, 0.0), env, range(5)))
    assert res["mean_inspections"] > 50
    assert res["mean_replacements"] >= 1


def test_feature_inspection_confirms_before_replacing(env):
    pol = P.FeatureInspection("residual_rms", 1.1, 1.0).bind(env)
    names = env.observation_names

    def obs(rms, insp=-1.0, depth=0.0):
        o = np.ones(len(names), dtype=np.float32)
        o[names.index("residual_rms")] = rms
        o[names.index("inspection")] = insp
        o[names.index("inspected_depth")] = depth
        return o

    pol.reset(obs(1.0), {})
    assert pol.act(obs(1.0), {}) == KEEP
    assert pol.act(obs(1.3), {}) == INSPECT
    assert pol.act(obs(1.3, insp=0.0), {}) == INSPECT   # nothing found, alarm again
    assert pol.act(obs(1.3, insp=1.0, depth=1e-3), {}) == REPLACE
    assert pol.act(obs(1.0), {}) == KEEP


def test_summary_and_paired_difference_against_numpy():
    rs = [E.EpisodeResult(i, cost=float(i), operating_hours=10.0, downtime_hours=0.0, failures=0,
                          replacements=0, inspections=0) for i in range(5)]
    s = E.summarize(rs)
    x = np.arange(5) / 10.0
    assert s["cost_per_hour"] == pytest.approx(x.mean())
    assert s["cost_per_hour_se"] == pytest.approx(x.std(ddof=1) / math.sqrt(5))
    assert s["availability"] == 1.0
    other = [E.EpisodeResult(i, cost=float(i) ** 1.5, operating_hours=10.0, downtime_hours=0.0, failures=0,
                             replacements=0, inspections=0) for i in range(5)]
    d = E.paired_difference(rs, other)
    diff = x - np.arange(5) ** 1.5 / 10.0
    assert d["mean"] == pytest.approx(diff.mean())
    assert d["se"] == pytest.approx(diff.std(ddof=1) / math.sqrt(5))
    assert d["z"] == pytest.approx(diff.mean() / (diff.std(ddof=1) / math.sqrt(5)))
    shifted = [E.EpisodeResult(i + 1, 1.0, 10.0, 0.0, 0, 0, 0) for i in range(5)]
    with pytest.raises(ValueError, match="same episode seeds"):
        E.paired_difference(rs, shifted)


def test_tune_picks_the_cheapest(env):
    R.register("test_periodic", P.PeriodicReplacement,
               param_grid=[{"interval_hours": 2.0}, {"interval_hours": 1e6}])
    best, table, _ = E.tune(R.get("test_periodic"), env, range(3))
    costs = [row["cost_per_hour"] for row in table]
    assert best == table[int(np.argmin(costs))]["params"]
    assert costs[0] != costs[1]


def test_seed_ranges_are_declared_disjoint():
    assert E.TUNE_SEED0 + E.MAX_TUNE_EPISODES <= E.TRAIN_SEED0
    assert E.TRAIN_SEED0 + E.MAX_TRAIN_ENVS <= E.EVAL_SEED0
    banks = [E.TUNING_BANK_SEED, E.EVALUATION_BANK_SEED, *E.TRAINING_BANK_SEEDS]
    assert len(set(banks)) == len(banks)
    assert set(E.tuning_seeds(100)).isdisjoint(E.evaluation_seeds(1000))
    with pytest.raises(ValueError, match="n_tune"):
        E.tuning_seeds(E.MAX_TUNE_EPISODES + 1)


def test_registry_discovers_the_plugin_policies_and_refuses_bad_entries():
    names = R.names()
    for n in ("run_to_failure", "feature_threshold", "belief_state", "learned"):
        assert n in names
    assert R.get("belief_state").kind == "reference"
    assert R.get("learned").kind == "learned"
    assert R.get("feature_threshold").kind == "heuristic"
    with pytest.raises(ValueError, match="not one of"):
        R.get("no_such_policy")
    with pytest.raises(ValueError, match="plain policy name"):
        R.register("../evil", P.RunToFailure)
    with pytest.raises(TypeError, match="callable"):
        R.register("not_callable", 5)
    with pytest.raises(ValueError, match="model file"):
        R.build("learned")
    R.register("returns_int", lambda: 3)
    with pytest.raises(TypeError, match="not a Policy"):
        R.build("returns_int")


def test_cli_does_not_import_baselines():
    """gearbench.envs.cli finds policies through the registry only (the layering rule)."""
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(envcli))
    mods = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    mods |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not any(m.startswith("baselines") for m in mods)


def test_cli_parses_eval_and_train_with_defaults():
    args = build_parser().parse_args(["policy", "eval", "--episodes", "7"])
    assert args.func is envcli._eval
    assert args.episodes == 7
    assert args.out == "results/policies"
    args = build_parser().parse_args(["policy", "train", "--timesteps", "10"])
    assert args.func is envcli._train
    assert args.algo == "PPO"


def test_cli_rejects_bad_counts_and_unknown_policies(capsys):
    assert main(["policy", "eval", "--episodes", "1"]) == 2
    assert "episodes = 1" in capsys.readouterr().err
    assert main(["policy", "eval", "--policies", "run_to_failure,nope"]) == 2
    assert "'nope' is not one of" in capsys.readouterr().err


def test_cli_eval_end_to_end_resumes_and_writes_the_table(tmp_path, cache):
    """`policy eval` on a tiny environment: records, tuning, paired comparison and bank bias; a second run
    reuses every record (same `created` stamps)."""
    cfg = tmp_path / "env.json"
    cfg.write_text(json.dumps({**TINY, "cache_dir": cache, "horizon": 60, "progress": True}))
    out = tmp_path / "out"
    argv = ["policy", "eval", "--env-config", str(cfg), "--episodes", "6", "--tune-episodes", "3", "--out", str(out),
            "--policies", "run_to_failure,periodic_replacement,belief_state", "--no-progress",
            "--docs", str(tmp_path / "docs")]
    assert main(argv) == 0
    table = (out / "table.md").read_text()
    assert "| belief_state | reference |" in table
    assert "belief_state | periodic_replacement (heuristic)" in table or "belief_state | run_to_failure" in table
    assert "Bank bias" in table
    assert (tmp_path / "docs" / "table.md").read_text() == table
    assert (out / "policies.png").stat().st_size > 1000
    rec = json.loads((out / "belief_state.json").read_text())
    assert rec["seeds"] == [E.EVAL_SEED0, E.EVAL_SEED0 + 5]
    assert [len(x) for x in rec["cost_per_hour_episodes"]] == [6, 6, 6]  # the same episodes on 3 banks
    assert [env["bank_seed"] for env in rec["envs"]] == E.evaluation_banks(3) == rec["banks"]
    own = json.loads((out / f"belief_state@bank{E.TUNING_BANK_SEED}.json").read_text())
    assert own["envs"][0]["bank_seed"] == E.TUNING_BANK_SEED
    tuning = json.loads((out / "tuning.json").read_text())
    best = min(("run_to_failure", "periodic_replacement"), key=lambda n: tuning["policies"][n]["cost_per_hour"])
    assert f"Best heuristic, chosen on the tuning episodes (tuning bank) before any evaluation: {best}." in table
    stamps = {p.name: json.loads(p.read_text())["created"] for p in out.glob("*_*.json") if "@" not in p.name}
    assert main(argv) == 2  # --docs holds the table now: refused unless --overwrite-docs
    assert main([*argv, "--overwrite-docs"]) == 0
    assert stamps == {p.name: json.loads(p.read_text())["created"] for p in out.glob("*_*.json")
                      if "@" not in p.name}


def test_cli_table_and_plot(tmp_path):
    """The table's paired row is the crossed banks × episodes estimate of the differences (checked by hand for
    one bank: the plain paired SE), the best heuristic is the one given (chosen on tuning), never re-chosen."""
    def rec(kind, costs):
        return {"kind": kind, "metrics": {"cost_per_hour": float(np.mean(costs)), "cost_per_hour_se": 0.001,
                                          "failures_per_1000h": 1.0, "failures_per_1000h_se": 0.1,
                                          "availability": 0.99, "availability_se": 0.001, "episodes": 3, "banks": 1},
                "policy_params": {"interval_hours": 100.0}, "cost_per_hour_episodes": [costs]}

    records = {"periodic_replacement": rec("heuristic", [0.01, 0.011, 0.009]),
               "run_to_failure": rec("heuristic", [0.001, 0.002, 0.003]),
               "belief_state": rec("reference", [0.008, 0.0085, 0.0081]),
               "learned": rec("learned", [0.009, 0.0095, 0.0084])}
    table = policy_report.policy_table(records, best="periodic_replacement")
    assert "0.01000 ± 0.00100" in table
    d = np.subtract(records["learned"]["cost_per_hour_episodes"][0],
                    records["periodic_replacement"]["cost_per_hour_episodes"][0])
    se = d.std(ddof=1) / math.sqrt(3)
    row = f"| learned | periodic_replacement (heuristic) | {d.mean():+.5f} ± {se:.5f} | {d.mean() / se:+.1f} |"
    assert row in table
    assert "| learned | belief_state (reference) |" in table
    assert "run_to_failure (heuristic)" not in table  # cheaper on these episodes, but not the tuned choice
    policy_report.plot_policies(records, tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 1000


# ------------------------------------------------------------------------------------ belief-state reference
def test_belief_state_needs_likelihoods_and_tracks_the_crack(cache):
    """Likelihoods fitted on one bank, run on another: once the crack is deeper than 0.6 mm (where the
    features respond at 20 dB), the posterior mean depth is within 15 % of the true depth (median over the
    steps of 8 run-to-failure episodes; 13-depth bank, 16 draws)."""
    kw = {**TINY, "n_depths": 13, "measurement": {**MEAS, "snr_db": 20.0}}
    env = GearInspectionEnv(cache_dir=cache, **kw)
    with pytest.raises(ValueError, match="fit"):
        B.BeliefState().bind(env)
    pol = B.BeliefState(replace_threshold=1.0).fit(GearInspectionEnv(cache_dir=cache, bank_seed=1, **kw)).bind(env)
    errors = []
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        pol.reset(obs, info)
        info, done = {}, False
        while not done:
            pol.act(obs, info)
            m = pol._P.sum(axis=0)
            if env._crack.depth > 1.4e-3 and m.sum() > 0:
                errors.append(abs((m * pol._a).sum() / m.sum() - env._crack.depth) / env._crack.depth)
            obs, _, _, done, info = env.step(KEEP)
    assert len(errors) > 10
    assert np.median(errors) < 0.15


def test_belief_state_beats_run_to_failure(env, env_other_bank):
    seeds = range(10)
    rtf = E.run_episodes(P.RunToFailure(), env, seeds)
    bs = E.run_episodes(B.BeliefState(0.3, lookahead=10).fit(env_other_bank), env, seeds)
    d = E.paired_difference(bs, rtf)
    assert d["mean"] < 0
    assert d["z"] < -2


# ------------------------------------------------------------------------------------ learned policy (CI)
#: A setting where acting blindly loses and only a learned schedule wins: every pinion carries a 0.2 mm
#: flaw from the start that breaks the tooth after about 33 h (little scatter), a breakage costs 20 + 24 h
#: of downtime, an inspection 1.0; 100 steps per episode.  Run-to-failure pays about three breakages per
#: episode, a uniformly random policy pays more than that in replacements and inspections, a policy that
#: replaces every ~30 h pays a tenth of it.
CI_ENV = {"speeds_rpm": (2400.0,), "loads": (40.0,), "n_depths": 5, "n_draws": 16, "progress": False, "horizon": 100,
          "peak_fraction": 0.005, "measurement": MEAS, "cost_failure": 20.0, "cost_inspection": 1.0,
          "growth": {"initiation_scale_hours": 0.0, "initial_depth_median": 0.2e-3, "initial_depth_log_std": 0.05,
                     "paris_c_log_std": 0.05}}


class _Uniform(R.Policy):
    def reset(self, obs, info):
        self.rng = np.random.default_rng(0)

    def act(self, obs, info):
        return int(self.rng.integers(3))


def test_tiny_ppo_learns_to_beat_run_to_failure(tmp_path, cache):
    """stable-baselines3 PPO, 16384 steps (fixed seeds, CPU, a few seconds): on 20 fixed evaluation seeds the
    learned policy costs less than run-to-failure by more than 3 paired standard errors and less than half of
    it, while a uniformly random policy costs more than run-to-failure (acting is not enough: it must learn
    when).  Fails if PPO, the observation transform, the model file or the learned policy's loading break."""
    pytest.importorskip("stable_baselines3")
    from baselines import rl

    env = GearInspectionEnv(cache_dir=cache, **CI_ENV)
    seeds = range(100, 120)
    rtf = E.run_episodes(P.RunToFailure(), env, seeds)
    assert E.paired_difference(E.run_episodes(_Uniform(), env, seeds), rtf)["mean"] > 0
    rl.train(tmp_path / "ci", env_kwargs={**CI_ENV, "cache_dir": cache}, total_timesteps=16384, n_envs=8,
             n_steps=128, batch_size=256, n_epochs=10, learning_rate=3e-3, gamma=0.99, ent_coef=0.0, progress=False)
    learned = E.run_episodes(R.build("learned", model=tmp_path / "ci.npz"), env, seeds)
    d = E.paired_difference(learned, rtf)
    assert d["z"] < -3
    assert E.summarize(learned)["cost_per_hour"] < 0.5 * E.summarize(rtf)["cost_per_hour"]
