"""Building a dataset: shards in this process, local worker processes or on a Dask cluster; resume."""

from __future__ import annotations

import errno
import io
import json
import logging
import os
import shutil
from pathlib import Path

import numpy as np

from .. import paths
from .._io import (
    remove_stale_temporaries,
    sha256_bytes,
    write_bytes,
    write_text,
)
from ..dynamics.settings import SIMULATOR_VERSION
from .integrity import Problem, _same_shard, _Tally, _verify_shard, verify
from .spec import DatasetSpec
from .store import (
    STORAGE_FORMAT,
    DatasetIntegrityError,
    DatasetStorageError,
    _canonical,
    _discard,
    _read_verified,
    _Record,
    _shard_dir,
    _stage_shard,
    _storage_error,
    check_size,
    repair_command,
    shard_done,
)
from .units import simulate_shard

log = logging.getLogger(__name__)


# -- writing ------------------------------------------------------------------------------------
def _write_shard(folder: Path, shard: int, signals: np.ndarray, rows: list, spec_hash: str) -> str:
    """Write one shard atomically; return the SHA-256 of the decoded signals.

    Write one shard atomically (:func:`_stage_shard`, then :func:`_install_shard`); returns the
    SHA-256 of the decoded signals.
    """
    tmp, index_bytes = _stage_shard(folder, shard, signals, rows, spec_hash)
    try:
        _install_shard(tmp, _shard_dir(folder, shard), index_bytes, spec_hash)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return json.loads(index_bytes)["signals_sha256"]


def _install_shard(tmp: Path, final: Path, index_bytes: bytes, spec_hash: str) -> None:
    """Rename the finished shard ``tmp`` onto ``final``.

    When another writer got there first (the rename fails on a non-empty folder), its shard is kept
    if it is identical to ours and verifies (shards are pure functions of the spec, so it should
    be); a damaged one is moved aside and replaced.
    """
    shard = int(final.name)
    for _attempt in range(10):
        try:
            os.rename(tmp, final)
            return
        except OSError as exc:
            if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
                raise
        if _same_shard(final, shard, index_bytes, spec_hash):
            return
        _discard(final)
    raise RuntimeError(f"shard {final} could not be installed: other writers keep replacing it")


def _die_with_parent(parent_pid: int, ignore_sigint: bool = True) -> None:
    """Initializer of a build worker process: it exits when the process that started it does.

    On Linux the kernel sends SIGKILL at the parent's death (``prctl(PR_SET_PDEATHSIG)``), even in
    the middle of a numba kernel; elsewhere (and as a fallback) a daemon thread polls the parent pid
    every half second.  A worker whose parent is already gone exits at once.  Ctrl-C is left to
    the parent, which stops the workers itself (``ignore_sigint=False``: the worker keeps the default
    handler, as the benchmark's fitting jobs do).
    """
    import signal
    import sys
    import threading
    import time

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl
            pass
    if ignore_sigint:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch():
        while True:
            time.sleep(0.5)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="gearbench-parent-watch", daemon=True).start()


def _build_one(spec_json: str, folder: str, shard: int, parallel: bool = False) -> str:
    """Worker entry point: simulate and write one shard.

    Worker processes and Dask workers run the serial (disk-cached) kernel, one core each; the
    in-process build (one worker) runs the threaded kernel over all cores.  Both give the same
    bytes (each case is integrated independently).
    """
    spec = DatasetSpec.model_validate_json(spec_json)
    signals, rows = simulate_shard(spec, shard, parallel=parallel)
    return _write_shard(Path(folder), shard, signals, rows, spec.content_hash())


def build(spec: DatasetSpec, root=paths.DEFAULT_CACHE, *, workers: int | None = None,
          scheduler: str | None = None, client=None, progress: bool = True, max_bytes: float | None = None,
          root_option: str = "--root") -> Path:
    """Build, finish or repair ``spec`` under ``root``; return the dataset folder.

    ``root``: a folder; by default ``<cache folder>/datasets`` (:func:`gearbench.paths.cache_dir`).

    A finished dataset is verified (:func:`verify`); if anything fails, exactly the bad shards are
    rebuilt and the tables and manifest rewritten.  An unfinished one resumes: shards that verify
    against their own ``shard.json`` are kept, the others (re)built.  Nothing is simulated before
    the size estimate passes (:func:`check_size`).

    workers : local worker processes, one core each (default None or 1: this process, whose threaded kernel
        uses every core — on 2 cores the faster path up to several thousand recordings, since each worker
        process pays seconds of start-up: ``docs/dynamics/datasets_perf.txt``).
    scheduler : address of a Dask distributed scheduler (or pass ``client``).
    max_bytes : size limit of the dataset (default :func:`max_dataset_bytes`).
    root_option : how the caller names ``root`` in a storage error's advice (``gearbench run``: the
        config's ``benchmark.datasets_root``).
    """
    folder = Path(paths.cache_or(root, "datasets")) / spec.folder_name
    try:
        return _build(spec, folder, workers, scheduler, client, progress, max_bytes)
    except DatasetStorageError:
        raise
    except OSError as exc:
        raise _storage_error(exc, folder, root_option) from exc


def _build(spec, folder, workers, scheduler, client, progress, max_bytes) -> Path:
    if (folder / "manifest.json").exists() or (folder / "manifest.json").is_symlink():
        report = verify(folder, spec=spec)
        if report.ok:
            log.info("dataset %s already built at %s (verified)", spec.name, folder)
            return folder
        log.warning("dataset %s is damaged, repairing: %s", folder, "; ".join(map(str, report.problems[:10])))
        _discard(folder / "manifest.json")  # unfinished again until repaired
    spec_hash = spec.content_hash()
    n_total = len(spec.shards())
    record = None
    if folder.is_dir():
        record = _Record(folder, use=True)
        for p in remove_stale_temporaries(folder / "shards") + remove_stale_temporaries(folder):
            log.info("removed %s, left by a killed writer", p)
    spec_json = spec.model_dump_json()
    for attempt in range(2):
        todo = _shards_to_build(folder, spec_hash, n_total, record)
        if not todo:
            break
        if attempt == 0:
            if len(todo) == n_total:  # a new dataset (a resume or repair was accepted before)
                check_size(spec, folder.parent, max_bytes)
            (folder / "shards").mkdir(parents=True, exist_ok=True)
            spec_bytes = spec.canonical_json().encode()
            if not (folder / "spec.json").is_file() or (folder / "spec.json").read_bytes() != spec_bytes:
                write_bytes(folder / "spec.json", spec_bytes)
        else:
            log.warning("dataset %s: shards %s were damaged again after building; rebuilding once more", folder, todo)
        _run_builds(spec_json, folder, todo, n_total, workers, scheduler, client, progress, spec.name)
        record = _Record(folder, use=True)
    else:
        todo = _shards_to_build(folder, spec_hash, n_total, record)
        if todo:
            raise RuntimeError(f"dataset {folder}: shards {todo} do not verify even after rebuilding them")
    _finish(spec, folder, record or _Record(folder, use=True))
    return folder


def _shards_to_build(folder: Path, spec_hash: str, n_total: int, record: _Record | None) -> list[int]:
    """Shards that are missing or fail against their own ``shard.json`` (those are removed)."""
    if record is None or not (folder / "shards").is_dir():
        return list(range(n_total))
    todo, tally = [], _Tally()
    for i in range(n_total):
        chk = _verify_shard(folder, spec_hash, i, record, tally)
        if chk.ok:
            continue
        if not chk.missing or chk.problems:
            log.warning("dataset %s: shard %05d is damaged (%s); rebuilding it", folder, i, "; ".join(chk.problems))
            record.forget(f"shards/{i:05d}/")
            _discard(_shard_dir(folder, i))
        todo.append(i)
    record.save()
    return todo


def _run_builds(spec_json, folder, todo, n_total, workers, scheduler, client, progress, name) -> None:
    from tqdm import tqdm

    log.info("dataset %s: %d of %d shards to build", name, len(todo), n_total)
    bar = tqdm(total=n_total, initial=n_total - len(todo), desc=f"build {name}", unit="shard", disable=not progress)
    try:
        if scheduler is not None or client is not None:
            _build_dask(spec_json, folder, todo, scheduler, client, bar)
        else:
            n = workers if workers is not None else 1
            if n <= 1 or len(todo) <= 1:
                for i in todo:
                    _build_one(spec_json, str(folder), i, True)
                    bar.update(1)
            else:
                try:
                    _build_processes(spec_json, folder, todo, n, bar)
                except _WorkersDidNotStart as exc:
                    log.warning("dataset %s: %s; building the remaining shards in this process instead", name, exc)
                    for i in todo:
                        if not shard_done(folder, i):
                            _build_one(spec_json, str(folder), i, True)
                            bar.update(1)
    finally:
        bar.close()


class _WorkersDidNotStart(RuntimeError):
    """The spawned worker processes died before finishing any shard.

    Typically: the calling script is re-run by every spawned worker because it has no ``if __name__ ==
    "__main__":`` guard, or it is read from stdin.
    """


def _build_processes(spec_json, folder, todo, n, bar):
    """Build shards in ``n`` spawned worker processes, which die with this process (SIGKILL included)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("spawn")
    ex = ProcessPoolExecutor(max_workers=min(n, len(todo)), mp_context=ctx, initializer=_die_with_parent,
                             initargs=(os.getpid(),))
    finished = 0
    try:
        futs = {ex.submit(_build_one, spec_json, str(folder), i): i for i in todo}
        for f in as_completed(futs):
            try:
                f.result()
            except BrokenProcessPool as exc:
                if finished == 0:
                    raise _WorkersDidNotStart(
                        "the worker processes died before finishing a shard (a script that calls build() must "
                        "do so under `if __name__ == \"__main__\":`, since spawned workers re-import it; or pass "
                        "workers=1)") from exc
                raise RuntimeError(f"a worker process died (killed, or out of memory) while building dataset "
                                   f"{folder}; run the build again to resume") from exc
            finished += 1
            bar.update(1)
    except BaseException:
        processes = dict(getattr(ex, "_processes", None) or {})  # no terminate_workers() before Python 3.14
        ex.shutdown(wait=False, cancel_futures=True)
        for p in processes.values():
            p.kill()
        raise
    ex.shutdown(wait=True)


def _build_dask(spec_json, folder, todo, scheduler, client, bar):
    try:
        from distributed import Client, as_completed
    except ModuleNotFoundError as exc:  # pragma: no cover
        raise ModuleNotFoundError("the Dask path needs the 'bench' extra: pip install 'gearbench[bench]'") from exc
    own = client is None
    try:
        client = client or Client(scheduler)
    except OSError as exc:  # a timeout or refused connection: the address, not the dataset folder
        raise ValueError(f"--scheduler {scheduler!r}: cannot connect to the Dask scheduler ({exc}); check the "
                         "address and that the scheduler is running, or leave --scheduler out") from None
    try:
        futs = client.map(_build_one, [spec_json] * len(todo), [str(folder)] * len(todo), todo, pure=False)
        for f in as_completed(futs):
            f.result()
            bar.update(1)
    finally:
        if own:
            client.close()


def _finish(spec: DatasetSpec, folder: Path, record: _Record) -> None:
    """Write ``recordings.parquet`` and ``manifest.json`` from shards that verify.

    Each rows table is read, checked against its digest and parsed from the same bytes.
    """
    import pandas as pd

    spec_hash = spec.content_hash()
    frames, index_sha, signal_sha, bad = [], [], [], []
    tally = _Tally()
    for i in range(len(spec.shards())):
        chk = _verify_shard(folder, spec_hash, i, record, tally)
        if not chk.ok:
            bad.append(Problem(f"shard {i:05d}", "; ".join(chk.problems) or "is missing", i))
            continue
        d = _shard_dir(folder, i)
        try:
            rows = pd.read_parquet(io.BytesIO(_read_verified(d / "rows.parquet", *chk.index["files"]["rows.parquet"])))
        except (OSError, ValueError) as exc:
            bad.append(Problem(f"shard {i:05d}", str(exc), i))
            continue
        if len(rows) != chk.index["shape"][0] or not (rows["shard"] == i).all() or \
                not np.array_equal(rows["row"].to_numpy(), np.arange(len(rows))):
            bad.append(Problem(f"shard {i:05d}", "rows.parquet does not describe this shard's signals", i))
            continue
        frames.append(rows)
        index_sha.append(sha256_bytes(chk.index_bytes))
        signal_sha.append(chk.index["signals_sha256"])
    record.save()
    if bad:
        raise DatasetIntegrityError(folder, bad, repair_command(folder))
    meta = pd.concat(frames, ignore_index=True)
    meta.insert(0, "recording", np.arange(len(meta)))
    buf = io.BytesIO()
    meta.to_parquet(buf, index=False)
    recordings = buf.getvalue()
    spec_bytes = spec.canonical_json().encode()
    if not (folder / "spec.json").is_file() or (folder / "spec.json").read_bytes() != spec_bytes:
        write_bytes(folder / "spec.json", spec_bytes)
    write_bytes(folder / "recordings.parquet", recordings)
    manifest = {"format": STORAGE_FORMAT, "name": spec.name, "spec_hash": spec_hash,
                "simulator_version": SIMULATOR_VERSION, "n_records": len(meta), "n_shards": len(index_sha),
                "spec": spec.model_dump(mode="json"),
                "files": {"spec.json": [len(spec_bytes), sha256_bytes(spec_bytes)],
                          "recordings.parquet": [len(recordings), sha256_bytes(recordings)]},
                "shards": index_sha, "shard_sha256": signal_sha,
                "signals_sha256": sha256_bytes("".join(signal_sha).encode())}
    manifest["manifest_sha256"] = sha256_bytes(_canonical(manifest).encode())
    write_text(folder / "manifest.json", json.dumps(manifest, indent=1, sort_keys=True))
