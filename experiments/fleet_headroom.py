"""Headroom of ``gearbench/GearFleet-v0``: references, tuned heuristics, learned policies -> docs/policies/fleet.md.

    nice -n 10 python experiments/fleet_headroom.py [--tune 100] [--eval 200] [--train fleet_cem]
                                                    [--train-s 180] [--models gearbench/data/models]

Protocol (:mod:`gearbench.envs.fleet_evaluation`): every policy's parameters by grid search on ``--tune``
tuning episodes (tuning bank; the belief-state reference also learns its feature likelihoods there); the
learned policies named by ``--train`` are trained for ``--train-s`` CPU-seconds each on the tuning bank, the
checkpoint chosen on the tuning episodes and saved to ``<--models>/<name>`` (the others are evaluated from
their saved model files; ``--train`` with no name trains none); the best heuristic is the one with the
lowest *tuning* cost; evaluation on the three evaluation banks with ``--eval`` episodes each (their own
seeds), common random numbers across policies; SEs include the between-bank variance.  numba and torch run
on one thread each.  Two references: ``fleet_belief`` sees what every policy sees (the near-optimal
reference of the targets), ``fleet_true_state`` sees the true crack depths (a clairvoyant bound).
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import baselines.policies  # noqa: E402,F401  (registers the fleet policies)
from gearbench.envs import FLEET_ENV_ID  # noqa: E402
from gearbench.envs import fleet_evaluation as fe  # noqa: E402
from gearbench.envs import policies as registry  # noqa: E402

log = logging.getLogger("fleet_headroom")
OUT = Path("docs/policies/fleet.md")


def _fmt(p: dict) -> str:
    def f(x):
        if isinstance(x, float):
            return "∞" if x == float("inf") else f"{x:g}"
        return str(x)
    return ", ".join(f"{k}={f(v)}" for k, v in p.items() if k != "model") or "—"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tune", type=int, default=100)
    ap.add_argument("--eval", type=int, default=200)
    ap.add_argument("--train", nargs="*", default=["fleet_cem"], help="learned policies to train")
    ap.add_argument("--train-s", type=float, default=180.0, help="CPU-seconds of training per policy")
    ap.add_argument("--models", default="gearbench/data/models")
    ap.add_argument("--env", nargs="*", default=[], metavar="NAME=JSON",
                    help="environment parameters other than the defaults, e.g. pod_a50=1e-4")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    env = {}
    for item in args.env:
        name, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--env {item!r}: expected NAME=JSON")
        env[name] = json.loads(value)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    t_start = time.process_time()
    tune_seeds = fe.tuning_seeds(args.tune)
    tune_vec = fe.make_vector(args.tune, fe.TUNING_BANK, **env)
    tuned, tuning_cost = {}, {}
    names = registry.names(FLEET_ENV_ID)

    def build(name, params):  # a policy that learns from the tuning environment does so here
        return registry.build(name, params).fit(tune_vec)

    for name in names:
        entry = registry.get(name)
        if entry.model:
            continue
        best, scores = fe.tune(entry, tune_vec, tune_seeds, build)
        tuned[name] = best
        tuning_cost[name] = min(s["mean_cost"] for s in scores)
        log.info("tuned %s: %s (%.3f, %d settings)", name, best, tuning_cost[name], len(scores))

    def score(policy) -> float:
        return float(fe.rollout(policy, tune_vec, tune_seeds)["cost"].mean())

    learned = [n for n in names if registry.get(n).model]
    train_records = {}
    for name in learned:
        path = str(Path(args.models) / name)
        if name in args.train:
            rec = registry.get(name).trainer(path, env_kwargs=env, time_limit_s=args.train_s, select=score,
                                             total_timesteps=50_000_000)
            log.info("trained %s in %s CPU-s", name, rec["train_cpu_s"])
        if name not in args.train and not Path(path + ".npz").is_file():
            log.warning("%s: no model file %s.npz, not evaluated (train it with --train %s)", name, path, name)
            continue
        pol = registry.build(name, model=path)
        tuned[name] = pol.params()
        tuning_cost[name] = score(pol)
        train_records[name] = pol.meta

    results = {name: [] for name in tuned}
    for bank in fe.EVALUATION_BANKS:
        seeds = fe.evaluation_seeds(bank, args.eval)
        vec = fe.make_vector(args.eval, bank, **env)
        for name, params in tuned.items():
            entry = registry.get(name)
            pol = (registry.build(name, model=str(Path(args.models) / name)) if entry.model
                   else build(name, params))
            results[name].append(fe.rollout(pol, vec, seeds))
        log.info("evaluated bank %d", bank)

    kinds = {n: registry.get(n).kind for n in tuned}
    for n in tuned:
        if getattr(registry.get(n).factory, "uses_state", False):
            kinds[n] = "bound (sees the true depth)"
    heur = [n for n in tuned if kinds[n] == "heuristic"]
    best_h = min(heur, key=lambda n: tuning_cost[n])
    cost = {n: [r["cost"] for r in results[n]] for n in tuned}
    hours = tune_vec.model
    fleet_hours = hours.horizon * hours.step_hours
    from gearbench.dynamics.settings import SIMULATOR_VERSION

    given = list(sys.argv[1:] if argv is None else argv)
    if "--out" in given:  # where it was written is not how it was made
        i = given.index("--out")
        del given[i:i + 2]
    cmd = " ".join(["python experiments/fleet_headroom.py", *given])
    lines = [f"<!-- generated by `{cmd}`; simulator_version={SIMULATOR_VERSION} -->",
             "",
             f"`{FLEET_ENV_ID}` with {'its defaults' if not env else 'the defaults but ' + json.dumps(env)} "
             f"({hours.n_units} gearboxes, crew {hours.crew_size}, "
             f"{hours.spares} spare, lead time {hours.lead_time} steps of {hours.step_hours:g} h, horizon "
             f"{fleet_hours:g} h).  Parameters tuned on {args.tune} tuning episodes (bank "
             f"{fe.TUNING_BANK}); evaluation on banks {', '.join(map(str, fe.EVALUATION_BANKS))}, {args.eval} "
             "episodes each (own seeds, common random numbers across policies); ± is one standard error "
             "including the between-bank variance.  Cost per episode in cost units.", "",
             "| policy | kind | tuned parameters | tuning cost | cost per episode | failures | replacements | "
             "inspections |", "|---|---|---|---|---|---|---|---|"]
    for n in sorted(tuned, key=lambda n: fe.banked_mean_se(cost[n])[0]):
        m, se = fe.banked_mean_se(cost[n])
        fail = np.mean([r["failures"].mean() for r in results[n]])
        repl = np.mean([r["replacements"].mean() for r in results[n]])
        insp = np.mean([r["inspections"].mean() for r in results[n]])
        lines.append(f"| {n} | {kinds[n]} | {_fmt(tuned[n])} | {tuning_cost[n]:.2f} | {m:.2f} ± {se:.2f} | "
                     f"{fail:.2f} | {repl:.2f} | {insp:.2f} |")
    lines += ["", f"Best heuristic (lowest tuning cost): `{best_h}`.", "",
              "| comparison | paired difference (cost) | relative | difference / SE |", "|---|---|---|---|"]
    verdicts = []
    for n in tuned:
        if n == best_h or kinds[n] == "heuristic":
            continue
        d = fe.paired(cost[n], cost[best_h])
        lines.append(f"| {n} − {best_h} | {d['mean']:+.2f} ± {d['se']:.2f} | {100 * d['relative']:+.1f} % | "
                     f"{d['z']:+.1f} |")
        if kinds[n] == "reference":
            ok = d["relative"] <= -0.15 and d["z"] <= -5
            verdicts.append(f"Reference `{n}` ≥ 15 % cheaper than `{best_h}` and ≥ 5 paired SE: "
                            f"{'met' if ok else 'not met'} ({-100 * d['relative']:.1f} % cheaper, {-d['z']:.1f} SE).")
        elif kinds[n] == "learned":
            ok = d["z"] <= -3
            verdicts.append(f"Learned `{n}` better than `{best_h}` by ≥ 3 paired SE: {'met' if ok else 'not met'} "
                            f"({-d['z']:+.1f} SE).")
    lines += [""] + [f"- {v}" for v in verdicts]
    for name, rec in train_records.items():
        if "history" in rec:
            hist = ", ".join(f"{h['tuning_cost']:.1f}" for h in rec["history"])
            lines += ["", f"`{name}`: cross-entropy method, {rec['iterations']} iterations ({rec['total_timesteps']} "
                      f"environment steps) in {rec['train_cpu_s']} CPU-s ({rec['train_wall_s']} s wall); tuning cost "
                      f"of the iteration means: {hist}; selected: "
                      f"iteration {rec['selected']}."]
        elif "checkpoints" in rec:
            cps = "; ".join(f"{c['timesteps']} steps: {c['tuning_cost']:.2f}" for c in rec["checkpoints"])
            took = (f"{rec['train_cpu_s']} CPU-s ({rec.get('train_wall_s')} s wall)" if "train_cpu_s" in rec
                    else f"{rec.get('train_s')} s wall")
            lines += ["", f"`{name}`: PPO, {rec.get('total_timesteps')} environment steps in {took}; tuning cost of "
                      f"its checkpoints ({cps}); selected: {rec.get('selected')} steps."]
    lines += ["", f"Script CPU time: {time.process_time() - t_start:.0f} s.", ""]
    Path(args.out).write_text("\n".join(lines))
    log.info("wrote %s", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
