"""Where a benchmark run's time goes: CPU seconds per record by model, task and track, and a projection.

    python experiments/cost_table.py [--results DIR] [--datasets-root DIR]   (default: the built-in leaderboard's)
                                     [--out docs/leaderboard/cost.md]
                                     [--project-units 4 --project-seeds 3 --config CONFIG --build-cpu S]

Reads the records named by the run manifest of ``--results`` and writes a markdown table of the CPU seconds
(``cpu_time_s``: every thread of the fitting process) and wall seconds (``wall_time_s``) per record, by model
and task (``task@dataset``: the dataset says the track), summed over repetitions, then the totals by model, by
task and by track, and the run's dataset-and-feature build CPU (from the manifest's timings).

``--project-units r --project-seeds s`` adds the cost of the same config with ``r`` times as many units (each
dataset ``r`` times the recordings) and ``s`` repetitions: each (model, task, track)'s mean CPU per record is
scaled by r^k with the exponent k of its model's measured growth with the training set (:data:`EXPONENTS`) and
by s; the build CPU (``--build-cpu`` or the manifest's) by r (one simulation per recording), once; the wall
time with ``--jobs 2`` on 2 cores is at least the CPU / 2.  A (model, task) measured on one track only (a
scaled run stopped early) counts at that cost on the other track; ``--config`` keeps only the (model, task)
pairs that config declares (a resized config measured by a run of the previous one); ``--dataset-scale
NAME=F`` scales the records of ideal dataset NAME and its field partner by F more (F the ratio of recordings
per unit of the resized config to the measured one).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

from gearbench._io import write_text
from gearbench.bench.runner import load_results

#: growth of a record's CPU with the training set, cost ∝ n^k, from two measured sizes of the ideal `detect` task:
#: the leaderboard run of SIMULATOR_VERSION 6 (96 units, 20,736 recordings; docs/leaderboard/leaderboard.md's
#: fit+predict s at that run's CPU/wall ratio 3626/4847) against the quarter-scale run of the sized config (12
#: units, 1,440 recordings; its records' cpu_time_s), n ratio 14.4: MiniRocket 836 vs 9.25 CPU s, k = ln 90 / ln 14.4
#: = 1.7 (its ridge classifier's cross-validation on 9,996 features grows faster than n); the CNN (k = 0.9), the
#: random forest (0.9) grow at most linearly, HGB (0.1) and condnorm (< 0, a fixed cost) far less: k = 0.5 for
#: those two and k = 1 for every other model, overestimates all.
EXPONENTS = {"minirocket": 1.7, "minirocket_depth": 1.7, "hgb": 0.5, "condnorm": 0.5}


def _f(x, nd=1) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:,.{nd}f}"


def _track(rec, specs) -> str:
    spec = specs.get(rec["dataset"])
    return "field" if spec is not None and getattr(spec, "tier", "ideal") == "field" else "ideal"


def cost_rows(records, specs) -> dict:
    """{(model, task@dataset, track): {"cpu": sum, "wall": sum, "n": records, "seeds": set}}."""
    out = defaultdict(lambda: {"cpu": 0.0, "wall": 0.0, "n": 0, "seeds": set()})
    for r in records:
        k = (r["model"], f"{r['task']}@{r['dataset']}", _track(r, specs))
        out[k]["cpu"] += float(r.get("cpu_time_s", math.nan))
        out[k]["wall"] += float(r.get("wall_time_s", math.nan))
        out[k]["n"] += 1
        out[k]["seeds"].add(int(r["seed"]))
    return out


def markdown(rows: dict, manifest: dict, project: tuple | None = None, pairs: dict | None = None) -> str:
    tm = manifest.get("timings", {})
    n_seeds = len({s for v in rows.values() for s in v["seeds"]}) or 1
    total = sum(v["cpu"] for v in rows.values())
    n_rec = sum(v["n"] for v in rows.values())
    out = [f"Run `{manifest.get('benchmark')}` (manifest of {manifest.get('created')}): {n_rec} records, "
           f"{n_seeds} repetition(s); fitting and scoring {total:,.0f} CPU s in the records "
           f"(run {_f(tm.get('run_s'), 0)} s wall, {_f(tm.get('run_cpu_s'), 0)} s CPU), datasets and features "
           f"{_f(tm.get('build_s'), 0)} s wall ({_f(tm.get('build_cpu_s'), 0)} s CPU).\n"]
    for title, key in (("model", 0), ("task", 1), ("track", 2)):
        agg = defaultdict(lambda: [0.0, 0.0, 0])
        for k, v in rows.items():
            a = agg[k[key]]
            a[0] += v["cpu"]
            a[1] += v["wall"]
            a[2] += v["n"]
        out += [f"| {title} | records | CPU s | share | wall s |", "|---|---|---|---|---|"]
        for name, (c, w, n) in sorted(agg.items(), key=lambda kv: -kv[1][0]):
            out.append(f"| {name} | {n} | {_f(c)} | {100 * c / total:.1f} % | {_f(w)} |")
        out.append("")
    out += ["CPU s per record (mean over its repetitions) by model and task:", "",
            "| model | task@dataset | track | repetitions | CPU s / record | wall s / record |",
            "|---|---|---|---|---|---|"]
    for (m, t, tr), v in sorted(rows.items(), key=lambda kv: -kv[1]["cpu"]):
        out.append(f"| {m} | {t} | {tr} | {v['n']} | {_f(v['cpu'] / v['n'], 2)} | {_f(v['wall'] / v['n'], 2)} |")
    if project is not None:
        out += ["", projection(rows, tm, project[:2], pairs or {}, n_seeds, project[2] if len(project) > 2 else None)]
    return "\n".join(out) + "\n"


def projection(rows: dict, tm: dict, project: tuple, pairs: dict, n_seeds: int, scale: dict | None = None) -> str:
    """The projected cost (module docstring); a (model, task) measured on one track only counts its cost on both.

    ``pairs``: {field dataset: ideal dataset} (:func:`gearbench.bench.track_comparison.pair_datasets`).
    """
    r, s = project
    measured = {}
    for (m, t, tr), v in rows.items():
        task, ds = t.split("@")
        measured[(m, task, pairs.get(ds, ds), tr)] = v["cpu"] / v["n"]
    keys = {(m, task, base) for (m, task, base, _) in measured}
    by_model, imputed = defaultdict(float), 0
    scale = scale or {}
    for m, task, base in keys:
        k = EXPONENTS.get(m.split(":")[0], 1.0)
        rr = r * scale.get(base, 1.0)
        tracks = ("ideal", "field") if pairs else ("ideal",)
        for tr in tracks:
            c = measured.get((m, task, base, tr))
            if c is None:
                c = measured[(m, task, base, "field" if tr == "ideal" else "ideal")]
                imputed += 1
            by_model[m] += c * rr ** k * s
    fit = sum(by_model.values())
    build = float(tm.get("build_cpu_s", math.nan)) * r
    top = ", ".join(f"{m} {c:,.0f}" for m, c in sorted(by_model.items(), key=lambda kv: -kv[1])[:6])
    extra = "".join(f", {d} × {f:g} more recordings per unit" for d, f in sorted(scale.items()))
    return (f"**Projection** to {r:g}× the units{extra} and {s} repetition(s) (record CPU × r^k, k of `EXPONENTS` in "
            "experiments/cost_table.py; build CPU × r, once: datasets and features are shared by the repetitions; "
            f"{imputed} (model, task) record(s) measured on one track only counted at that cost on the other): "
            f"fitting {fit:,.0f} CPU s ({top}), build {build:,.0f} CPU s, total {fit + build:,.0f} CPU s = "
            f"{(fit + build) / 2 / 60:.1f} min with `--jobs 2` on 2 cores if both stay busy.")


def main(argv=None) -> int:
    from perf._common import add_run_folders, run_folders

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_run_folders(ap)
    ap.add_argument("--out", default="docs/leaderboard/cost.md", help="markdown file to write")
    ap.add_argument("--project-units", type=float, default=None, help="project to this many times the units")
    ap.add_argument("--project-seeds", type=int, default=3, help="repetitions of the projection")
    ap.add_argument("--dataset-scale", action="append", default=[], metavar="NAME=F",
                    help="recordings per unit of the ideal dataset NAME (and its field partner) times F")
    ap.add_argument("--config", default=None, help="project only the (model, task) pairs this config declares")
    ap.add_argument("--build-cpu", type=float, default=None, help="build CPU s of the measured run (default: manifest)")
    args = ap.parse_args(argv)
    run_folders(args)
    try:
        records, manifest = load_results(args.results)
    except ValueError:          # a run still going (or stopped): no manifest yet, read the records written so far
        records = [json.loads(p.read_text()) for p in sorted(Path(args.results).rglob("seed*.json"))]
        manifest = {"benchmark": f"{args.results} (partial: no run manifest)", "created": "—", "timings": {}}
        if not records:
            raise SystemExit(f"{args.results}: no records") from None
    from gearbench.bench.track_comparison import dataset_specs, pair_datasets

    try:
        specs = dataset_specs(records, args.datasets_root)
    except ValueError:
        specs = {}
    if args.build_cpu is not None:
        manifest.setdefault("timings", {})["build_cpu_s"] = args.build_cpu
    scale = {a.split("=")[0]: float(a.split("=")[1]) for a in args.dataset_scale}
    project = None if args.project_units is None else (args.project_units, args.project_seeds, scale)
    rows = cost_rows(records, specs)
    if args.config is not None:
        from gearbench.bench.config import load_config

        allowed = {m.display: m.tasks for m in load_config(args.config).models}
        rows = {k: v for k, v in rows.items() if k[0] in allowed
                and (allowed[k[0]] is None or k[1].split("@")[0] in allowed[k[0]])}
    text = markdown(rows, manifest, project, pair_datasets(specs))
    from gearbench.dynamics import SIMULATOR_VERSION

    cmd = "python experiments/cost_table.py" + " ".join([""] + (argv if argv is not None else sys.argv[1:]))
    write_text(Path(args.out), f"<!-- generated by `{cmd}`; simulator_version={SIMULATOR_VERSION} -->\n" + text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
