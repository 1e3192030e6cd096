"""On-disk layout of a dataset: shards written to a temporary folder and installed atomically; size guard."""

from __future__ import annotations

import errno
import hashlib
import io
import json
import logging
import math
import os
import shutil
from pathlib import Path

import numpy as np

from .._io import (
    free_disk,
    sha256_bytes,
    sha256_file,
    temporary_dir,
    total_memory,
    write_json,
)
from .spec import DatasetSpec

log = logging.getLogger(__name__)


# -- storage: shards, digests, verification ---------------------------------------------------
STORAGE_FORMAT = 2
"""Layout version of a dataset folder: 2 = a SHA-256 of every file, in ``shard.json`` (per shard)
and ``manifest.json`` (spec, tables and every ``shard.json``), the manifest holding its own digest."""


_SIGNAL_CODECS = ("bytes", "zstd")  # what _write_shard writes; any other codec is refused before decoding


_VERIFIED = "verified.json"


_CHUNK_BYTES = 64 << 20  # a shard's signals are one Zarr chunk up to this size (reads decode whole shards)


MAX_GB_ENV = "GEARBENCH_DATASET_MAX_GB"


class DatasetIntegrityError(ValueError):
    """A dataset folder whose files are missing or do not match their digests.

    ``problems``: the :class:`Problem` of each bad shard or file; ``repair``: the command that
    repairs the folder (``gearbench dataset build`` rebuilds exactly the bad shards).
    """

    def __init__(self, folder, problems, repair: str):
        self.folder, self.problems, self.repair = Path(folder), list(problems), repair
        shown = "; ".join(str(p) for p in self.problems[:5])
        more = f"; and {len(self.problems) - 5} more problems" if len(self.problems) > 5 else ""
        super().__init__(f"dataset {self.folder} is damaged: {shown}{more}. Repair it with: {repair}")


class DatasetStorageError(OSError):
    """An operating-system error while writing a dataset.

    Raised for a read-only folder or a full disk; the message gives the path and what to do.
    """


def _sha256(a: np.ndarray) -> str:
    """SHA-256 of an array's bytes (C order): the digest of a shard's decoded signals."""
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def _shard_dir(folder: Path, shard: int) -> Path:
    return folder / "shards" / f"{shard:05d}"


def repair_command(folder, spec_known: bool = True) -> str:
    """The command that repairs (or finishes) the dataset folder ``folder``."""
    import shlex

    folder = Path(folder)
    if spec_known:
        return f"gearbench dataset build {shlex.quote(str(folder))}"
    return f"gearbench dataset build YOUR_SPEC.toml --root {shlex.quote(str(folder.parent))}"


class _Record:
    """Which files were already hashed (the verification record ``verified.json``).

    ``verified.json`` maps a file's relative path to its (size, mtime_ns, ctime_ns, inode) and the
    SHA-256 it matched.

    A later verification skips hashing a file only when its stat key is unchanged *and* the digest
    it must match is the recorded one.  Any write to a file, a ``touch`` that restores its mtime, a
    copy or a replacement changes its ctime (which no unprivileged program can set back) or its
    inode, so the file is hashed again.  The record carries the SHA-256 of its own entries; a damaged
    record is ignored (everything is hashed) and cannot make a damaged file pass.
    """

    def __init__(self, folder: Path, use: bool):
        self.path = folder / _VERIFIED
        self.entries = self._load() if use else {}
        self.changed = not use

    def _load(self) -> dict:
        try:
            obj = json.loads(self.path.read_bytes())
            entries = obj["files"]
            if obj["sha256"] == sha256_bytes(_canonical(entries).encode()) and isinstance(entries, dict):
                return entries
        except (OSError, ValueError, KeyError, TypeError, RecursionError):
            pass
        return {}

    def hit(self, rel: str, key: tuple, sha: str) -> bool:
        return self.entries.get(rel) == [*key, sha]

    def add(self, rel: str, key: tuple, sha: str) -> None:
        self.entries[rel] = [*key, sha]
        self.changed = True

    def forget(self, prefix: str) -> None:
        for rel in [r for r in self.entries if r.startswith(prefix)]:
            del self.entries[rel]
            self.changed = True

    def save(self) -> None:
        if not self.changed:
            return
        try:
            write_json(self.path, {"files": self.entries, "sha256": sha256_bytes(_canonical(self.entries).encode())},
                       sort_keys=True)
        except OSError as exc:  # a read-only dataset: verified again next time
            log.debug("verification record %s not written: %s", self.path, exc)


def _files_under(d: Path) -> list[str]:
    """Relative POSIX paths of every non-directory entry under ``d``."""
    out = []
    for dirpath, _dirs, files in os.walk(d):
        for f in files:
            out.append((Path(dirpath) / f).relative_to(d).as_posix())
    return sorted(out)


# -- sizes ---------------------------------------------------------------------------------------
def estimate_bytes(spec: DatasetSpec) -> int:
    """Upper estimate of a built dataset's disk usage (bytes).

    Each shard's float32 samples rounded up to whole 4 KiB blocks (zstd saves about 15 % on noisy
    signals, not counted), 128 bytes of table rows per recording (shard table and
    ``recordings.parquet``), 32 KiB of tables, metadata and folders per shard and 64 KiB for the
    dataset's own files.
    """
    block = 4096
    total = 0
    for speed in spec.speeds_rpm:
        shard = (4 * spec.records_per_shard * spec.revolutions * spec.samples_per_revolution(speed)
                 * spec.channels_per_record)
        n_shards = spec.units * len(spec.loads_nm)
        total += n_shards * (-(-shard // block) * block + 128 * spec.records_per_shard + 32768)
    return total + 65536


def _size(n: float) -> str:
    """``n`` bytes in decimal units (kB, MB, GB, TB)."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def max_dataset_bytes(root) -> tuple[int, str]:
    """The size limit of a new dataset under ``root`` (bytes) and where it comes from.

    The ``GEARBENCH_DATASET_MAX_GB`` environment variable, else a quarter of the free disk at
    ``root`` or of the physical memory, the smaller.
    """
    env = os.environ.get(MAX_GB_ENV)
    if env is not None:
        try:
            gb = float(env)
        except ValueError:
            gb = math.nan
        if not (math.isfinite(gb) and gb > 0):
            raise ValueError(f"{MAX_GB_ENV} = {env!r} must be a number of GB > 0")
        return int(gb * 1e9), f"{MAX_GB_ENV}={env}"
    disk, mem = free_disk(root), total_memory()
    return min(disk, mem) // 4, (f"a quarter of the free disk at {root} ({_size(disk)}) or of the memory "
                                 f"({_size(mem)}), the smaller")


def check_size(spec: DatasetSpec, root, max_bytes: float | None = None) -> int:
    """Refuse a dataset whose :func:`estimate_bytes` exceeds the limit; return the estimate.

    Refuse (ValueError with the estimate) a dataset whose :func:`estimate_bytes` exceeds the limit:
    ``max_bytes``, else :func:`max_dataset_bytes`.  Returns the estimate.
    """
    est = estimate_bytes(spec)
    if max_bytes is not None:
        if not (math.isfinite(max_bytes) and max_bytes > 0):
            raise ValueError(f"max_bytes = {max_bytes!r} must be finite and > 0")
        limit, why = int(max_bytes), "the limit asked for (--max-gb)"
    else:
        limit, why = max_dataset_bytes(root)
    if est > limit:
        longest = max(spec.revolutions * spec.samples_per_revolution(s) for s in spec.speeds_rpm) * \
            spec.channels_per_record
        raise ValueError(f"dataset {spec.name}: estimated {_size(est)} on disk ({spec.n_records} recordings of up to "
                         f"{longest} float32 samples in {len(spec.shards())} shards) exceeds {_size(limit)}, {why}; "
                         "reduce units, draws, snr_db, depths, revolutions or fs, or raise the limit with --max-gb "
                         f"(or {MAX_GB_ENV})")
    return est


def _stage_shard(folder: Path, shard: int, signals: np.ndarray, rows: list, spec_hash: str) -> tuple[Path, bytes]:
    """Write a complete shard into a temporary folder of this process.

    Zarr signals (read back and checked), the rows table and ``shard.json`` (size and SHA-256 of
    every file).  Returns the temporary folder and the bytes of its ``shard.json``.
    """
    import pandas as pd
    import zarr
    from zarr.codecs import ZstdCodec

    digest = _sha256(signals)
    tmp = temporary_dir(folder / "shards", f"{shard:05d}")
    try:
        path = str(tmp / "signals.zarr")
        rows_per_chunk = max(1, min(signals.shape[0], _CHUNK_BYTES // max(1, signals[:1].nbytes)))
        arr = zarr.create_array(path, shape=signals.shape, dtype="float32", chunks=(rows_per_chunk, signals.shape[1]),
                                compressors=ZstdCodec(), zarr_format=3,
                                chunk_key_encoding={"name": "default", "separator": "."})
        arr[:] = signals
        if _sha256(zarr.open_array(path, mode="r", zarr_format=3)[:]) != digest:
            raise RuntimeError(f"shard {shard:05d}: the signals read back from {path} differ from those written")
        buf = io.BytesIO()
        pd.DataFrame(rows).to_parquet(buf, index=False)
        (tmp / "rows.parquet").write_bytes(buf.getvalue())
        files = {rel: [(tmp / rel).stat().st_size, sha256_file(tmp / rel)] for rel in _files_under(tmp)}
        index = {"format": STORAGE_FORMAT, "shard": shard, "spec_hash": spec_hash, "shape": list(signals.shape),
                 "dtype": "float32", "codecs": list(_SIGNAL_CODECS), "signals_sha256": digest, "files": files}
        index_bytes = json.dumps(index, sort_keys=True, indent=1).encode()
        (tmp / "shard.json").write_bytes(index_bytes)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp, index_bytes


def _discard(path: Path) -> None:
    """Remove a file or folder so that its name is free at once.

    A folder is first renamed to a temporary of this process (deleted next), so no reader sees it
    half-deleted.
    """
    try:
        if path.is_dir() and not path.is_symlink():
            trash = temporary_dir(path.parent, path.name)
            os.rename(path, trash)  # onto the empty temporary folder
            shutil.rmtree(trash)
        else:
            path.unlink()
    except FileNotFoundError:
        pass


def shard_done(folder: Path, shard: int) -> bool:
    """Whether shard ``shard`` was installed (complete folder with its ``shard.json``; not verified)."""
    return (_shard_dir(Path(folder), shard) / "shard.json").exists()


def _storage_error(exc: OSError, folder: Path, root_option: str = "--root") -> DatasetStorageError:
    """A storage error with advice; ``root_option``: what names the datasets folder in the command at hand."""
    path = exc.filename or folder
    if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        hint = f"the folder is read-only: choose a writable {root_option}, or make it writable"
    elif exc.errno == errno.ENOSPC:
        hint = f"the disk is full: free space or choose another {root_option}"
    elif exc.errno == errno.EFBIG:
        hint = "the file size limit of this process (ulimit -f) is reached: raise it, or build a smaller dataset"
    elif exc.errno in (errno.ENOTDIR, errno.EEXIST):
        hint = f"a file stands where a folder must be: move it away or choose another {root_option}"
    else:
        hint = f"check the path, or choose another {root_option}"
    err = DatasetStorageError(f"cannot write dataset {folder}: {exc.strerror or exc} ({path}); {hint}")
    err.errno = exc.errno  # (a filename attribute would change its str)
    return err


def _read_verified(path: Path, size: int, sha: str) -> bytes:
    """The bytes of ``path``, which must have ``size`` bytes and SHA-256 ``sha`` (else ValueError)."""
    data = path.read_bytes()
    if len(data) != size or sha256_bytes(data) != sha:
        raise ValueError(f"{path.name} changed (SHA-256 mismatch)")
    return data
