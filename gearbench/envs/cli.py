"""``gearbench policy train|eval``: train the learned maintenance policy, evaluate every policy.

``gearbench policy eval`` finds the policies through the registry of :mod:`gearbench.envs.policies`
(plug-ins of the entry-point group ``gearbench.policies``), checks their optional dependencies, tunes
the tunable ones on the tuning seeds and the *tuning* feature bank (cached in ``<out>/tuning.json``),
evaluates every policy on the evaluation seeds on each of ``--banks`` *evaluation* banks (disjoint seeds
and banks; the protocol is :func:`gearbench.envs.evaluation.evaluate_policies`), and writes one JSON record
per policy (``<out>/<policy>.json``, atomically; a record of the same environments, seeds, parameters and
model is reused, so an interrupted run resumes), the bank bias of each tuned or trained policy, a markdown
table (``<out>/table.md``) and a PNG bar chart (``<out>/policies.png``).  ``--docs DIR`` copies the table
and the chart there.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

log = logging.getLogger(__name__)

DEFAULT_OUT = "results/policies"
SHIPPED_MODEL = "data/models/gear_inspection_learned.npz"
TRAINED_MODEL = "models/learned"


def register(subparsers) -> None:
    """Add the ``policy`` command (eval, train, ...) to ``subparsers``."""
    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = subparsers.add_parser("policy", help="maintenance policies on gearbench/GearInspection-v0",
                              description=__doc__.splitlines()[0], formatter_class=fmt)
    sub = p.add_subparsers(dest="policy_action", metavar="ACTION")
    e = sub.add_parser("eval", help="tune the heuristics, evaluate every policy, write JSON records + PNG",
                       description="Tune on the tuning bank, evaluate on the evaluation bank (disjoint seeds "
                                   "and banks), paired comparisons and bank bias.", formatter_class=fmt)
    e.add_argument("--episodes", type=int, default=1000, help="evaluation episodes per policy")
    e.add_argument("--tune-episodes", type=int, default=200, help="tuning episodes per grid point")
    e.add_argument("--banks", type=int, default=3,
                   help="evaluation banks (noise seeds): every policy meets the same episodes on each")
    e.add_argument("--out", default=DEFAULT_OUT, help="output folder (records, tuning.json, table, chart)")
    e.add_argument("--model", default=SHIPPED_MODEL,
                   help="model of the learned policy (<name>.npz + <name>.json, written by `policy train`)")
    e.add_argument("--policies", default=None, help="comma-separated subset of the registered policies "
                                                    "(default: all)")
    e.add_argument("--force", action="store_true", help="recompute tuning and records that exist")
    e.add_argument("--tuning", default=None,
                   help="use the tuned parameters of this tuning.json instead of tuning here")
    e.add_argument("--no-bias", action="store_true", help="skip the bank-bias evaluations")
    e.add_argument("--env-config", default=None,
                   help="JSON file of environment parameters replacing the registered defaults (bank fidelity; "
                        "the bank seeds are set by the harness)")
    e.add_argument("--docs", default=None, help="also copy table.md and policies.png into this folder (refused "
                                                "where they exist, unless --overwrite-docs)")
    e.add_argument("--overwrite-docs", action="store_true",
                   help="let --docs replace an existing table.md / policies.png (e.g. the shipped docs/policies)")
    e.add_argument("--no-progress", action="store_true", help="no progress bars")
    e.set_defaults(func=_eval)
    t = sub.add_parser("train", help="train the learned policy (stable-baselines3 PPO or RecurrentPPO, CPU)",
                       description="Train the learned policy on the training banks (several noise seeds).",
                       formatter_class=fmt)
    t.add_argument("--timesteps", type=int, default=6_000_000, help="environment steps of training")
    t.add_argument("--n-envs", type=int, default=32, help="environments stepped together (bank seeds cycled)")
    t.add_argument("--algo", default="PPO", choices=("PPO", "RecurrentPPO"),
                   help="PPO on the scaled history, or the LSTM policy of sb3-contrib")
    t.add_argument("--out", default=DEFAULT_OUT, help=f"output folder; the model goes to <out>/{TRAINED_MODEL}")
    t.add_argument("--env-config", default=None, help="JSON file of environment parameters (as for `policy eval`)")
    t.add_argument("--no-progress", action="store_true", help="no progress bars while the banks are built")
    t.set_defaults(func=_train)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def read_env_config(path) -> dict:
    """Environment parameters from a JSON object file (``ValueError`` naming the file otherwise)."""
    if path is None:
        return {}
    from .._untrusted import load_json

    cfg = load_json(path, "env_config", max_bytes=1 << 20)  # a regular file, size and depth checked
    if not isinstance(cfg, dict):
        raise ValueError(f"env_config = {str(path)!r} must hold a JSON object of environment parameters")
    for key in ("fidelity", "bank_seed"):
        if key in cfg:
            raise ValueError(f"env_config: {key!r} is set by the harness (bank fidelity, declared bank seeds)")
    return cfg


def _check_count(name: str, value: int, lo: int) -> int:
    if value < lo:
        raise ValueError(f"{name} = {value} is outside the allowed range [{lo}, inf)")
    return value


def _check_out(args, *names) -> None:
    """Output folders given on the command line: non-empty, no NUL, no '..' unless absolute."""
    from ..bench.config import check_folder

    for name in names:
        value = getattr(args, name)
        if value is not None:
            check_folder(f"--{name}", value)


def _train(args) -> int:
    from . import policies as registry
    from .evaluation import TRAINING_BANK_SEEDS

    _check_count("timesteps", args.timesteps, 1)
    _check_count("n_envs", args.n_envs, 1)
    _check_out(args, "out")
    entry = registry.get("learned")
    if not _requirements_met(["learned"], "train"):  # before the banks are built
        return 2
    config = read_env_config(args.env_config)
    out = Path(args.out) / TRAINED_MODEL
    rec = entry.trainer(out=out, env_kwargs={**config, "fidelity": "bank"}, total_timesteps=args.timesteps,
                        n_envs=args.n_envs, bank_seeds=TRAINING_BANK_SEEDS, algo=args.algo,
                        progress=not args.no_progress)
    print(f"trained {args.algo} for {args.timesteps} steps in {rec['wall_time_s']:.0f} s -> {rec['model']}.npz "
          f"(+ .json)")
    return 0


def _requirements_met(names, action: str) -> bool:
    """Check the optional dependencies of ``names``; print the missing ones and the extra to install."""
    from . import policies as registry

    try:
        registry.check_requirements(names)
    except ModuleNotFoundError as exc:
        print(f"gearbench policy {action}: error: {exc}", file=sys.stderr)
        return False
    return True


def _select(spec: str | None) -> list[str]:
    from . import policies as registry

    names = registry.names()
    if spec is None:
        return names
    chosen = [s.strip() for s in spec.split(",") if s.strip()]
    for n in chosen:
        if n not in names:
            raise ValueError(f"policies: {n!r} is not one of {names}")
    return chosen


DOCS_FILES = ("table.md", "policies.png")


def _check_docs(folder, overwrite: bool) -> None:
    """Refuse, before any work, a ``--docs`` folder whose table or chart exists (tracked, generated pages)."""
    if folder is None or overwrite:
        return
    there = [n for n in DOCS_FILES if (Path(folder) / n).exists() or (Path(folder) / n).is_symlink()]
    if there:
        raise ValueError(f"--docs = {str(folder)!r} already holds {', '.join(there)} (pages of the documentation, "
                         "perhaps tracked by git): nothing was run; pass --overwrite-docs to replace them, or "
                         "name another folder")


def _eval(args) -> int:
    from . import policies as registry
    from .evaluation import evaluate_policies

    _check_count("episodes", args.episodes, 2)
    _check_count("tune_episodes", args.tune_episodes, 2)
    _check_out(args, "out", "docs")
    _check_count("banks", args.banks, 1)
    _check_docs(args.docs, getattr(args, "overwrite_docs", False))
    config = read_env_config(args.env_config)
    names = _select(args.policies)
    if not _requirements_met(names, "eval"):  # optional dependencies, before any long work
        return 2
    model = Path(args.model)
    learned = [n for n in names if registry.get(n).model]
    loaded = {}
    for n in learned:  # the model is read (and refused if unsafe or damaged) before anything long
        if not model.with_suffix(".json").exists() and model.suffix != ".zip":
            if args.policies is not None:
                raise ValueError(f"model = {str(model)!r} does not exist (`gearbench policy train` writes one)")
            log.warning("no model at %s: run `gearbench policy train` first (%s skipped)", model, n)
            names.remove(n)
            continue
        loaded[n] = registry.build(n, model=model)

    from .._io import write_text

    t0 = time.perf_counter()
    res = evaluate_policies(names, Path(args.out), episodes=args.episodes, tune_episodes=args.tune_episodes,
                            banks=args.banks, loaded=loaded, config=config, force=args.force,
                            tuning_file=args.tuning, bias=not args.no_bias, progress=not args.no_progress)
    out = Path(args.out)
    records = res["records"]
    table = _table(records, res["bias"], res["banks"], res["best_heuristic"])
    write_text(out / "table.md", table)
    print(table)
    if records:
        _plot(records, out / "policies.png")
    if args.docs:
        import shutil

        docs = Path(args.docs)
        docs.mkdir(parents=True, exist_ok=True)
        write_text(docs / "table.md", table)
        if (out / "policies.png").exists():
            shutil.copyfile(out / "policies.png", docs / "policies.png")
    tm = res["timings"]
    print(f"time: banks {tm['banks_s']:.0f} s, tuning {tm['tuning_s']:.0f} s, evaluation {tm['evaluation_s']:.0f} s, "
          f"bank bias {tm['bias_s']:.0f} s, total {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


def _paired(a: dict, b: dict) -> dict:
    from .evaluation import paired_banks

    return paired_banks(a["cost_per_hour_episodes"], b["cost_per_hour_episodes"])


def _table(records: dict, bias: dict | None = None, banks=None, best: str | None = None) -> str:
    """Markdown: one row per policy, the per-bank means, the paired comparisons, the bank bias.

    ``best``: the best heuristic, chosen on the tuning episodes (never on these evaluation records).
    """
    lines = ["| policy | kind | parameters | cost per operating hour | failures per 1000 h | availability |"
             " episodes × banks |", "|---|---|---|---|---|---|---|"]
    for name, r in records.items():
        m = r["metrics"]
        lines.append(f"| {name} | {r.get('kind', '')} | {_fmt_params(r)} | {m['cost_per_hour']:.5f} ± "
                     f"{m['cost_per_hour_se']:.5f} | {m['failures_per_1000h']:.3f} ± {m['failures_per_1000h_se']:.3f} "
                     f"| {m['availability']:.4f} ± {m['availability_se']:.4f} | "
                     f"{m['episodes']} × {m.get('banks', 1)} |")
    first = next(iter(records.values()))["metrics"] if records else {"episodes": 0, "banks": 1}
    n, nb = first["episodes"], first.get("banks", 1)
    where = f" on each of {nb} evaluation banks (noise seeds {', '.join(map(str, banks))})" if banks else ""
    lines += ["", f"Mean ± standard error over the same {n} evaluation episodes{where}; cost units per operating "
              "hour." + (" The standard errors are those of a crossed random-effects design (episodes × banks) and "
                         "include the bank-to-bank variance.  Every episode seed splits into one random stream per "
                         "process (crack growth, operating schedule, inspection, measurement), so the policies meet "
                         "common random numbers." if nb > 1 else "")]
    if nb > 1:
        lines += ["", "Per evaluation bank (mean cost per operating hour; bank SE = σ_bank/√banks, a part of the SE "
                  "above):", "", "| policy | " + " | ".join(f"bank {b}" for b in banks) + " | bank SE |",
                  "|---|" + "---|" * (len(banks) + 1)]
        for name, r in records.items():
            means = [pb["cost_per_hour"] for pb in r.get("per_bank", [])]
            lines.append(f"| {name} | " + " | ".join(f"{x:.5f}" for x in means)
                         + f" | {r['metrics'].get('cost_per_hour_bank_se', float('nan')):.5f} |")
    heur = {k: r for k, r in records.items() if r.get("kind") == "heuristic"}
    ref = {k: r for k, r in records.items() if r.get("kind") == "reference"}
    lrn = {k: r for k, r in records.items() if r.get("kind") == "learned"}
    best = best if best in heur else None
    if best:
        lines += ["", f"Best heuristic, chosen on the tuning episodes (tuning bank) before any evaluation: {best}."]
    comps = []
    for ln in lrn:
        if best:
            comps.append((ln, best))
        comps += [(ln, rn) for rn in ref]
    if best:
        comps += [(rn, best) for rn in ref]
    if comps:
        lines += ["", "Paired over the same episode seeds and banks (a − b; negative: a is cheaper; the SE includes "
                  "the bank variance):", "",
                  "| a | b | a − b (cost per operating hour) | paired SE units | a / b − 1 |", "|---|---|---|---|---|"]
        for a, b in comps:
            d = _paired(records[a], records[b])
            rel = records[a]["metrics"]["cost_per_hour"] / records[b]["metrics"]["cost_per_hour"] - 1
            lines.append(f"| {a} | {b} ({records[b].get('kind')}) | {d['mean']:+.5f} ± {d['se']:.5f} | "
                         f"{d['z']:+.1f} | {100 * rel:+.1f} % |")
    for ln in lrn:
        goals = []
        if best:
            d = _paired(records[ln], records[best])
            goals.append(f"beats the best heuristic ({best}) by at least 3 paired standard errors: "
                         f"{'yes' if d['z'] <= -3 else 'no'} ({abs(d['z']):.1f} paired SE "
                         f"{'cheaper' if d['z'] < 0 else 'dearer'})")
        for rn in ref:
            rel = records[ln]["metrics"]["cost_per_hour"] / records[rn]["metrics"]["cost_per_hour"] - 1
            goals.append(f"within 10 % of the cost of the reference {rn}: {'yes' if rel <= 0.10 else 'no'} "
                         f"({100 * rel:+.1f} %)")
        if goals:
            lines += ["", f"Goal for the learned policy {ln}: " + "; ".join(goals) + "."]
    if bias:
        lines += ["", "Bank bias: the same policy on the bank it was tuned (heuristics, reference) or trained "
                  "(learned) on, minus its mean over the evaluation banks, paired over the evaluation seeds:", "",
                  "| policy | own bank | cost on own bank | own − evaluation banks | relative |",
                  "|---|---|---|---|---|"]
        for name, b in bias.items():
            own, ev = b["record"], records[name]
            rel = b["mean"] / ev["metrics"]["cost_per_hour"]
            lines.append(f"| {name} | {b['bank_seed']} | {own['metrics']['cost_per_hour']:.5f} | "
                         f"{b['mean']:+.5f} ± {b['se']:.5f} | {100 * rel:+.1f} % |")
    return "\n".join(lines) + "\n"


def _fmt_params(r) -> str:
    p = r.get("policy_params", {})

    def f(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, list):
            return "/".join(f(x) for x in v)
        return str(v)

    keep = {k: v for k, v in p.items() if k not in ("n_c", "n_depths", "n_features")}
    return ", ".join(f"{k}={f(v)}" for k, v in keep.items()) or "—"


def _plot(records: dict, path: Path) -> None:
    from ..plotting import save, subplots

    names = list(records)
    keys = [("cost_per_hour", "cost per operating hour"), ("failures_per_1000h", "failures per 1000 h"),
            ("availability", "availability")]
    colour = {"heuristic": "tab:blue", "reference": "tab:green", "learned": "tab:orange"}
    fig, axes = subplots(1, 3, figsize=(13, 4))
    for ax, (k, label) in zip(axes, keys, strict=True):
        vals = [records[n]["metrics"][k] for n in names]
        errs = [records[n]["metrics"][k + "_se"] for n in names]
        ax.bar(range(len(names)), vals, yerr=errs, capsize=4,
               color=[colour.get(records[n].get("kind"), "tab:gray") for n in names])
        ax.set_xticks(range(len(names)), [n.replace("_", " ") for n in names], fontsize=8, rotation=30,
                      ha="right")
        ax.set_title(label + " (mean ± s.e.)")
        if k == "availability":
            lo = min(v - e for v, e in zip(vals, errs, strict=True))
            ax.set_ylim(max(0.0, lo - 0.01), 1.0)
    n = records[names[0]]["metrics"]["episodes"]
    nb = records[names[0]]["metrics"].get("banks", 1)
    fig.suptitle(f"gearbench/GearInspection-v0, {n} episodes × {nb} evaluation banks per policy "
                 "(blue heuristic, green belief-state reference, orange learned)")
    fig.tight_layout()
    save(fig, path, dpi=120)

