"""Leaderboard: analyse the records of one run once, then render tables (terminal, Markdown, HTML) and figures.

:func:`analyse` takes the records named by a run manifest (:func:`gearbench.bench.runner.load_results`)
and computes, per task:

* for every model, the scores pooled over the folds and seeds of its records (each test recording is
  scored once per repetition, by the model of its fold) — AUROC (fold-stratified), realised FPR and
  TPR at the deployed 1 % and 5 % thresholds, the earliest detectable crack level at the deployed 1 %
  threshold, the oracle TPR at 1 % FPR read off the test ROC (an operating point no one could deploy),
  or MAE — each with a 95 % percentile interval from the unit bootstrap
  (:class:`gearbench.bench.metrics.UnitBootstrap`: test units resampled, the same resamples for every
  seed, model and task of a dataset);
* paired differences of the main score against the best model of the task, on the same resamples
  (the interval of the difference; "beats" only where it excludes 0);

and, per task kind, a rank-based comparison over tasks (Friedman test and Nemenyi critical difference
by ``autorank``, the CD diagram) and one aggregate score per model (interquartile mean over tasks,
``rliable.metrics.aggregate_iqm``, with its interval from the same unit resamples).
"""

from __future__ import annotations

import contextlib
import html
import io
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import write_text
from . import metrics
from .tasks import HIGHER_IS_BETTER

#: every score: (label, higher is better (None: a rate to compare with its target), kind)
SCORES = {
    "auroc": ("AUROC", True, "detect"),
    "tpr_1pct": ("TPR @ deployed 1 % thr.", True, "detect"),
    "fpr_1pct": ("FPR @ deployed 1 % thr.", None, "detect"),
    "tpr_5pct": ("TPR @ deployed 5 % thr.", True, "detect"),
    "fpr_5pct": ("FPR @ deployed 5 % thr.", None, "detect"),
    "earliest_cl_1pct": ("earliest CL % @ 1 % thr.", False, "detect"),
    "oracle_tpr_at_1pct_fpr": ("oracle TPR @ 1 % FPR (test ROC)", True, "detect"),
    "mae_mm": ("MAE (mm)", False, "depth"),
    "mae_cl_points": ("MAE (CL points)", False, "depth"),
}
#: scores shown with an interval
WITH_INTERVAL = ("auroc", "tpr_1pct", "fpr_1pct", "tpr_5pct", "fpr_5pct", "earliest_cl_1pct", "mae_mm")
#: the minimum number of tasks for the rank test (autorank needs five)
MIN_RANK_TASKS = 5
BOOT_SEED = 0


# -- rows of records ------------------------------------------------------------------------------
_NEEDED = ("task", "kind", "model", "seed", "main_score", "dataset", "dataset_digest", "task_version", "protocol",
           "folds", "test")


def _check_record(rec, where: str = "record") -> None:
    if not isinstance(rec, dict):
        raise ValueError(f"{where}: not a result record (a JSON object)")
    missing = [k for k in _NEEDED if k not in rec]
    if missing:
        raise ValueError(f"{where}: not a result record of this version (missing {missing})")
    t = rec["test"]
    n = {k: len(t.get(k, [])) for k in ("recording", "unit", "fold", "target", "level", "score")}
    if len(set(n.values())) != 1 or n["score"] == 0:
        raise ValueError(f"{where} ({rec['task']}/{rec['model']} seed {rec['seed']}): test arrays of unequal "
                         f"or zero length {n}")
    folds = {f["fold"] for f in rec["folds"]}
    if not set(t["fold"]) <= folds:
        raise ValueError(f"{where}: test rows name folds {sorted(set(t['fold']) - folds)} the record does not have")


def _float(v) -> float:
    if v is None:
        return math.nan
    if isinstance(v, str):
        return float(v)  # "inf"
    return float(v)


def rows_of(records: list) -> dict:
    """Test rows of the records of one (task, model), seeds stacked.

    Arrays ``rep, fold, unit, recording, target, level, score`` and, for a detector, ``flag_<a>`` (flagged
    at the deployed threshold of target rate ``a``) and ``oracle`` (flagged at the 1 % threshold read off
    the fold's own test healthy scores).
    """
    for i, r in enumerate(records):
        _check_record(r, f"record {i}")
    cols = defaultdict(list)
    kind = records[0]["kind"]
    for r in records:
        t = r["test"]
        n = len(t["score"])
        cols["rep"].append(np.full(n, int(r["seed"])))
        for k in ("fold", "unit", "recording"):
            cols[k].append(np.asarray(t[k], dtype=int))
        for k in ("target", "level", "score"):
            cols[k].append(np.asarray(t[k], dtype=float))  # a null (None) becomes NaN
        if kind == "detect":
            thr = {f["fold"]: f["thresholds"] for f in r["folds"]}
            fold = cols["fold"][-1]
            score = cols["score"][-1]
            if not np.all(np.isfinite(score)):
                raise ValueError(f"record {r['task']}/{r['model']} seed {r['seed']} holds non-finite scores")
            for a in metrics.TARGET_FPRS:
                cols[f"flag_{a}"].append(score > np.array([_float(thr[f][str(a)]) for f in fold]))
            y = cols["target"][-1].astype(bool)
            oracle = np.zeros(n, dtype=bool)
            for f in np.unique(fold):
                m = fold == f
                oracle[m] = score[m] > metrics.threshold_at_fpr(score[m & ~y], 0.01)
            cols["oracle"].append(oracle)
    rows = {k: np.concatenate(v) for k, v in cols.items()}
    if not np.all(np.isfinite(rows["score"])):
        raise ValueError(f"records of {records[0]['task']}/{records[0]['model']} hold non-finite predictions")
    return rows


def statistics_of(rows: dict, kind: str, units, reference_thickness_mm: float = math.nan) -> dict:
    """``{score: statistic(C)}`` of the rows (see :func:`rows_of`) for unit-count matrices over ``units``."""
    _, col = metrics.unit_columns(rows["unit"], units)
    n = len(units)
    if kind == "detect":
        y = rows["target"].astype(bool)
        f1, f5 = rows[f"flag_{metrics.TARGET_FPRS[0]}"], rows[f"flag_{metrics.TARGET_FPRS[1]}"]
        return {"auroc": metrics.StratifiedAUROC(y, rows["score"], rows["fold"], col, n, rows["rep"]),
                "tpr_1pct": metrics.weighted_rate(f1, y, col, n), "fpr_1pct": metrics.weighted_rate(f1, ~y, col, n),
                "tpr_5pct": metrics.weighted_rate(f5, y, col, n), "fpr_5pct": metrics.weighted_rate(f5, ~y, col, n),
                "earliest_cl_1pct": metrics.weighted_earliest(f1, y, rows["level"], col, n),
                "oracle_tpr_at_1pct_fpr": metrics.weighted_rate(rows["oracle"], y, col, n)}
    mae = metrics.weighted_mae(rows["target"], rows["score"], col, n)
    return {"mae_mm": mae, "mae_cl_points": lambda C: 100.0 * mae(C) / reference_thickness_mm}


def point_scores(records: list) -> dict:
    """Point scores of records of one (task, model) (all weights one)."""
    rows = rows_of(records)
    units = np.unique(rows["unit"])
    stats = statistics_of(rows, records[0]["kind"], units, _float(records[0].get("reference_thickness_mm")))
    ones = np.ones((1, units.size))
    return {k: float(fn(ones)[0]) for k, fn in stats.items()}


# -- analysis -------------------------------------------------------------------------------------
@dataclass
class ModelResult:
    """Scores of one model on one task: (point, low, high) per score and the bootstrap replicates."""

    model: str
    scores: dict  # score -> (point, low, high)
    replicates: np.ndarray  # bootstrap replicates of the main score
    rows_key: tuple  # identifies the (repetition, recording) rows, for pairing
    seeds: list
    fit_s: float
    tuned: str
    transductive: bool
    calibration: str


@dataclass
class TaskResult:
    """One task of the leaderboard: its protocol, sizes, models (best first) and paired comparisons."""

    name: str
    kind: str
    version: int
    main: str
    dataset: str
    dataset_digest: str
    protocol: dict
    seeds: list
    n_units: int
    n_recordings: int
    n_folds: int
    models: list = field(default_factory=list)  # ModelResult, best first
    paired: list = field(default_factory=list)  # dicts, see _paired

    @property
    def n_text(self) -> str:
        """Test-set size as text: "<units> units / <recordings> rec."."""
        return f"{self.n_units} units / {self.n_recordings} rec."


@dataclass
class Board:
    """The whole leaderboard: tasks, rank aggregates per kind, bootstrap resamples and notes."""

    tasks: dict  # name -> TaskResult
    ranks: dict  # kind -> dict (see _ranks)
    n_boot: int
    notes: list = field(default_factory=list)


def _tuned(recs) -> str:
    """The chosen hyper-parameters over folds and seeds, most frequent first ("—" without a grid)."""
    if not any(r.get("param_grid") for r in recs):
        return "—"
    count = defaultdict(int)
    for r in recs:
        for f in r["folds"]:
            count[", ".join(f"{k}={v}" for k, v in sorted(f["chosen_params"].items()))] += 1
    total = sum(count.values())
    return "; ".join(f"{k} ({n}/{total})" for k, n in sorted(count.items(), key=lambda kv: -kv[1]))


def _sign(main: str) -> int:
    return 1 if HIGHER_IS_BETTER.get(main, True) else -1


def analyse(records: list, n_boot: int = 1000, notes: list | None = None) -> Board:
    """Analyse the records of one run (see the module docstring); raises ValueError on mixed records."""
    if not records:
        raise ValueError("no result records to analyse")
    by_task = defaultdict(lambda: defaultdict(list))
    for i, r in enumerate(records):
        _check_record(r, f"record {i}")
        by_task[r["task"]][r["model"]].append(r)
    tasks = {}
    for task, by_model in sorted(by_task.items()):
        first = next(iter(by_model.values()))[0]
        ident = ("dataset_digest", "task_version", "protocol", "kind", "main_score")
        for model, recs in by_model.items():
            for r in recs:
                bad = [k for k in ident if r[k] != first[k]]
                if bad:
                    raise ValueError(f"task {task}: records of different {bad} are mixed ({model} seed {r['seed']} "
                                     f"vs {first['model']} seed {first['seed']}); render one run's manifest")
            seeds = [r["seed"] for r in recs]
            if len(set(seeds)) != len(seeds):
                raise ValueError(f"task {task}, model {model}: seed(s) repeated in the records {sorted(seeds)}")
        built = {m: rows_of(recs) for m, recs in by_model.items()}
        units = np.unique(np.concatenate([rows["unit"] for rows in built.values()]))
        boot = metrics.UnitBootstrap(units, n_boot=n_boot, seed=BOOT_SEED)
        main = first["main_score"]
        tr = TaskResult(task, first["kind"], first["task_version"], main, first["dataset"], first["dataset_digest"],
                        first["protocol"], sorted({r["seed"] for recs in by_model.values() for r in recs}),
                        int(units.size), int(max(np.unique(rows["recording"]).size for rows in built.values())),
                        int(max(len(r["folds"]) for recs in by_model.values() for r in recs)))
        for model, rows in built.items():
            recs = by_model[model]
            stats = statistics_of(rows, first["kind"], boot.units, _float(recs[0].get("reference_thickness_mm")))
            scores, main_reps = {}, None
            for name, (point, reps) in boot.replicates(stats).items():
                method = "inverted_cdf" if name.startswith("earliest") else "linear"
                lo, hi = metrics.interval(reps, method=method) if name in WITH_INTERVAL else (math.nan, math.nan)
                scores[name] = (point, lo, hi)
                if name == main:
                    main_reps = reps
            order = np.lexsort((rows["recording"], rows["rep"]))
            tr.models.append(ModelResult(
                model, scores, main_reps, (rows["rep"][order].tobytes(), rows["recording"][order].tobytes()),
                sorted(r["seed"] for r in recs),
                float(np.mean([sum(f["fit_time_s"] + f["predict_time_s"] for f in r["folds"]) for r in recs])),
                _tuned(recs), any(r.get("transductive") for r in recs), recs[0].get("calibration", "val")))
        s = _sign(main)
        tr.models.sort(key=lambda m: (-s * m.scores[main][0] if math.isfinite(m.scores[main][0]) else math.inf,
                                      m.model))
        tr.paired = _paired(tr)
        tasks[task] = tr
    board = Board(tasks, {}, n_boot, list(notes or []))
    board.ranks = {kind: _ranks(board, kind) for kind in ("detect", "depth")
                   if any(t.kind == kind for t in tasks.values())}
    return board


def paired_difference(tr: TaskResult, m: ModelResult, ref: ModelResult) -> dict:
    """Main score of ``m`` minus that of ``ref`` on the same unit resamples, with its interval.

    ``side``: "better" or "worse" where the interval excludes 0 (by the score's direction), else "tie";
    "unpaired" (NaN difference) when the two were scored on different test recordings.
    """
    if m.rows_key != ref.rows_key:
        return {"diff": math.nan, "low": math.nan, "high": math.nan, "side": "unpaired"}
    s = _sign(tr.main)
    lo, hi = metrics.interval(m.replicates - ref.replicates)
    side = "worse" if ((hi < 0) if s > 0 else (lo > 0)) else "better" if ((lo > 0) if s > 0 else (hi < 0)) else "tie"
    return {"diff": m.scores[tr.main][0] - ref.scores[tr.main][0], "low": lo, "high": hi, "side": side}


def _paired(tr: TaskResult) -> list:
    """Main score of every model minus that of the best model, on the same unit resamples."""
    best = tr.models[0]
    verdicts = {"worse": f"{best.model} beats it", "better": "beats the best", "tie": "ties with the best",
                "unpaired": "not paired (different test recordings)"}
    out = []
    for m in tr.models[1:]:
        d = paired_difference(tr, m, best)
        out.append({"model": m.model, "best": best.model, "diff": d["diff"], "low": d["low"], "high": d["high"],
                    "verdict": verdicts[d["side"]]})
    return out


def missing_comparison_packages() -> list:
    """The optional packages of the comparison over tasks (extra ``bench``) that are not installed."""
    from importlib.util import find_spec

    return [name for name in ("autorank", "rliable") if find_spec(name) is None]


def _ranks(board: Board, kind: str) -> dict:
    """Friedman / Nemenyi over the tasks of one kind (autorank) and the aggregate IQM per model."""
    tasks = [t for t in board.tasks.values() if t.kind == kind]
    models = sorted(set.intersection(*[{m.model for m in t.models} for t in tasks]))
    left_out = sorted({m.model for t in tasks for m in t.models} - set(models))
    out = {"kind": kind, "tasks": [t.name for t in tasks], "models": models, "left_out": left_out,
           "main": tasks[0].main, "aggregate": {}, "autorank": None, "note": ""}
    if len({t.main for t in tasks}) != 1:
        out["note"] = "tasks of this kind have different main scores: no comparison over tasks"
        return out
    missing = missing_comparison_packages()
    if missing:
        out["note"] = (f"the comparison over tasks needs {' and '.join(missing)}: "
                       "pip install 'gearbench[bench]'")
        return out
    from rliable.metrics import aggregate_iqm

    for name in models:
        res = [next(m for m in t.models if m.model == name) for t in tasks]
        points = np.array([[r.scores[t.main][0] for r, t in zip(res, tasks, strict=True)]])
        reps = np.column_stack([r.replicates for r in res])
        point = float(aggregate_iqm(points[0]))
        agg = np.array([aggregate_iqm(row) for row in reps])
        out["aggregate"][name] = (point, *metrics.interval(agg))
    if len(tasks) < MIN_RANK_TASKS or len(models) < 3:
        out["note"] = (f"rank comparison needs at least {MIN_RANK_TASKS} tasks and 3 models "
                       f"({len(tasks)} tasks, {len(models)} models here)")
        return out
    import pandas as pd
    from autorank import autorank

    data = pd.DataFrame({name: [next(m for m in t.models if m.model == name).scores[t.main][0] for t in tasks]
                         for name in models}, index=[t.name for t in tasks])
    order = "descending" if HIGHER_IS_BETTER.get(out["main"], True) else "ascending"
    with contextlib.redirect_stdout(io.StringIO()):
        res = autorank(data, alpha=0.05, verbose=False, force_mode="nonparametric", order=order)
    out["autorank"] = res
    out["mean_rank"] = {str(k): float(v) for k, v in res.rankdf["meanrank"].items()}
    out["pvalue"], out["cd"] = float(res.pvalue), (None if res.cd is None else float(res.cd))
    out["omnibus"], out["posthoc"] = res.omnibus, res.posthoc
    return out


# -- rendering -------------------------------------------------------------------------------------
def _fmt(x, nd=3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if isinstance(x, float) and math.isinf(x):
        return "never"
    return f"{x:.{nd}f}"


def _nd(name: str) -> int:
    return 1 if name.startswith("earliest") or name == "mae_cl_points" else 3


def _ci(score: tuple, name: str) -> str:
    p, lo, hi = score
    nd = _nd(name)
    if name not in WITH_INTERVAL:
        return _fmt(p, nd)
    return f"{_fmt(p, nd)} [{_fmt(lo, nd)}, {_fmt(hi, nd)}]"


def _columns(tr: TaskResult) -> list:
    names = [k for k, v in SCORES.items() if v[2] == tr.kind]
    return [tr.main] + [k for k in names if k != tr.main]


def _header(tr: TaskResult) -> str:
    seeds = ", ".join(map(str, tr.seeds))
    return (f"{tr.name}: {tr.main} (task v{tr.version}, dataset {tr.dataset} {tr.dataset_digest[:12]}; "
            f"{tr.n_folds}-fold over units × {len(tr.seeds)} of {tr.protocol['repetitions']} repetitions, "
            f"seeds {seeds}; 95 % intervals: bootstrap over {tr.n_units} test units, "
            f"{tr.n_recordings} test recordings)")


def to_markdown(board: Board) -> str:
    """Leaderboard tables in Markdown, one per task, with the interval legend and the notes."""
    out = [f"Intervals: 95 % percentile bootstrap over test units ({board.n_boot} resamples), pooled over folds and "
           "seeds; `n` = test units / test recordings behind every interval.  FPR/TPR at the thresholds deployed "
           "from healthy training/validation recordings; the oracle column reads its threshold off the test ROC.\n"]
    for note in board.notes:
        out.append(f"*Note: {note}.*\n")
    for tr in board.tasks.values():
        cols = _columns(tr)
        out.append(f"### {_header(tr)}\n")
        head = ["rank", "model", "n"] + [SCORES[c][0] + (" [95 % CI]" if c in WITH_INTERVAL else "") for c in cols]
        head += ["tuned on validation", "fit+predict s"]
        out.append("| " + " | ".join(head) + " |")
        out.append("|" + "---|" * len(head))
        for i, m in enumerate(tr.models, 1):
            name = m.model + (" (transductive)" if m.transductive else "")
            cells = [str(i), name, tr.n_text] + [_ci(m.scores[c], c) for c in cols] + [m.tuned, _fmt(m.fit_s, 2)]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def paired_markdown(board: Board) -> str:
    """Paired differences against the best model of each task, in Markdown."""
    out = ["Paired differences of the main score against the best model of each task, on the same test units and "
           "recordings (95 % interval of the difference from the same unit resamples).  A model is beaten only "
           "where the interval excludes 0; otherwise it ties with the best.\n"]
    for tr in board.tasks.values():
        label = SCORES[tr.main][0]
        out.append(f"#### {tr.name}: best {tr.models[0].model} ({label} {_fmt(tr.models[0].scores[tr.main][0])})\n")
        out.append(f"| model | Δ {label} vs best [95 % CI] | n | verdict |")
        out.append("|---|---|---|---|")
        for p in tr.paired:
            out.append(f"| {p['model']} | {_fmt(p['diff'])} [{_fmt(p['low'])}, {_fmt(p['high'])}] | {tr.n_text} | "
                       f"{p['verdict']} |")
        out.append("")
    return "\n".join(out)


def ranks_markdown(board: Board) -> str:
    """Rank comparisons across tasks (Friedman/Nemenyi and aggregates) per task kind, in Markdown."""
    out = []
    for kind, r in board.ranks.items():
        label = SCORES[r["main"]][0]
        units = sorted({board.tasks[t].n_text for t in r["tasks"]})
        out.append(f"#### {kind} tasks ({', '.join(r['tasks'])})\n")
        if not r["aggregate"]:
            out.append(f"{r['note']}.\n")
            continue
        if r.get("autorank") is not None:
            out.append(f"Friedman test over {len(r['tasks'])} tasks: p = {r['pvalue']:.3g}; Nemenyi critical "
                       f"difference of mean ranks CD = {r['cd']:.2f} (α = 0.05, autorank).  Aggregate: interquartile "
                       f"mean of {label} over the tasks (rliable), 95 % interval from the unit bootstrap "
                       f"(n per task: {'; '.join(units)}).\n")
        else:
            out.append(f"{r['note']}.  Aggregate: interquartile mean of {label} over the tasks (rliable), 95 % "
                       f"interval from the unit bootstrap (n per task: {'; '.join(units)}).\n")
        ranks = r.get("mean_rank", {})
        s = _sign(r["main"])
        order = sorted(r["aggregate"], key=lambda m: (ranks.get(m, 0.0), -s * r["aggregate"][m][0]))
        out.append(f"| model | mean rank | aggregate {label} (IQM) [95 % CI] |")
        out.append("|---|---|---|")
        for m in order:
            p, lo, hi = r["aggregate"][m]
            out.append(f"| {m} | {_fmt(ranks.get(m), 2) if ranks else '—'} | {_fmt(p)} [{_fmt(lo)}, {_fmt(hi)}] |")
        if r["left_out"]:
            out.append(f"\nleft out (not run on every {kind} task): {', '.join(r['left_out'])}")
        out.append("")
    return "\n".join(out)


def to_text(board: Board) -> str:
    """Leaderboard as plain text for the terminal, one block per task."""
    lines = [f"note: {n}" for n in board.notes]
    for tr in board.tasks.values():
        cols = [tr.main, "tpr_1pct", "fpr_1pct", "earliest_cl_1pct"] if tr.kind == "detect" else _columns(tr)
        lines.append(f"== {_header(tr)} ==")
        width = max(len(m.model) for m in tr.models) + 2
        heads = []
        for c in cols:
            heads.append(f"{c:>26s}" if c in WITH_INTERVAL else f"{c:>12s}")
        heads.append(f"  {'Δ ' + tr.main + ' vs best [95 % CI]':<28s}")
        lines.append(f"{'model':{width}s}" + " ".join(heads))
        paired = {p["model"]: p for p in tr.paired}
        for m in tr.models:
            cells = [f"{_ci(m.scores[c], c):>26s}" if c in WITH_INTERVAL else f"{_fmt(m.scores[c][0], _nd(c)):>12s}"
                     for c in cols]
            p = paired.get(m.model)
            verdict = "best" if p is None else (f"{_fmt(p['diff'])} [{_fmt(p['low'])}, {_fmt(p['high'])}] "
                                                 + ("tie" if p["verdict"].startswith("ties") else "beaten"
                                                    if "beats it" in p["verdict"] else p["verdict"]))
            cells.append(f"  {verdict}")
            lines.append(f"{m.model:{width}s}" + " ".join(cells))
        lines.append("")
    return "\n".join(lines)


def to_png(board: Board, path) -> str:
    """Main score of every model with its interval, one panel per task."""
    from ..plotting import save, subplots

    tables = list(board.tasks.values())
    fig, axes = subplots(len(tables), 1, figsize=(8, sum(0.3 * len(t.models) + 1.0 for t in tables)), squeeze=False,
                         gridspec_kw={"height_ratios": [len(t.models) + 1.5 for t in tables]})
    for ax, tr in zip(axes[:, 0], tables, strict=True):
        vals = np.array([m.scores[tr.main][0] for m in tr.models])
        lo = np.array([m.scores[tr.main][1] for m in tr.models])
        hi = np.array([m.scores[tr.main][2] for m in tr.models])
        y = np.arange(len(tr.models))[::-1]
        ax.hlines(y, lo, hi, color="#4477aa", lw=2.5)
        ax.plot(vals, y, "o", color="#223355", ms=4)
        ax.set_yticks(y, [m.model for m in tr.models], fontsize=7)
        better = "higher" if HIGHER_IS_BETTER.get(tr.main, True) else "lower"
        ax.set_xlabel(f"{SCORES[tr.main][0]} ({better} is better), 95 % unit-bootstrap interval", fontsize=8)
        ax.set_title(f"{tr.name} (n = {tr.n_text})", fontsize=9)
        if tr.main == "auroc":
            ax.axvline(0.5, color="grey", ls="--", lw=0.8)
        ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return save(fig, path)


def cd_png(board: Board, kind: str, path) -> str | None:
    """Critical-difference diagram (autorank) of one kind's rank comparison; None when there is none."""
    r = board.ranks.get(kind)
    if not r or r.get("autorank") is None:
        return None
    from autorank import plot_stats

    from ..plotting import save, subplots

    fig, ax = subplots(figsize=(9, 0.3 * len(r["models"]) + 1.8))
    with contextlib.redirect_stdout(io.StringIO()):
        plot_stats(r["autorank"], allow_insignificant=True, ax=ax)
    ax.set_title(f"{kind}: mean rank over {len(r['tasks'])} tasks (Friedman p = {r['pvalue']:.2g}, "
                 f"Nemenyi CD = {r['cd']:.2f})", fontsize=9)
    return save(fig, path)


def to_html(board: Board, png_name: str | None = None, title: str = "gearbench leaderboard") -> str:
    """Leaderboard as a standalone HTML page (with the PNG ``png_name`` when given)."""
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin-bottom:2em}"
             "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}td:nth-child(2){text-align:left}"
             "</style></head><body>", f"<h1>{html.escape(title)}</h1>"]
    for note in board.notes:
        parts.append(f"<p><em>Note: {html.escape(note)}.</em></p>")
    if png_name:
        parts.append(f"<img src='{html.escape(png_name)}' style='max-width:100%'>")
    for tr in board.tasks.values():
        cols = _columns(tr)
        parts.append(f"<h2>{html.escape(tr.name)}</h2><p>{html.escape(_header(tr))}</p><table>")
        head = ["rank", "model", "n"] + [SCORES[c][0] + (" [95% CI]" if c in WITH_INTERVAL else "") for c in cols]
        head += ["tuned on validation", "fit+predict s"]
        parts.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>")
        for i, m in enumerate(tr.models, 1):
            cells = [str(i), m.model, tr.n_text] + [_ci(m.scores[c], c) for c in cols] + [m.tuned, _fmt(m.fit_s, 2)]
            parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
        parts.append("</table>")
    parts.append("</body></html>")
    return "\n".join(parts)


def render(board: Board, out_dir, title: str = "gearbench leaderboard", stamp: str | None = None) -> dict:
    """Write the leaderboard files (Markdown, HTML, PNG) into ``out_dir``.

    Write leaderboard.{md,html,png}, paired.md, ranks.md and cd_<kind>.png into ``out_dir``
    (``stamp``: a first line for the Markdown files, e.g. the command that made them).
    """
    out = Path(out_dir)
    paths = {"md": out / "leaderboard.md", "html": out / "leaderboard.html", "png": out / "leaderboard.png",
             "paired": out / "paired.md", "ranks": out / "ranks.md"}
    head = "" if stamp is None else stamp.rstrip("\n") + "\n"
    to_png(board, paths["png"])
    write_text(paths["md"], head + to_markdown(board))
    write_text(paths["html"], to_html(board, "leaderboard.png", title))
    write_text(paths["paired"], head + paired_markdown(board))
    write_text(paths["ranks"], head + ranks_markdown(board))
    for kind in board.ranks:
        p = cd_png(board, kind, out / f"cd_{kind}.png")
        if p:
            paths[f"cd_{kind}"] = Path(p)
    return {k: str(v) for k, v in paths.items()}
