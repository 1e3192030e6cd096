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

from .. import paths

log = logging.getLogger(__name__)

DEFAULT_OUT = "results/policies"
#: the learned policy shipped as package data (gearbench/data/models)
SHIPPED_MODEL = str(paths.data_dir("models", "gear_inspection_learned.npz"))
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
    from .policy_report import plot_policies, policy_table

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
    table = policy_table(records, res["bias"], res["banks"], res["best_heuristic"])
    write_text(out / "table.md", table)
    print(table)
    if records:
        plot_policies(records, out / "policies.png")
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
