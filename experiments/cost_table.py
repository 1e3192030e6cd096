"""Where a benchmark run's time goes: CPU seconds per record by model, task and track, and a projection.

    python experiments/cost_table.py [--results results/leaderboard] [--datasets-root cache/datasets]
                                     [--out docs/leaderboard/cost.md]
                                     [--project-units 4 --project-seeds 3]

Reads the records named by the run manifest of ``--results`` and writes a markdown table of the CPU seconds
(``cpu_time_s``: every thread of the fitting process) and wall seconds (``wall_time_s``) per record, by model
and task (``task@dataset``: the dataset says the track), summed over repetitions, then the totals by model, by
task and by track, and the run's dataset-and-feature build CPU (from the manifest's timings).

``--project-units r --project-seeds s`` adds the cost of the same config with ``r`` times as many units (each
dataset ``r`` times the recordings) and ``s`` repetitions: a record's CPU is scaled by r^k with the exponent k of
its model's measured growth with the training set (:data:`EXPONENTS`), the build CPU by r (one simulation per
recording), and everything by s / (repetitions measured); the wall time with ``--jobs 2`` on 2 cores is at
least the CPU / 2.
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

#: growth of a record's CPU with the training set, cost ∝ n^k, measured on the ideal leaderboard run of
#: SIMULATOR_VERSION 6 (docs/leaderboard/leaderboard.md, fit+predict s, one repetition): detect on `main`
#: (20,736 recordings) against monitor on `monitoring` (3,840), ratio 5.4 in recordings: MiniRocket 1118 s vs
#: 22.8 s (k = ln 49 / ln 5.4 = 2.3: its ridge classifier's cross-validation on 9,996 features), the CNN 510 s vs
#: 22.3 s (k = 1.9), the random forest 126 s vs 20.1 s (k = 1.1); QUANT, run on `monitoring` only there, its
#: 200 unpruned extra trees n·log n (k = 1.1); every other model linear (k = 1), a slight overestimate for the
#: threshold detectors (their cost is mostly fixed).
EXPONENTS = {"minirocket": 2.3, "minirocket_depth": 2.3, "cnn": 1.9, "cnn_depth": 1.9, "random_forest": 1.1,
             "quant": 1.1}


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


def markdown(rows: dict, manifest: dict, project: tuple | None = None) -> str:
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
        r, s = project
        fit = sum(v["cpu"] * r ** EXPONENTS.get(k[0].split(":")[0], 1.0) for k, v in rows.items()) * s / n_seeds
        build = float(tm.get("build_cpu_s", math.nan)) * r
        by_model = defaultdict(float)
        for k, v in rows.items():
            by_model[k[0]] += v["cpu"] * r ** EXPONENTS.get(k[0].split(":")[0], 1.0) * s / n_seeds
        top = ", ".join(f"{m} {c:,.0f}" for m, c in sorted(by_model.items(), key=lambda kv: -kv[1])[:6])
        out += ["", f"**Projection** to {r:g}× the units and {s} repetition(s) (record CPU × r^k, k of `EXPONENTS` "
                "in experiments/cost_table.py; build CPU × r, once: datasets and features are shared by the "
                f"repetitions): "
                f"fitting {fit:,.0f} CPU s ({top}), build {build:,.0f} CPU s, total {fit + build:,.0f} CPU s = "
                f"{(fit + build) / 2 / 60:.1f} min with `--jobs 2` on 2 cores if both stay busy."]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--results", default="results/leaderboard", help="results folder of a run (with its manifest)")
    ap.add_argument("--datasets-root", default="cache/datasets", help="where the run's datasets were built (tracks)")
    ap.add_argument("--out", default="docs/leaderboard/cost.md", help="markdown file to write")
    ap.add_argument("--project-units", type=float, default=None, help="project to this many times the units")
    ap.add_argument("--project-seeds", type=int, default=3, help="repetitions of the projection")
    args = ap.parse_args(argv)
    try:
        records, manifest = load_results(args.results)
    except ValueError:          # a run still going (or stopped): no manifest yet, read the records written so far
        records = [json.loads(p.read_text()) for p in sorted(Path(args.results).rglob("seed*.json"))]
        manifest = {"benchmark": f"{args.results} (partial: no run manifest)", "created": "—", "timings": {}}
        if not records:
            raise SystemExit(f"{args.results}: no records") from None
    try:
        from gearbench.bench.track_comparison import dataset_specs

        specs = dataset_specs(records, args.datasets_root)
    except ValueError:
        specs = {}
    project = None if args.project_units is None else (args.project_units, args.project_seeds)
    text = markdown(cost_rows(records, specs), manifest, project)
    from gearbench.dynamics import SIMULATOR_VERSION

    cmd = "python experiments/cost_table.py" + ("" if project is None else
                                                f" --project-units {project[0]:g} --project-seeds {project[1]}")
    write_text(Path(args.out), f"<!-- generated by `{cmd}`; simulator_version={SIMULATOR_VERSION} -->\n" + text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
