"""Headroom of ``gearbench/GearFleet-v0`` / ``-v1``: references, tuned heuristics, learned policies -> docs/policies/.

    nice -n 10 python experiments/fleet_headroom.py [--env-id gearbench/GearFleet-v1] [--tune 100] [--eval 200]
                                                    [--train fleet_cem ...] [--train-s 180] [--models DIR]

``--env-id``: v0 (default; ``docs/policies/fleet.md``, models in ``gearbench/data/models``) or v1 (its defaults,
:data:`gearbench.envs.fleet.V1_DEFAULTS`; ``docs/policies/fleet_v1.md``, models in ``gearbench/data/models/v1``,
the grids of :data:`baselines.fleet_policies.V1_PARAM_GRIDS` and :data:`baselines.fleet_belief.V1_GRID`).
``--env NAME=JSON`` overrides parameters on top.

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
from baselines.fleet_belief import V1_GRID as BELIEF_V1_GRID  # noqa: E402
from baselines.fleet_policies import V1_PARAM_GRIDS  # noqa: E402
from gearbench._io import write_text  # noqa: E402
from gearbench.envs import FLEET_ENV_ID, FLEET_V1_ENV_ID  # noqa: E402
from gearbench.envs import fleet_evaluation as fe  # noqa: E402
from gearbench.envs import policies as registry  # noqa: E402
from gearbench.envs.fleet import V1_DEFAULTS  # noqa: E402

log = logging.getLogger("fleet_headroom")
OUT = {FLEET_ENV_ID: "docs/policies/fleet.md", FLEET_V1_ENV_ID: "docs/policies/fleet_v1.md"}
MODELS = {FLEET_ENV_ID: "gearbench/data/models", FLEET_V1_ENV_ID: "gearbench/data/models/v1"}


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
    ap.add_argument("--env-id", default=FLEET_ENV_ID, choices=sorted(OUT))
    ap.add_argument("--models", default=None, help="model folder (default: by --env-id)")
    ap.add_argument("--env", nargs="*", default=[], metavar="NAME=JSON",
                    help="environment parameters other than the defaults, e.g. pod_a50=1e-4")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    args.models = args.models or MODELS[args.env_id]
    args.out = args.out or OUT[args.env_id]
    Path(args.models).mkdir(parents=True, exist_ok=True)
    env = dict(V1_DEFAULTS) if args.env_id == FLEET_V1_ENV_ID else {}
    overrides = {}
    for item in args.env:
        name, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--env {item!r}: expected NAME=JSON")
        overrides[name] = json.loads(value)
    env.update(overrides)
    grids = {**V1_PARAM_GRIDS, "fleet_belief": BELIEF_V1_GRID} if args.env_id == FLEET_V1_ENV_ID else {}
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
        best, scores = fe.tune(entry, tune_vec, tune_seeds, build, grid=grids.get(name))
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
        pol = registry.build(name, model=path).fit(tune_vec)
        tuned[name] = pol.params()
        tuning_cost[name] = score(pol)
        train_records[name] = pol.meta

    results = {name: [] for name in tuned}
    for bank in fe.EVALUATION_BANKS:
        seeds = fe.evaluation_seeds(bank, args.eval)
        vec = fe.make_vector(args.eval, bank, **env)
        for name, params in tuned.items():
            entry = registry.get(name)
            pol = (registry.build(name, model=str(Path(args.models) / name)).fit(tune_vec) if entry.model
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
             f"`{args.env_id}` with {'its defaults' if not overrides else 'the defaults but ' + json.dumps(overrides)} "
             f"({hours.n_units} gearboxes, crew {hours.crew_size}, "
             f"{hours.spares} spare, lead time {hours.lead_time} steps of {hours.step_hours:g} h, horizon "
             f"{fleet_hours:g} h).  Parameters tuned on {args.tune} tuning episodes (bank "
             f"{fe.TUNING_BANK}); evaluation on banks {', '.join(map(str, fe.EVALUATION_BANKS))}, {args.eval} "
             "episodes each (own seeds, common random numbers across policies); ± is one standard error "
             "including the between-bank variance.  Cost per episode in cost units.", "",
             "Lost production: the cost of the hours not run at full load (stand-stills for inspections and "
             "replacements, down units waiting, derating), i.e. the cost less the event costs; down: unit-steps "
             "broken and waiting for the crew or a spare.", "",
             "| policy | kind | tuned parameters | tuning cost | cost per episode | failures | replacements | "
             "inspections | lost production | down |", "|---|---|---|---|---|---|---|---|---|---|"]
    for n in sorted(tuned, key=lambda n: fe.banked_mean_se(cost[n])[0]):
        m, se = fe.banked_mean_se(cost[n])
        fail = np.mean([r["failures"].mean() for r in results[n]])
        repl = np.mean([r["replacements"].mean() for r in results[n]])
        insp = np.mean([r["inspections"].mean() for r in results[n]])
        mm = tune_vec.model
        lost = m - fail * mm.cost_failure - repl * mm.cost_replacement - insp * mm.cost_inspection
        down = np.mean([r["down_steps"].mean() for r in results[n]])
        lines.append(f"| {n} | {kinds[n]} | {_fmt(tuned[n])} | {tuning_cost[n]:.2f} | {m:.2f} ± {se:.2f} | "
                     f"{fail:.2f} | {repl:.2f} | {insp:.2f} | {lost:.2f} | {down:.1f} |")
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
        if "teacher" in rec:
            hist = "; ".join(f"{h['samples']} states, agreement {h['agreement_on_visited']:.4f}, tuning cost "
                             f"{h['tuning_cost']:.2f}" for h in rec["history"])
            teacher = ", ".join(f"{k}={v:g}" for k, v in rec["teacher"].items())
            lines += ["", f"`{name}`: DAgger from `fleet_belief` ({teacher}) on belief features, a decision tree "
                      f"(depth ≤ {rec['hyper']['max_depth']}) shared by the gearboxes, {rec['iterations']} iterations "
                      f"({rec['total_timesteps']} environment steps) in {rec['train_cpu_s']} CPU-s "
                      f"({rec['train_wall_s']} s wall); per iteration the aggregated labelled gearbox-states, the "
                      f"previous tree's agreement with the teacher on the states it visited (iteration 0: the "
                      f"teacher acts) and the new tree's tuning cost: {hist}; selected: iteration {rec['selected']}."]
        elif "history" in rec:
            hist = ", ".join(f"{h['tuning_cost']:.1f}" for h in rec["history"])
            what = "on belief features, " if "filter" in rec else ""
            lines += ["", f"`{name}`: {what}cross-entropy method, {rec['iterations']} iterations "
                      f"({rec['total_timesteps']} environment steps) in {rec['train_cpu_s']} CPU-s "
                      f"({rec['train_wall_s']} s wall); tuning cost of the iteration means: {hist}; selected: "
                      f"iteration {rec['selected']}."]
        elif "checkpoints" in rec:
            cps = "; ".join(f"{c['timesteps']} steps: {c['tuning_cost']:.2f}" for c in rec["checkpoints"])
            took = (f"{rec['train_cpu_s']} CPU-s ({rec.get('train_wall_s')} s wall)" if "train_cpu_s" in rec
                    else f"{rec.get('train_s')} s wall")
            lines += ["", f"`{name}`: PPO, {rec.get('total_timesteps')} environment steps in {took}; tuning cost of "
                      f"its checkpoints ({cps}); selected: {rec.get('selected')} steps."]
    lines += ["", f"Script CPU time: {time.process_time() - t_start:.0f} s.", ""]
    write_text(args.out, "\n".join(lines))  # atomic
    log.info("wrote %s", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
