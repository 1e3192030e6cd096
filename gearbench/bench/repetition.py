"""One repetition of one task for one model: the folds, the grid, the thresholds, the own baseline.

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
folds and seeds); its key and seal: :mod:`gearbench.bench.records`.
"""

from __future__ import annotations

import inspect
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

from .. import __version__
from .._io import write_json
from .._secret import root_secret
from ..datasets import Dataset
from . import metrics
from . import models as model_registry
from .featurize import FEATURES_VERSION
from .records import (
    RECORD_SCHEMA,
    TSA_POINTS,
    describe_input,
    is_sealed,
    key_fields,
    model_folder,
    record_key,
    seal,
)

log = logging.getLogger(__name__)

#: fraction of the training units held out as early-stopping units for a fit that takes X_val
EARLY_STOP_FRACTION = 0.25


class ModelError(RuntimeError):
    """A user's (or a baseline's) model failed; the message names the model, task, seed and fold."""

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

    describe = staticmethod(describe_input)

def _take(X, idx):
    return X.iloc[idx] if hasattr(X, "iloc") else X[idx]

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
