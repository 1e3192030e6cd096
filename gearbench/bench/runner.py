"""Runner: build or reuse datasets, featurise, fit and score every model on every task and seed.

For each (task, model, seed) the runner goes through the folds of repetition ``seed`` of the task's
protocol (:mod:`gearbench.bench.tasks`).  In every fold:

1. **Hyper-parameters.**  Every combination of the model's grid (declared with
   :func:`gearbench.bench.models.register`, or ``param_grid`` in the config) is fitted on the training
   units and scored on the validation units by the task's main score; the best is kept (ties: the
   first in grid order).  No grid: fitted once.  ``fit`` also receives ``X_val, y_val`` when its
   signature names them (early stopping, an internal penalty): those come from *early-stopping units*,
   a quarter of the training units (at least one) held out of that model's training set, never from
   the validation units, so no validation unit is used twice (early stopping and thresholds come from
   different units).  ``fit`` receives ``X_target`` (the unlabelled test inputs) when it names that
   (the record then says ``"transductive": true``).
2. **Deployed thresholds** (detectors): for each target false-alarm rate (1 %, 5 %) the threshold is the
   quantile of the chosen model's scores on *healthy calibration recordings* — those of the validation
   units, which the model did not see (a learned model's in-sample training scores are optimistic and
   its deployed FPR would overshoot), plus those of the training units for a detector registered with
   ``calibration="train+val"`` (a fixed indicator, whose training scores are honest).  Test recordings
   never enter: the test scores are only compared with the thresholds afterwards.  The calibration
   scores and their units are stored in the record, so the leaderboard can re-set the thresholds in
   every bootstrap resample (calibration error inside the realised-FPR interval).
3. **Test**: scores of the test recordings; flags at the deployed thresholds.

On a monitoring task (``own_baseline``) a model whose ``fit`` / ``decision_function`` name
``X_baseline`` receives, aligned with its inputs, each row's own gearbox baseline
(:func:`own_baselines`: the mean input of the commissioning recordings of the row's unit, speed and
load; :meth:`gearbench.bench.tasks.Task.commissioning`).

A record holds, per fold, the train / validation / test units, every grid combination with its
validation score, the chosen parameters, the thresholds and timings, and the test recordings with
their fold, unit, label, crack level and score (so the leaderboard can bootstrap over units across
folds and seeds).  It is keyed by everything that determines it (:func:`key_fields`: dataset hash and
digest, task version and protocol, features version, input, model name, import path, canonical params
and grid, calibration, package version, seed): ``<results>/<task>/<model>/seed<k>-<key>.json``,
written atomically; a record with the same key is reused (an interrupted run resumes), a changed
parameter makes a new key and is recomputed; the key includes the model's implementation (module,
qualified name, SHA-256 of its source file), so another implementation under the same name never reuses
a record.  A record carries the SHA-256 of its own content (``digest``: bit rot, truncation) and an
HMAC-SHA256 of it under the results folder's secret (``mac``, :mod:`gearbench._secret`), so an edited
record, even one resealed with :func:`seal`, is recomputed, never reused or shown.  Each run writes
``<results>/manifest.json`` naming its records (path, key, SHA-256); the leaderboard reads only those,
each checked for its digest, its keyed digest and the consistency of its units and labels
(:func:`check_record`).  A run takes its results folder (:mod:`gearbench.bench.results_folder`: only a
folder gearbench created or an empty one; one run at a time, the lock naming the other run).

Features: :func:`gearbench.bench.featurize.featurize`, computed once per dataset and cached; every
feature is a function of its own recording only, so the table cannot leak between splits.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import logging
import math
import os
import time
from pathlib import Path

import numpy as np

from .. import __version__
from .. import _validate as v
from .._io import write_json
from .._secret import keyed_digest, root_secret, same
from ..datasets import Dataset, build
from . import metrics, results_folder
from . import models as model_registry
from . import tasks as task_registry
from .config import BenchmarkConfig, load_config
from .featurize import FEATURES_VERSION, featurize

log = logging.getLogger(__name__)

#: layout version of a result record
RECORD_SCHEMA = 3
MANIFEST = "manifest.json"
#: how the validation units are used (part of every key: records of an earlier use are recomputed)
VALIDATION_USE = "grid and thresholds on the validation units; X_val from early-stopping units among the training units"
#: fraction of the training units held out as early-stopping units for a fit that takes X_val
EARLY_STOP_FRACTION = 0.25
TSA_POINTS = 512


def cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and of its finished child processes.

    CPU time of this process, every thread, plus that of its finished child processes (dataset
    workers): user + system, s.
    """
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


class ModelError(RuntimeError):
    """A user's (or a baseline's) model failed; the message names the model, task, seed and fold."""


def _clean(obj):
    """NaN → None, ±inf → "inf"/"-inf", numpy scalars → Python, recursively (strict JSON)."""
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if math.isnan(v):
            return None
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else v
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_clean(v) for v in obj]
    return obj


def canonical(obj) -> str:
    """Canonical JSON (sorted keys, no spaces): what a key is computed from."""
    return json.dumps(_clean(obj), sort_keys=True, separators=(",", ":"))


def record_key(fields: dict) -> str:
    """SHA-256 (hex) of the canonical JSON of the record fields that identify a result."""
    return hashlib.sha256(canonical(fields).encode()).hexdigest()


def seal(rec: dict, secret: bytes | None = None) -> dict:
    """The record (cleaned for strict JSON) with ``digest``: SHA-256 of its canonical JSON without it.

    With ``secret`` (the results folder's, :func:`gearbench._secret.root_secret`) also ``mac``: the
    HMAC-SHA256 of the same bytes, which nobody without the secret can recompute.
    """
    rec = _clean({k: v for k, v in rec.items() if k not in ("digest", "mac")})
    body = canonical(rec).encode()
    rec["digest"] = hashlib.sha256(body).hexdigest()
    if secret is not None:
        rec["mac"] = keyed_digest(secret, body)
    return rec


def is_sealed(rec, secret: bytes | None = None) -> bool:
    """Whether a record read back still matches its digest (and, given ``secret``, its keyed digest)."""
    if not isinstance(rec, dict) or "digest" not in rec:
        return False
    body = canonical({k: v for k, v in rec.items() if k not in ("digest", "mac")}).encode()
    if hashlib.sha256(body).hexdigest() != rec["digest"]:
        return False
    return secret is None or same(rec.get("mac"), keyed_digest(secret, body))


def model_folder(display: str) -> str:
    """Folder name of a model's results: its display name with ``:`` replaced by ``_``."""
    return display.replace(":", "_")


class Inputs:
    """The inputs of one dataset: the feature table, and the synchronous residuals when a model asks."""

    def __init__(self, ds: Dataset, features):
        self.ds = ds
        self.features = features
        self._tsa = None

    def get(self, kind: str):
        """The model input of ``kind``: the feature table, or the synchronous residuals (computed once)."""
        if kind == "features":
            return self.features
        if kind == "tsa":
            if self._tsa is None:
                from .signals_input import tsa_matrix

                self._tsa = tsa_matrix(self.ds, TSA_POINTS)
            return self._tsa
        raise ValueError(f"input_kind = {kind!r} is not one of ['features', 'tsa']")

    @staticmethod
    def describe(kind: str) -> dict:
        """Description of input ``kind`` stored in the record (its version or resolution)."""
        return {"kind": kind, "features_version": FEATURES_VERSION} if kind == "features" else \
            {"kind": kind, "points_per_rev": TSA_POINTS}


def _take(X, idx):
    return X.iloc[idx] if hasattr(X, "iloc") else X[idx]


def _dataset_digest(ds) -> str:
    return ds.digest


def key_fields(task, ds, entry, resolved, grid: dict, seed: int, input_kind: str) -> dict:
    """Everything that determines a record (its key is the SHA-256 of their canonical JSON)."""
    return {"schema": RECORD_SCHEMA, "dataset_hash": ds.spec.content_hash(), "dataset_digest": _dataset_digest(ds),
            **task.identity(), "features_version": FEATURES_VERSION, "input": Inputs.describe(input_kind),
            "model": entry.display, "model_name": entry.name, "import": entry.import_,
            "implementation": resolved.implementation, "params": entry.params, "param_grid": grid,
            "calibration": resolved.calibration,
            "target_fprs": list(metrics.TARGET_FPRS), "package_version": __version__, "seed": int(seed),
            "validation_use": VALIDATION_USE}


class _Context:
    """Names the model, task, seed and fold in every error a model raises."""

    def __init__(self, entry, task, seed):
        self.where = f"model {entry.display!r} on task {task.name!r} (v{task.version}), seed {seed}"
        self.fold = None
        self.params = None

    def call(self, what, fn, *args, **kw):
        try:
            return fn(*args, **kw)
        except Exception as exc:
            raise ModelError(self.message(f"raised {type(exc).__name__} in {what}: {exc}")) from exc

    def message(self, text: str) -> str:
        fold = "" if self.fold is None else f", fold {self.fold}"
        params = "" if not self.params else f", params {self.params}"
        return f"{self.where}{fold}{params}: {text}"


def _wants_baseline(method) -> bool:
    try:
        return "X_baseline" in inspect.signature(method).parameters
    except (TypeError, ValueError):
        return False


def own_baselines(task, meta, X):
    """Per row of ``X``: the mean input of the commissioning recordings of its (unit, speed, load)."""
    comm, group = task.commissioning(meta)
    n_groups = int(group.max()) + 1
    counts = np.bincount(group[comm], minlength=n_groups).astype(float)
    if hasattr(X, "iloc"):
        means = X.iloc[np.flatnonzero(comm)].groupby(group[comm]).mean()
        out = means.loc[group].set_axis(X.index)
        return out[X.columns]
    A = np.asarray(X, dtype=float)
    sums = np.zeros((n_groups, A.shape[1]))
    np.add.at(sums, group[comm], A[comm])
    return (sums / counts[:, None])[group].astype(A.dtype)


def _score(ctx, est, X, kind, X_base=None) -> np.ndarray:
    if kind == "depth":
        out = ctx.call("predict", est.predict, X)
    elif callable(getattr(est, "decision_function", None)):
        fn = est.decision_function
        kw = {"X_baseline": X_base} if X_base is not None and _wants_baseline(fn) else {}
        out = ctx.call("decision_function", fn, X, **kw)
    else:
        p = np.asarray(ctx.call("predict_proba", est.predict_proba, X), dtype=float)
        if p.ndim != 2 or p.shape[1] != 2:
            raise ModelError(ctx.message(f"predict_proba returned shape {p.shape}, expected (n, 2)"))
        out = p[:, 1]
    try:
        out = np.asarray(out, dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        raise ModelError(ctx.message(f"returned predictions that are not numbers: {exc}")) from exc
    n = X.shape[0]
    if out.shape != (n,):
        raise ModelError(ctx.message(f"returned {out.size} predictions for {n} recordings"))
    if not np.all(np.isfinite(out)):
        raise ModelError(ctx.message(f"returned {int(np.sum(~np.isfinite(out)))} non-finite predictions"))
    return out


def _fit_keywords(est) -> set:
    try:
        return set(inspect.signature(est.fit).parameters)
    except (TypeError, ValueError):
        return set()


def _val_score(task, y_val, s_val) -> float:
    if task.kind == "detect":
        return metrics.auroc(y_val, s_val)
    return metrics.mae(y_val, s_val)


def _better(task, new: float, old: float) -> bool:
    """Strictly better validation score (NaN is worse than anything; ties keep the earlier one)."""
    if math.isnan(new):
        return False
    if math.isnan(old):
        return True
    return new > old if task.kind == "detect" else new < old


def _input_kind(ctx, resolved, entry, kind: str, seed: int) -> str:
    """The input a model asks for ("features" or "tsa"), from an estimator built with its default params."""
    probe = model_registry.check_estimator_like(ctx.call("building the estimator", resolved.build, {}, seed),
                                                entry.display, kind)
    return getattr(probe, "input_kind", "features")


def early_stopping_split(task, units, seed: int, fold: int) -> tuple[np.ndarray, np.ndarray]:
    """(fitting units, early-stopping units) of a fold's training units: a seeded quarter (≥ 1) held out."""
    units = np.sort(np.asarray(units))
    n_es = max(1, round(EARLY_STOP_FRACTION * units.size))
    if units.size < 2:
        raise ValueError(f"task {task.name}: {units.size} training unit(s) cannot give early-stopping units")
    perm = np.random.default_rng([task.protocol_seed, seed, fold, 1]).permutation(units.size)
    return np.sort(units[perm[n_es:]]), np.sort(units[perm[:n_es]])


def run_one(task, ds: Dataset, inputs, entry, seed: int, out: Path, benchmark: str = "") -> dict | None:
    """Fit and score one model on every fold of repetition ``seed`` of one task.

    Writes and returns the record (``None`` when the model does not serve the task's kind).
    """
    if not isinstance(inputs, Inputs):
        inputs = Inputs(ds, inputs)
    resolved = model_registry.resolve(entry.name, entry.params, entry.import_)
    if task.kind not in resolved.kinds:
        return None
    seed = task.check_seed(seed)
    grid = resolved.param_grid if entry.param_grid is None else model_registry.check_grid(entry.display,
                                                                                         entry.param_grid)
    grid = {k: v for k, v in grid.items() if k not in entry.params}  # a fixed param is not tuned
    ctx = _Context(entry, task, seed)
    input_kind = _input_kind(ctx, resolved, entry, task.kind, seed)
    fields = key_fields(task, ds, entry, resolved, grid, seed, input_kind)
    key = record_key(fields)
    path = Path(out) / task.name / model_folder(entry.display) / f"seed{seed}-{key[:16]}.json"
    secret = root_secret(out)
    if path.exists():
        try:
            rec = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            log.warning("unreadable record %s (%s): recomputed", path, exc)
        else:
            if isinstance(rec, dict) and rec.get("key") == key and is_sealed(rec, secret):
                rec["reused"] = True  # in memory only: the record on disk is unchanged
                return rec
            log.warning("record %s does not match its key, digest or keyed digest (edited, or from another "
                        "results folder): recomputed", path)
    t_start, cpu_start = time.perf_counter(), time.process_time()
    X = inputs.get(input_kind)
    meta = ds.meta
    if len(meta) != X.shape[0]:
        raise ValueError(f"dataset {ds.spec.name}: {X.shape[0]} input rows for {len(meta)} recordings")
    B = own_baselines(task, meta, X) if task.own_baseline else None
    combos = model_registry.grid_combinations(grid)
    transductive = False
    folds, parts = [], []
    for f, sp in enumerate(task.splits(meta, seed)):
        ctx.fold = f
        X_tr, X_va, X_te = (_take(X, sp[k]) for k in ("train", "val", "test"))
        B_tr, B_va, B_te = (None, None, None) if B is None else (_take(B, sp[k]) for k in ("train", "val", "test"))
        y_tr, y_va = task.target(meta, sp["train"]), task.target(meta, sp["val"])
        candidates, best = [], None
        fit_units, es_units = early_stopping_split(task, sp["units"]["train"], seed, f)
        in_fit = np.isin(meta["unit"].to_numpy()[sp["train"]], fit_units)
        X_fit, y_fit = _take(X_tr, np.flatnonzero(in_fit)), y_tr[in_fit]
        X_es, y_es = _take(X_tr, np.flatnonzero(~in_fit)), y_tr[~in_fit]
        uses_es = False
        t0 = time.perf_counter()
        for params in combos:
            ctx.params = params
            est = model_registry.check_estimator_like(ctx.call("building the estimator", resolved.build, params,
                                                               seed), entry.display, task.kind)
            names = _fit_keywords(est)
            kw = {}
            X_in, y_in = X_tr, y_tr
            if {"X_val", "y_val"} <= names:
                kw.update(X_val=X_es, y_val=y_es)
                X_in, y_in, uses_es = X_fit, y_fit, True
            if "X_target" in names:
                kw["X_target"] = X_te
                transductive = True
            if "X_baseline" in names and B_tr is not None:
                if uses_es:
                    raise ModelError(ctx.message("a fit taking both X_val and X_baseline is not supported"))
                kw["X_baseline"] = B_tr
            ctx.call("fit", est.fit, X_in, y_in, **kw)
            s_va = _score(ctx, est, X_va, task.kind, B_va)
            v = _val_score(task, y_va, s_va)
            candidates.append({"params": params, "val_score": v})
            if best is None or _better(task, v, best[2]):
                best = (est, params, v, s_va)
        t_fit = time.perf_counter() - t0
        est, params, v_best, s_va = best
        ctx.params = params
        t0 = time.perf_counter()
        s_te = _score(ctx, est, X_te, task.kind, B_te)
        fold = {"fold": f, **{f"{k}_units": sp["units"][k].tolist() for k in ("train", "val", "test")},
                **{f"n_{k}": int(sp[k].size) for k in ("train", "val", "test")},
                "candidates": candidates, "chosen_params": params, "val_score": v_best,
                "early_stop_units": es_units.tolist() if uses_es else []}
        if task.kind == "detect":
            unit = meta["unit"].to_numpy()
            cal, cal_units = s_va[y_va == 0], unit[sp["val"]][y_va == 0]
            if resolved.calibration == "train+val":
                cal = np.concatenate([cal, _score(ctx, est, X_tr, task.kind, B_tr)[y_tr == 0]])
                cal_units = np.concatenate([cal_units, unit[sp["train"]][y_tr == 0]])
            fold["thresholds"] = {str(a): metrics.threshold_at_fpr(cal, a) for a in metrics.TARGET_FPRS}
            fold["n_calibration_healthy"] = int(cal.size)
            fold["calibration"] = {"unit": cal_units.astype(int).tolist(), "score": cal.tolist()}
        fold["fit_time_s"] = t_fit
        fold["predict_time_s"] = time.perf_counter() - t0
        folds.append(fold)
        parts.append((f, sp["test"], s_te))
    test_rows = np.concatenate([p[1] for p in parts])
    test = meta.iloc[test_rows]
    arrays = {"recording": test["recording"].astype(int).to_numpy(), "unit": test["unit"].astype(int).to_numpy(),
              "fold": np.concatenate([np.full(p[1].size, p[0]) for p in parts]),
              "target": task.target(meta, test_rows), "level": test["crack_level_pct"].astype(float).to_numpy(),
              "score": np.concatenate([p[2] for p in parts])}
    rec = {"schema": RECORD_SCHEMA, "key": key, "key_fields": fields, "benchmark": benchmark, **task.identity(),
           "model": entry.display, "model_name": entry.name, "model_params": entry.params, "import": entry.import_,
           "seed": seed, "repetition": seed, "dataset": ds.spec.name, "dataset_seed": int(ds.spec.seed),
           "dataset_hash": fields["dataset_hash"],
           "dataset_digest": fields["dataset_digest"], "package_version": __version__,
           "features_version": FEATURES_VERSION, "input_kind": input_kind, "transductive": transductive,
           "calibration": resolved.calibration, "param_grid": grid, "target_fprs": list(metrics.TARGET_FPRS),
           "reference_thickness_mm": 1e3 * _ref_thickness(ds), "folds": folds,
           "test": {k: v.tolist() for k, v in arrays.items()}}
    from .analysis import point_scores

    rec["scores"] = point_scores([rec])
    rec["wall_time_s"] = time.perf_counter() - t_start
    rec["cpu_time_s"] = time.process_time() - cpu_start  # all threads of the process: robust to other load
    rec["created"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    rec = seal(rec, secret)
    write_json(path, rec, separators=(",", ":"), allow_nan=False)
    return rec


def _ref_thickness(ds: Dataset) -> float:
    from ..presets import get

    return get(ds.spec.preset).crack_reference_thickness


def config_digest(cfg: BenchmarkConfig) -> str:
    """SHA-256 (hex) of the canonical JSON of the validated config."""
    return hashlib.sha256(canonical(cfg.model_dump(mode="json", by_alias=True)).encode()).hexdigest()


def run(config, *, progress: bool = True, scheduler: str | None = None, workers: int | None = None,
        jobs: int = 1, allow_import: bool = False, client=None) -> dict:
    """Run a benchmark config; write and return the run manifest.

    Run a benchmark config (path or :class:`BenchmarkConfig`); write and return the run manifest (the
    records themselves: :func:`load_results`, so that a large run does not hold them all in memory).

    The manifest (``<results>/manifest.json``) names the config, its digest, every record (path, key,
    SHA-256) and the timings: ``build_s`` (datasets and features), ``run_s`` (fitting and scoring), wall
    clock and CPU (``*_cpu_s``: every thread of the process and its dataset workers, so other jobs on the
    machine barely change it), with how many records were ``computed`` and how many ``reused`` from earlier runs.

    ``workers``: worker processes building datasets (None: this process, its kernel threaded over all
    cores).  ``jobs``: processes fitting models, one (task, model, seed) each at a time, every one limited
    to one BLAS/OpenMP/torch thread (1: in this process, threads as the libraries choose).  Records do not
    depend on either: seeds are explicit.  ``allow_import``: see :func:`gearbench.bench.config.load_config`
    (for a config given as a path).  The results folder is taken and locked for the run
    (:mod:`gearbench.bench.results_folder`).

    ``scheduler`` (address of a Dask distributed scheduler) or ``client`` (a ``distributed.Client``):
    datasets are built and every (task, model, seed) is fitted on that cluster, one thread per job
    (:mod:`gearbench.bench.distributed`; ``jobs`` must then stay 1); the records are those of a local run.
    """
    jobs = v.integer("jobs", jobs, lo=1, hi=v.MAX_PROCESSES)  # refused before any work
    if workers is not None:
        workers = v.integer("workers", workers, lo=1, hi=v.MAX_PROCESSES)
    cfg = config if isinstance(config, BenchmarkConfig) else load_config(config, allow_import=allow_import)
    with results_folder.lock(cfg.results_dir, cfg.benchmark.name, "benchmark.results"):
        results_folder.claim(cfg.results_dir, [MANIFEST], "benchmark.results")
        return _run(cfg, progress, scheduler, workers, jobs, client)


def _run(cfg, progress, scheduler, workers, jobs, client=None) -> dict:
    from tqdm import tqdm

    dask = scheduler is not None or client is not None
    if dask and jobs != 1:
        raise ValueError(f"jobs = {jobs} with a Dask scheduler: the cluster's workers set the parallelism; "
                         "leave jobs at 1")
    bench = cfg.benchmark
    out = cfg.results_dir
    t0, c0 = time.perf_counter(), cpu_seconds()
    opened = {}
    for t in cfg.tasks:
        if t.dataset not in opened:
            spec = cfg.datasets[t.dataset]
            folder = build(spec, cfg.datasets_dir, progress=progress, scheduler=scheduler, workers=workers,
                           client=client)
            ds = Dataset.open(folder)
            opened[t.dataset] = (ds, Inputs(ds, featurize(ds, progress=progress)))
    t_build, c_build = time.perf_counter() - t0, cpu_seconds() - c0
    t0, c0 = time.perf_counter(), cpu_seconds()
    listed, reused = [], 0
    runs = [(t, m, s) for t in cfg.tasks for m in cfg.models for s in bench.seeds
            if m.tasks is None or t.name in m.tasks]
    if dask:
        from .distributed import run_dask

        results = run_dask(runs, _shared_inputs(runs, opened), out, bench.name, scheduler=scheduler, client=client,
                           progress=progress)
    elif jobs == 1:
        results = (run_one(task_registry.get(t.name), *opened[t.dataset], m, s, out, benchmark=bench.name)
                   for t, m, s in tqdm(runs, desc=f"run {bench.name}", disable=not progress))
    else:
        results = _run_parallel(runs, opened, out, bench.name, jobs, progress)
    for (t, m, s), rec in zip(runs, results, strict=True):
        if rec:
            reused += bool(rec.pop("reused", False))
            rel = Path(t.name) / model_folder(m.display) / f"seed{s}-{rec['key'][:16]}.json"
            listed.append({"path": rel.as_posix(), "key": rec["key"], "sha256": _file_sha256(out / rel),
                           "task": t.name, "model": m.display, "seed": s})
    t_run, c_run = time.perf_counter() - t0, cpu_seconds() - c0
    manifest = {"benchmark": bench.name, "config_digest": config_digest(cfg), "package_version": __version__,
                "n_boot": bench.n_boot, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "timings": {"build_s": t_build, "run_s": t_run, "build_cpu_s": c_build, "run_cpu_s": c_run},
                "computed": len(listed) - reused, "reused": reused,
                "records": listed}
    write_json(out / MANIFEST, manifest, indent=1)
    return manifest


_WORKER_INPUTS: dict = {}


def _worker_init(folders: dict, parent_pid: int | None = None) -> None:
    """Initialise a job process: one thread per numerical library, then every dataset and its feature table.

    Two cores, two jobs: no oversubscription.  The feature tables are read from their caches.  With
    ``parent_pid`` the job process exits when that process does (a killed run leaves no fitting behind).
    """
    if parent_pid is not None:
        from ..datasets.builder import _die_with_parent

        _die_with_parent(parent_pid, ignore_sigint=False)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"  # read by torch and by libraries not yet loaded
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    logging.basicConfig(level=logging.WARNING)
    for name, folder in folders.items():
        ds = Dataset.open(folder)
        _WORKER_INPUTS[name] = (ds, Inputs(ds, featurize(ds, progress=False)))


def _worker_job(task_name: str, dataset: str, entry, seed: int, out: Path, benchmark: str):
    ds, inputs = _WORKER_INPUTS[dataset]
    rec = run_one(task_registry.get(task_name), ds, inputs, entry, seed, out, benchmark=benchmark)
    return None if rec is None else {"key": rec["key"], "reused": bool(rec.get("reused", False))}


def _shared_inputs(runs, opened) -> dict:
    """Cache the inputs other processes will read (synchronous residuals); dataset name -> folder.

    Synchronous residuals (shared by several models) are cached by this process first, so the jobs
    only read them.
    """
    probed = set()
    for t, m, s in runs:
        task = task_registry.get(t.name)
        resolved = model_registry.resolve(m.name, m.params, m.import_)
        if (t.dataset, m.name) in probed or task.kind not in resolved.kinds:  # run_one skips those
            continue
        probed.add((t.dataset, m.name))
        kind = _input_kind(_Context(m, task, s), resolved, m, task.kind, s)
        if kind != "features":
            opened[t.dataset][1].get(kind)
    return {name: str(ds.folder) for name, (ds, _inputs) in opened.items()}


def _run_parallel(runs, opened, out, benchmark, n, progress):
    """``run_one`` of every (task, model, seed) in ``n`` spawned processes; results in the order of ``runs``."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from tqdm import tqdm

    folders = _shared_inputs(runs, opened)
    with ProcessPoolExecutor(max_workers=min(n, len(runs)) or 1, mp_context=mp.get_context("spawn"),
                             initializer=_worker_init, initargs=(folders, os.getpid())) as ex:
        futures = [ex.submit(_worker_job, t.name, t.dataset, m, s, out, benchmark) for t, m, s in runs]
        with tqdm(total=len(futures), desc=f"run {benchmark} ({n} jobs)", disable=not progress) as bar:
            for _f in as_completed(futures):
                bar.update()
        return [f.result() for f in futures]


def check_record(rec: dict, where) -> None:
    """Refuse a record whose test rows disagree with its folds (units, folds, labels); ``ValueError`` naming it."""
    test, folds = rec.get("test"), rec.get("folds")
    if not isinstance(test, dict) or not isinstance(folds, list) or not folds:
        raise ValueError(f"{where}: record without test rows or folds; delete it and rerun the config")
    cols = ("recording", "unit", "fold", "target", "level", "score")
    lengths = {k: len(test.get(k) or []) for k in cols}
    if len(set(lengths.values())) != 1 or not lengths["unit"]:
        raise ValueError(f"{where}: test columns of different lengths {lengths}; delete it and rerun the config")
    units = {f.get("fold"): set(f.get("test_units") or []) for f in folds if isinstance(f, dict)}
    seen = {}
    for u, f in zip(test["unit"], test["fold"], strict=True):
        if f not in units or u not in units[f]:
            raise ValueError(f"{where}: a test row of unit {u!r} in fold {f!r} is not among that fold's test units "
                             f"{sorted(units.get(f, []))}; the record is inconsistent: delete it and rerun the config")
        seen.setdefault(f, set()).add(u)
    for f, us in units.items():
        if seen.get(f, set()) != us:
            raise ValueError(f"{where}: fold {f!r} lists test units {sorted(us)} but its test rows hold "
                             f"{sorted(seen.get(f, set()))}; delete it and rerun the config")
    if rec.get("kind") == "detect" and any(t not in (0, 1) for t in test["target"]):
        raise ValueError(f"{where}: detection targets must be 0 or 1; delete it and rerun the config")


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_results(folder) -> tuple[list, dict]:
    """The records named by ``<folder>/manifest.json`` and the manifest (with ``notes``: what was left out).

    Raises ValueError when there is no manifest, or a listed record is missing, unreadable, or does not
    match its key and the SHA-256 the manifest recorded (changed after the run).  Records in the folder
    that the manifest does not name (other configs, older runs) are counted in ``manifest["notes"]``
    and not read.
    """
    folder = Path(folder)
    mpath = folder / MANIFEST
    if not mpath.is_file():
        raise ValueError(f"results = {str(folder)!r} holds no run manifest ({MANIFEST}): "
                         "run `gearbench run CONFIG` to write one")
    from .._untrusted import load_json

    manifest = load_json(mpath, "run manifest")
    if not isinstance(manifest, dict) or not isinstance(manifest.get("records"), list):
        raise ValueError(f"{mpath}: not a run manifest (a JSON object with a 'records' list); rerun the config "
                         "to write one")
    listed = manifest["records"]
    for i, item in enumerate(listed):
        bad = [k for k in ("path", "key", "sha256") if not (isinstance(item, dict) and isinstance(item.get(k), str))]
        if bad:
            raise ValueError(f"{mpath}: records[{i}] = {str(item)[:80]!r} lacks {bad} (text); the manifest is "
                             "damaged: rerun the config to rewrite it")
    secret = root_secret(folder, create=False)
    if listed and secret is None:
        raise ValueError(f"{folder}: holds no {'.gearbench-secret'} file, so its records cannot be verified "
                         "(copied from elsewhere, or the secret was deleted); rerun the config to recompute them")
    records = []
    for item in listed:
        p = folder / item["path"]
        if folder.resolve() not in p.resolve().parents:
            raise ValueError(f"{mpath}: record path {item['path']!r} points outside {folder}")
        try:
            raw = p.read_bytes()
            rec = json.loads(raw)
        except (OSError, ValueError) as exc:
            raise ValueError(f"{p}: record named by the manifest is missing or unreadable ({exc}); "
                             "rerun the config to recompute it") from exc
        if (not isinstance(rec, dict) or rec.get("key") != item["key"] or rec.get("schema") != RECORD_SCHEMA
                or hashlib.sha256(raw).hexdigest() != item.get("sha256") or not is_sealed(rec)):
            raise ValueError(f"{p}: record does not match its key and digest in {mpath} (changed after the "
                             "run); delete it and rerun the config to recompute it")
        if not is_sealed(rec, secret):
            raise ValueError(f"{p}: record does not match its keyed digest (edited and resealed, or brought "
                             f"from another results folder); delete it and rerun the config to recompute it")
        check_record(rec, p)
        records.append(rec)
    named = {(folder / i["path"]).resolve() for i in listed}
    others = [p for p in folder.rglob("seed*.json") if p.resolve() not in named]
    notes = []
    if others:
        notes.append(f"{len(others)} result record(s) in {folder} belong to other configs or older runs "
                     f"and are not shown (this leaderboard is config {manifest.get('benchmark')!r}, "
                     f"digest {str(manifest.get('config_digest'))[:12]})")
    manifest["notes"] = notes
    return records, manifest
