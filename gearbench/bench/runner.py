"""Runner: build or reuse datasets, featurise, fit and score every model on every task and seed.

Every (task, model, seed) is one repetition of the task's protocol (:mod:`gearbench.bench.tasks`),
fitted and scored by :func:`gearbench.bench.repetition.run_one`: per fold the grid on the validation
units, the deployed thresholds from healthy calibration recordings, the test scores, and on a
monitoring task each row's own gearbox baseline (:func:`gearbench.bench.repetition.own_baselines`).
Its result record is keyed and sealed as :mod:`gearbench.bench.records` says, so an interrupted run
resumes and an edited record is recomputed.  A run takes its results folder
(:mod:`gearbench.bench.results_folder`: only a folder gearbench created or an empty one; one run at a
time, the lock naming the other run) and writes ``<results>/manifest.json`` naming its records.

Features: :func:`gearbench.bench.featurize.featurize`, computed once per dataset and cached; every
feature is a function of its own recording only, so the table cannot leak between splits.

The names of :mod:`~gearbench.bench.records` and :mod:`~gearbench.bench.repetition` that callers use
(``run_one``, ``load_results``, ``seal``, ``ModelError``, …) are importable from here too.
"""

from __future__ import annotations

import hashlib
import logging
import os
import time
from pathlib import Path

from .. import __version__
from .. import _validate as v
from .._io import write_json
from ..datasets import Dataset, build
from . import models as model_registry
from . import results_folder
from . import tasks as task_registry
from .config import BenchmarkConfig, load_config
from .featurize import FEATURES_VERSION, featurize
from .records import (
    MANIFEST,
    RECORD_SCHEMA,
    TSA_POINTS,
    VALIDATION_USE,
    _file_sha256,
    canonical,
    check_record,
    describe_input,
    is_sealed,
    key_fields,
    load_results,
    model_folder,
    record_key,
    seal,
)
from .repetition import (
    EARLY_STOP_FRACTION,
    Inputs,
    ModelError,
    _Context,
    _input_kind,
    early_stopping_split,
    own_baselines,
    run_one,
)

__all__ = ["EARLY_STOP_FRACTION", "FEATURES_VERSION", "MANIFEST", "RECORD_SCHEMA", "TSA_POINTS", "VALIDATION_USE",
           "Inputs", "ModelError", "canonical", "check_record", "config_digest", "cpu_seconds", "describe_dataset",
           "describe_input", "early_stopping_split", "featurize", "is_sealed", "key_fields", "load_results",
           "model_folder", "own_baselines", "preflight", "record_key", "run", "run_one", "seal"]

log = logging.getLogger(__name__)


def cpu_seconds() -> float:
    """CPU time (user + system, s) of this process and of its finished child processes.

    CPU time of this process, every thread, plus that of its finished child processes (dataset
    workers): user + system, s.
    """
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system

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
    preflight(cfg)
    with results_folder.lock(cfg.results_dir, cfg.benchmark.name, "benchmark.results"):
        results_folder.claim(cfg.results_dir, [MANIFEST], "benchmark.results")
        return _run(cfg, progress, scheduler, workers, jobs, client)


def describe_dataset(spec) -> dict:
    """What the leaderboard header says of a dataset: its folder (named by its spec hash) and its conditions.

    The folder name ``<name>-<spec hash>`` is the same on every machine (a content digest of the
    simulated signals is not: their last bits differ between CPUs and libraries).
    """
    out = {"folder": spec.folder_name}
    for key in ("preset", "tier", "units", "scenarios", "speeds_rpm", "loads_nm", "snr_db"):
        value = getattr(spec, key, None)
        if value is not None:
            out[key] = list(value) if isinstance(value, (list, tuple)) else value
    return out


def preflight(cfg: BenchmarkConfig) -> None:
    """Build every model of ``cfg`` for every kind of task it will run, before any dataset or job.

    Each (model, task kind) is built with every combination of its grid and checked to serve that kind
    (:func:`gearbench.bench.models.check_estimator_like`) and to ask for a known input, so a model that
    cannot serve a task, or whose factory cannot be called, is refused in one line naming the model and
    the task before anything is simulated or fitted (``__init__`` only stores arguments).
    """
    seed = cfg.benchmark.seeds[0]
    seen = set()
    for i, m in enumerate(cfg.models):
        for t in cfg.tasks:
            task = task_registry.get(t.name)
            if (m.tasks is not None and t.name not in m.tasks) or (i, task.kind) in seen:
                continue
            seen.add((i, task.kind))
            resolved = model_registry.resolve(m.name, m.params, m.import_)
            if task.kind not in resolved.kinds:  # run_one skips it
                continue
            grid = resolved.param_grid if m.param_grid is None else m.param_grid
            for params in model_registry.grid_combinations({k: vals for k, vals in grid.items() if k not in m.params}):
                try:
                    est = model_registry.check_estimator_like(resolved.build(params, seed), m.display, task.kind)
                    kind = getattr(est, "input_kind", "features")
                    if kind not in ("features", "tsa"):
                        raise ValueError(f"input_kind = {kind!r} is not one of ['features', 'tsa']")
                except ModuleNotFoundError:  # an optional package: the command names the extra to install
                    raise
                except Exception as exc:
                    what = "" if isinstance(exc, (TypeError, ValueError)) else f"{type(exc).__name__}: "
                    at = f" with params {params}" if params else ""
                    raise ValueError(f"models[{i}] ({m.display!r}) on task {t.name!r}{at}: {what}{exc}; "
                                     "nothing was run") from exc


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
                           client=client, root_option="benchmark.datasets_root in the config")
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
                "datasets": {name: describe_dataset(ds.spec) for name, (ds, _inputs) in opened.items()},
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
