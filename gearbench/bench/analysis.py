"""Analysis of one run's records: scores with intervals, controlled verdicts, cross-dataset comparison.

:func:`analyse` takes the records named by a run manifest (:func:`gearbench.bench.runner.load_results`)
and computes, per task:

* for every model, the scores pooled over the folds and repetitions of its records (each test
  recording is scored once per repetition, by the model of its fold): the between-gearbox AUROC
  (:class:`gearbench.bench.metrics.BetweenUnitAUROC`, pairs inside a fold, or across folds when a fold
  holds a single unit; the all-pairs estimator as the named variant ``auroc_all_pairs``), realised FPR
  and TPR at the deployed 1 % and 5 % thresholds (with the calibration units' uncertainty,
  :class:`~gearbench.bench.deployed.DeployedRate`, when the records hold the calibration scores), the
  earliest detectable crack level, the oracle TPR at 1 % FPR read off the test ROC, or MAE — each with
  a 95 % interval: the AUROC by the studentized unit bootstrap on its unbiased U-statistic variance
  (:mod:`gearbench.bench.ustat`, refit component in the pivot); the others by the percentile interval of
  the unit bootstrap (test units resampled) with one repetition; with several, the two-stage interval of
  :mod:`gearbench.bench.refit` (unit-bootstrap variance + between-repetition variance / R, Student's t
  at the Satterthwaite degrees of freedom: refit variance); the deployed rates with the slot
  bootstrap variance over test and calibration units (:meth:`~gearbench.bench.deployed.DeployedRate.unit_variance`)
  on the logit scale;
* the controlled verdicts of :mod:`gearbench.bench.verdicts`: a simultaneous band over every pairwise
  difference of the main score (family-wise error 5 % per task), the verdict of every model against
  the best (``beaten`` / ``equivalent within ±δ`` / ``inconclusive``), and each model's probability of
  being the best;

and, per task name, a comparison over *independent* datasets only (disjoint units, different seeds):
the probability of improvement of every pair of models.  Tasks that share a dataset's units are never
combined.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from .. import _settings as T
from . import metrics, refit, verdicts
from .tasks import HIGHER_IS_BETTER

#: every score: (label, higher is better (None: a rate to compare with its target), kind)
SCORES = {
    "auroc": ("AUROC (between gearboxes)", True, "detect"),
    "tpr_1pct": ("TPR @ deployed 1 % thr.", True, "detect"),
    "fpr_1pct": ("FPR @ deployed 1 % thr.", None, "detect"),
    "tpr_5pct": ("TPR @ deployed 5 % thr.", True, "detect"),
    "fpr_5pct": ("FPR @ deployed 5 % thr.", None, "detect"),
    "earliest_cl_1pct": ("earliest CL % @ 1 % thr.", False, "detect"),
    "oracle_tpr_at_1pct_fpr": ("oracle TPR @ 1 % FPR (test ROC)", True, "detect"),
    "auroc_all_pairs": ("AUROC, all pairs (old estimator)", True, "detect"),
    "mae_mm": ("MAE (mm)", False, "depth"),
    "mae_cl_points": ("MAE (CL points)", False, "depth"),
}
#: scores shown with an interval
WITH_INTERVAL = ("auroc", "tpr_1pct", "fpr_1pct", "tpr_5pct", "fpr_5pct", "earliest_cl_1pct", "mae_mm")
BOOT_SEED = 0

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
    return float(v)  # also "inf"


def rows_of(records: list) -> dict:
    """Test rows of the records of one (task, model), seeds stacked.

    Arrays ``rep, fold, unit, recording, target, level, score`` and, for a detector, ``flag_<a>`` (flagged
    at the deployed threshold of target rate ``a``), ``oracle`` (flagged at the 1 % threshold read off the
    fold's own test healthy scores) and ``calibration`` ``{(rep, fold): (units, scores)}`` of the healthy
    calibration recordings when every record holds them (else None: thresholds held fixed).
    """
    for i, r in enumerate(records):
        _check_record(r, f"record {i}")
    cols = defaultdict(list)
    kind = records[0]["kind"]
    calibration = {}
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
            for f in r["folds"]:
                cal = f.get("calibration")
                if cal is None:
                    calibration = None
                elif calibration is not None:
                    calibration[(int(r["seed"]), int(f["fold"]))] = (np.asarray(cal["unit"], dtype=int),
                                                                     np.asarray(cal["score"], dtype=float))
    rows = {k: np.concatenate(v) for k, v in cols.items()}
    if not np.all(np.isfinite(rows["score"])):
        raise ValueError(f"records of {records[0]['task']}/{records[0]['model']} hold non-finite predictions")
    rows["calibration"] = calibration if kind == "detect" else None
    return rows


def statistics_of(rows: dict, kind: str, units, reference_thickness_mm: float = math.nan) -> dict:
    """``{score: statistic(C, W=None)}`` of the rows (see :func:`rows_of`) for unit-count matrices over ``units``."""
    _, col = metrics.unit_columns(rows["unit"], units)
    n = len(units)
    rep = rows["rep"]
    if kind == "detect":
        y = rows["target"].astype(bool)
        f1, f5 = rows[f"flag_{metrics.TARGET_FPRS[0]}"], rows[f"flag_{metrics.TARGET_FPRS[1]}"]
        # a fold of one unit has no pairs of two gearboxes: then pairs are formed across the folds (pooled)
        per_fold = {(r, f): set() for r, f in zip(rep.tolist(), rows["fold"].tolist(), strict=True)}
        for r, f, u in zip(rep.tolist(), rows["fold"].tolist(), rows["unit"].tolist(), strict=True):
            per_fold[(r, f)].add(u)
        pooled = min(len(v) for v in per_fold.values()) < 2
        out = {"auroc": metrics.BetweenUnitAUROC(y, rows["score"], rows["fold"], col, n, rep, pooled=pooled),
               "tpr_1pct": metrics.weighted_rate(f1, y, col, n, rep),
               "fpr_1pct": metrics.weighted_rate(f1, ~y, col, n, rep),
               "tpr_5pct": metrics.weighted_rate(f5, y, col, n, rep),
               "fpr_5pct": metrics.weighted_rate(f5, ~y, col, n, rep),
               "earliest_cl_1pct": metrics.weighted_earliest(f1, y, rows["level"], col, n),
               "oracle_tpr_at_1pct_fpr": metrics.weighted_rate(rows["oracle"], y, col, n, rep),
               "auroc_all_pairs": metrics.StratifiedAUROC(y, rows["score"], rows["fold"], col, n, rep)}
        cal = rows.get("calibration")
        if cal:
            ccal = {k: (metrics.unit_columns(u, units)[1], s) for k, (u, s) in cal.items()}
            for a, name in zip(metrics.TARGET_FPRS, ("1pct", "5pct"), strict=True):
                out[f"tpr_{name}"] = metrics.DeployedRate(rows["score"], y, rows["fold"], col, n, ccal, a, rep)
                out[f"fpr_{name}"] = metrics.DeployedRate(rows["score"], ~y, rows["fold"], col, n, ccal, a, rep,
                                                          healthy=True)
        return out
    mae = metrics.weighted_mae(rows["target"], rows["score"], col, n, rep)
    return {"mae_mm": mae, "mae_cl_points": lambda C, W=None: 100.0 * mae(C, W) / reference_thickness_mm}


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
    p_best: float = math.nan
    per_rep: tuple = ()  # (point (1, reps), replicates (resamples, reps)) of the main score
    n_calibration: tuple = ()  # (min, max) healthy calibration recordings of a fold


@dataclass
class TaskResult:
    """One task of the leaderboard: its protocol, sizes, models (best first) and controlled verdicts."""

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
    paired: list = field(default_factory=list)  # against the best, see _paired
    margin: float = math.nan  # equivalence margin δ of the main score
    crit: float = math.nan  # critical value of the simultaneous band (units' df)
    crit_max: float = math.nan  # largest per-pair critical value (refit component: Satterthwaite df)
    pairs: dict = field(default_factory=dict)  # (a, b) -> verdict of a against b, every pair
    bands: dict = field(default_factory=dict)  # (a, b) -> (difference a − b, low, high), simultaneous
    refit_variance: bool = False  # repetitions resampled
    calibration_resampled: bool = False
    dataset_seed: int | None = None

    @property
    def n_text(self) -> str:
        """Test-set size as text: "<units> units / <recordings> rec."."""
        return f"{self.n_units} units / {self.n_recordings} rec."


@dataclass
class Board:
    """The whole leaderboard: tasks, cross-dataset comparisons, bootstrap resamples and notes."""

    tasks: dict  # name -> TaskResult
    cross: dict  # task name -> dict (see _cross)
    n_boot: int
    notes: list = field(default_factory=list)

    @property
    def ranks(self) -> dict:
        """Former name of :attr:`cross`."""
        return self.cross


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


def sign_of(main: str) -> int:
    """+1 where a larger main score is better, −1 where smaller is."""
    return 1 if HIGHER_IS_BETTER.get(main, True) else -1


def analyse(records: list, n_boot: int | None = None, notes: list | None = None) -> Board:
    """Analyse the records of one run (see the module docstring); raises ValueError on mixed records.

    ``n_boot``: bootstrap resamples (None: the settings table's default).
    """
    n_boot = T.default("n_boot") if n_boot is None else n_boot
    if not records:
        raise ValueError("no result records to analyse")
    per_task_ds = defaultdict(set)
    for i, r in enumerate(records):
        _check_record(r, f"record {i}")
        per_task_ds[r["task"]].add(r["dataset"])
    by_task = defaultdict(lambda: defaultdict(list))
    for r in records:
        name = r["task"] if len(per_task_ds[r["task"]]) == 1 else f"{r['task']}@{r['dataset']}"
        by_task[name][r["model"]].append(r)
    tasks = {name: _analyse_task(name, by_model, n_boot) for name, by_model in sorted(by_task.items())}
    board = Board(tasks, {}, n_boot, list(notes or []))
    board.cross = _cross(board, per_task_ds)
    return board


def _analyse_task(task: str, by_model: dict, n_boot: int) -> TaskResult:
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
    all_seeds = sorted({r["seed"] for recs in by_model.values() for r in recs})
    n_reps = len(all_seeds)
    boot = metrics.UnitBootstrap(units, n_boot=n_boot, seed=BOOT_SEED)
    main = first["main_score"]
    tr = TaskResult(task, first["kind"], first["task_version"], main, first["dataset"], first["dataset_digest"],
                    first["protocol"], all_seeds, int(units.size),
                    int(max(np.unique(rows["recording"]).size for rows in built.values())),
                    int(max(len(r["folds"]) for recs in by_model.values() for r in recs)),
                    margin=verdicts.MARGINS.get(main, math.nan), refit_variance=n_reps > 1,
                    dataset_seed=first.get("dataset_seed"))
    tr.calibration_resampled = first["kind"] == "detect" and all(rows["calibration"] for rows in built.values())
    ones = np.ones((1, units.size))
    for model, rows in built.items():
        recs = by_model[model]
        if sorted(r["seed"] for r in recs) != all_seeds:
            raise ValueError(f"task {task}, model {model}: seeds {sorted(r['seed'] for r in recs)}, the task's other "
                             f"models have {all_seeds}; every model needs every repetition")
        rows["rep"] = np.searchsorted(all_seeds, rows["rep"])
        stats = statistics_of(rows, first["kind"], boot.units, _float(recs[0].get("reference_thickness_mm")))
        scores, main_reps = {}, None
        for name, fn in stats.items():
            if name.startswith("earliest"):  # discrete, repetitions pooled: percentile interval
                point, reps = boot.replicates(fn)
                lo, hi = metrics.interval(reps, method="inverted_cdf")
            else:  # unit bootstrap (or linearised deployed rate) + refit component (gearbench.bench.refit)
                point, lo, hi, _, reps = refit.score_interval(fn, boot.counts, n_reps)
            if name not in WITH_INTERVAL:
                lo = hi = math.nan
            scores[name] = (point, lo, hi)
            if name == main:
                main_reps = reps
        order = np.lexsort((rows["recording"], rows["rep"]))
        ncal = [f.get("n_calibration_healthy") for r in recs for f in r["folds"] if "n_calibration_healthy" in f]
        tr.models.append(ModelResult(
            model, scores, main_reps, (rows["rep"][order].tobytes(), rows["recording"][order].tobytes()),
            sorted(r["seed"] for r in recs),
            float(np.mean([sum(f["fit_time_s"] + f["predict_time_s"] for f in r["folds"]) for r in recs])),
            _tuned(recs), any(r.get("transductive") for r in recs), recs[0].get("calibration", "val"),
            per_rep=(verdicts.per_repetition(stats[main], ones, n_reps),
                     verdicts.per_repetition(stats[main], boot.counts, n_reps)),
            n_calibration=(min(ncal), max(ncal)) if ncal else ()))
    s = sign_of(main)
    tr.models.sort(key=lambda m: (-s * m.scores[main][0] if math.isfinite(m.scores[main][0]) else math.inf, m.model))
    _controlled(tr)
    return tr


def _controlled(tr: TaskResult) -> None:
    """The family's simultaneous band, every pairwise verdict, P(best) and the table against the best."""
    groups = defaultdict(list)  # only models scored on the same rows are paired
    for m in tr.models:
        groups[m.rows_key].append(m)
    s = sign_of(tr.main)
    best = tr.models[0]
    tr.paired = []
    for members in groups.values():
        names = [m.model for m in members]
        res = verdicts.claims(names, [m.scores[tr.main][0] for m in members],
                              np.column_stack([m.replicates for m in members]), s, tr.margin,
                              df=max(tr.n_units - 1, 1),
                              rep_points=np.column_stack([m.per_rep[0][0] for m in members]), seed=BOOT_SEED)
        tr.pairs.update(res["pairs"])
        band = res["band"]
        for i, a in enumerate(names):
            for j, b in enumerate(names):
                if i != j:
                    tr.bands[(a, b)] = (float(band.diff[i, j]), float(band.low[i, j]), float(band.high[i, j]))
        for m in members:
            m.p_best = res["p_best"][m.model] if best.rows_key == m.rows_key else math.nan
        if best.rows_key == members[0].rows_key:
            tr.crit = res["band"].crit
            cp = res["band"].crit_pair
            tr.crit_max = float(np.nanmax(cp)) if cp is not None and cp.size > 1 else tr.crit
            i = names.index(best.model)
            for j, m in enumerate(members):
                if m is best:
                    continue
                band = res["band"]
                tr.paired.append({"model": m.model, "best": best.model, "diff": float(band.diff[j, i]),
                                  "low": float(band.low[j, i]), "high": float(band.high[j, i]),
                                  "side": res["pairs"][(m.model, best.model)]})
    for m in tr.models:
        if m.rows_key != best.rows_key:
            tr.paired.append({"model": m.model, "best": best.model, "diff": math.nan, "low": math.nan,
                              "high": math.nan, "side": "unpaired"})
    order = {m.model: i for i, m in enumerate(tr.models)}
    tr.paired.sort(key=lambda p: order[p["model"]])
    labels = {"worse": f"beaten by {best.model}", "better": "beats the best",
              "equivalent": f"equivalent to the best within ±{tr.margin:g}", "inconclusive": "inconclusive",
              "unpaired": "not paired (different test recordings)"}
    for p in tr.paired:
        p["verdict"] = labels[p["side"]]


def paired_difference(tr: TaskResult, m: ModelResult, ref: ModelResult, alpha: float = 0.05) -> dict:
    """Main score of ``m`` minus that of ``ref`` on the same resamples, with its *marginal* percentile interval.

    A single planned comparison (not family-wise controlled): ``side`` "better" / "worse" where the
    interval excludes 0, "equivalent" where it lies within ±δ, else "inconclusive"; "unpaired" when the
    two were scored on different test recordings.
    """
    if m.rows_key != ref.rows_key:
        return {"diff": math.nan, "low": math.nan, "high": math.nan, "side": "unpaired"}
    lo, hi = metrics.interval(m.replicates - ref.replicates, alpha)
    side = verdicts.verdict(lo, hi, sign_of(tr.main), tr.margin)
    return {"diff": m.scores[tr.main][0] - ref.scores[tr.main][0], "low": lo, "high": hi, "side": side}


def _cross(board: Board, per_task_ds: dict) -> dict:
    """Per task name on several datasets: probability of improvement over the independent ones."""
    out = {}
    for task, names in sorted(per_task_ds.items()):
        trs = [board.tasks[task if len(names) == 1 else f"{task}@{d}"] for d in sorted(names)]
        entry = {"task": task, "datasets": sorted(names), "main": trs[0].main, "table": {}, "note": ""}
        if len(trs) == 1:
            entry["note"] = (f"one dataset ({trs[0].dataset}): no cross-dataset claim (the tasks of one dataset share "
                             "its units, so they are not independent blocks)")
            out[task] = entry
            continue
        seeds = {tr.dataset: tr.dataset_seed for tr in trs}
        if any(v is None for v in seeds.values()):
            entry["note"] = ("the records do not name their datasets' seeds: independence unknown, "
                             "no cross-dataset claim")
            out[task] = entry
            continue
        keep, note = verdicts.independent_blocks(seeds)
        entry["datasets"], entry["note"] = keep, note
        blocks = [{m.model: m.per_rep for m in tr.models} for tr in trs if tr.dataset in keep]
        if len(blocks) >= 2:
            entry["table"] = verdicts.improvement_table(blocks, sign_of(trs[0].main))
        out[task] = entry
    return out
