"""Life of the pinion with and without the ΔK threshold, and why the environment's loads are what they are.

    python experiments/degradation_life.py [--pinions 400] [--hours 2000] [--out docs/policies/life.md]

Writes a markdown file (included in the README) with

1. the arrest depth (where ΔK_eff = ΔK_th) and the hours from the median flaw (50 µm, median C) to breakage at
   each load torque of the environment — nominal loads and their peaks — with and without the threshold;
2. a Monte Carlo of pinions run to failure in the environment itself (``gearbench/GearInspection-v0``,
   run-to-failure, operating point changes as in an episode) for four models: constant loads or the default
   load spectrum (peaks), each with and without the threshold.  Per model: the share of pinions broken within
   ``--hours`` operating hours, the propagation time (initiation → breakage), the warning time left once the
   crack is 1.5 mm deep (where the crack features are clear of their healthy spread at 10 dB), and,
   for the models without threshold, the share of the propagation hours spent at a depth and stress where the
   threshold model would not grow the crack at all (the life that comes from extrapolating Paris' law below
   threshold);
3. the cost per operating hour of run-to-failure and of a *depth oracle* that sees the true crack depth and
   replaces at 0.6 mm (not a policy anyone can run: the bound that perfect information would allow), on the
   default environment, over the evaluation seeds.

Every number is computed here; nothing is typed.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

import gearbench.envs  # noqa: F401  (registers the environment)
from gearbench._io import write_text
from gearbench.envs.degradation import EpisodeMaterial
from gearbench.envs.evaluation import EVALUATION_BANK_SEED, evaluation_seeds, run_episodes, summarize
from gearbench.envs.gear_inspection import GearInspectionEnv
from gearbench.envs.policies import Policy

DETECT_DEPTH = 1.5e-3
THRESHOLD = 6.0  # ΔK_th of the default model (MPa √m), to tell the sub-threshold hours of the plain-Paris runs
ORACLE_DEPTH = 0.6e-3


def _q(x, qs=(10, 50, 90)):
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return "—"
    return " / ".join(f"{v:.3g}" for v in np.percentile(x, qs))


def deterministic_table(env) -> list[str]:
    g = env.growth
    no_t = replace(g, threshold_sif_range=0.0)
    mat = EpisodeMaterial(g.paris_c_median, g.initial_depth_median, 0.0)
    cph = 60.0 * 2400.0
    lines = [f"Median flaw a_i = {1e6 * g.initial_depth_median:.0f} µm, median C, 2400 rpm ({cph:.0f} cycles per "
             f"hour); ΔK_th = {g.threshold_sif_range:g} MPa√m, Δσ_e = {g.fatigue_limit_range:g} MPa, El Haddad's "
             f"a_EH = {1e6 * g.intrinsic_crack_length:.1f} µm:", "",
             "| load torque (N m) | root stress (MPa) | arrest depth (mm) | hours to breakage, threshold | "
             "hours to breakage, plain Paris |", "|---|---|---|---|---|"]
    torques = sorted({*env.loads, *(t * env.peak_factor for t in env.loads)})
    from gearbench.envs.degradation import root_stress

    for t in torques:
        s = root_stress(env.system, t)
        a_th = g.arrest_depth(s)
        h_t = g.cycles_to_failure(mat, s) / cph
        h_p = no_t.cycles_to_failure(mat, s) / cph
        kind = "peak" if t not in env.loads else "nominal"
        lines.append(f"| {t:g} ({kind}) | {s:.0f} | {'∞' if math.isinf(a_th) else f'{1e3 * a_th:.3f}'} | "
                     f"{'∞ (arrested)' if math.isinf(h_t) else f'{h_t:.3g}'} | {h_p:.3g} |")
    return lines


def monte_carlo(env, n_pinions: int, hours: float, seed0: int = 500_000) -> dict:
    """Run pinions to failure (one per episode, ``hours`` operating hours at most) and collect their lives."""
    g_thr = replace(env.growth, threshold_sif_range=THRESHOLD) if env.growth.threshold_sif_range == 0 else env.growth
    broke, prop, warn, below_share = 0, [], [], []
    for i in range(n_pinions):
        env.reset(seed=seed0 + i)
        crack = env._crack
        t, t_detect, below, grown = 0.0, None, 0.0, 0.0
        while t < hours:
            depth0, op = crack.depth, env._op
            _, _, _, _, info = env.step(0)
            t += info["operating_hours"]
            if depth0 > 0.0:
                grown += info["operating_hours"]
                if g_thr.rate_per_c(depth0, env._stress[op]) == 0.0:
                    below += info["operating_hours"]
            d = info["depth_at_failure"] if info["failed"] else crack.depth
            if t_detect is None and d >= DETECT_DEPTH:
                t_detect = t
            if info["failed"]:
                broke += 1
                prop.append(t - crack.material.initiation_hours)
                warn.append(t - t_detect if t_detect is not None else 0.0)
                below_share.append(below / grown if grown > 0 else 0.0)
                break
    return {"broke": broke / n_pinions, "prop": prop, "warn": warn, "below": below_share}


class DepthOracle(Policy):
    """Replaces when the true depth (read from the environment: cheating) reaches ``depth`` (m)."""

    name = "depth_oracle"

    def __init__(self, depth: float):
        self.depth = depth

    def act(self, obs, info) -> int:
        return 2 if self.env._crack.depth >= self.depth else 0


class Never(Policy):
    name = "run_to_failure"

    def act(self, obs, info) -> int:
        return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--pinions", type=int, default=400, help="pinions per model in the Monte Carlo")
    ap.add_argument("--hours", type=float, default=2000.0, help="operating hours each pinion may run")
    ap.add_argument("--episodes", type=int, default=1000, help="evaluation episodes of the oracle bound")
    ap.add_argument("--out", default="docs/policies/life.md", help="markdown output")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    base = GearInspectionEnv(fidelity="bank", bank_seed=EVALUATION_BANK_SEED, progress=False)
    horizon = math.ceil(args.hours / base.step_hours) + 1
    lines = ["<!-- generated by experiments/degradation_life.py; do not edit -->", ""]
    lines += deterministic_table(base)
    lines += ["", f"Monte Carlo: {args.pinions} pinions per model run to failure in the environment (at most "
              f"{args.hours:g} operating hours each; speeds {', '.join(f'{s:g}' for s in base.speeds_rpm)} rpm, "
              f"loads {', '.join(f'{t:g}' for t in base.loads)} N m, operating point changed with probability "
              f"{base.op_change_prob:g} per step; peaks: {100 * base.peak_fraction:g} % of the cycles at "
              f"{base.peak_factor:g} × the torque).  Quantiles 10 / 50 / 90 %:", "",
              f"| model | broken within {args.hours:g} h | propagation (h) | warning from "
              f"{1e3 * DETECT_DEPTH:g} mm (h) | share of propagation below threshold |", "|---|---|---|---|---|"]
    models = [("constant loads, plain Paris (earlier versions)", {"peak_fraction": 0.0},
               {"threshold_sif_range": 0.0}),
              ("constant loads, threshold", {"peak_fraction": 0.0}, {}),
              ("load peaks, plain Paris", {}, {"threshold_sif_range": 0.0}),
              ("load peaks, threshold (the environment)", {}, {})]
    results = {}
    for label, env_kw, growth in models:
        env = GearInspectionEnv(fidelity="bank", bank_seed=EVALUATION_BANK_SEED, progress=False, horizon=horizon,
                                growth=growth, **env_kw)
        r = monte_carlo(env, args.pinions, args.hours)
        results[label] = r
        below = _q(100 * np.array(r["below"]), (50,)) + " % (median)" if growth else "— (the model itself)"
        lines.append(f"| {label} | {100 * r['broke']:.0f} % | {_q(r['prop'])} | {_q(r['warn'])} | {below} |")
    seeds = evaluation_seeds(args.episodes)
    rtf = summarize(run_episodes(Never(), base, seeds))
    orc = summarize(run_episodes(DepthOracle(ORACLE_DEPTH), base, seeds))
    lines += ["", f"Default environment, {args.episodes} evaluation episodes (evaluation bank): run-to-failure costs "
              f"{rtf['cost_per_hour']:.5f} ± {rtf['cost_per_hour_se']:.5f} cost units per operating hour "
              f"({rtf['mean_failures']:.2f} breakages per episode); a depth oracle replacing at "
              f"{1e3 * ORACLE_DEPTH:g} mm costs {orc['cost_per_hour']:.5f} ± {orc['cost_per_hour_se']:.5f} "
              f"({orc['mean_failures']:.2f} breakages): the room between doing nothing and perfect information.",
              ""]
    write_text(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
