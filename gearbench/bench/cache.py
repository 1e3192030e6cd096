"""Derived caches of a dataset (feature table, synchronous-residual matrix): keyed by content, checked on read.

A cache file is named by a short hash of its *key*: the content digest of the dataset it was
computed from (:attr:`gearbench.datasets.Dataset.digest`), ``SIMULATOR_VERSION``,
``FEATURES_VERSION``, what it is and the parameters that made it.  The key and a SHA-256 of the
cached values (and of the column names and index) are stored inside the file (Parquet schema
metadata; an ``.npz`` member) and checked on every read, on top of the container's own checks
(Parquet page CRCs, zip member CRCs): a file whose key differs (stale), whose values do not match
their digest (flipped bytes) or that cannot be read at all (truncated, corrupt) is reported with a
warning and rebuilt, never used.  A flipped byte that none of these sees (a timestamp in a zip
header, a column statistic in the Parquet footer) changes nothing that is read.  Files are
written atomically (:func:`gearbench._io.atomic_path`).  Nothing
read is unpickled (``np.load(allow_pickle=False)``).
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

import numpy as np

from .._io import atomic_path
from ..dynamics.settings import SIMULATOR_VERSION

log = logging.getLogger(__name__)

_META = b"gearbench.cache"


def cache_key(ds, kind: str, params: dict, features_version: str) -> dict:
    """Everything that determines a derived cache of ``ds`` (JSON-serialisable)."""
    return {"kind": kind, "dataset": ds.spec.name, "dataset_digest": ds.digest,
            "simulator_version": SIMULATOR_VERSION, "features_version": features_version,
            "params": json.loads(json.dumps(params, sort_keys=True, default=str))}


def key_hash(key: dict) -> str:
    """SHA-256 (hex) of the canonical JSON of ``key`` (sorted keys, no spaces)."""
    return hashlib.sha256(json.dumps(key, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def cache_path(folder, stem: str, key: dict, suffix: str) -> Path:
    """``<folder>/<stem>-<16 hex digits of the key hash><suffix>``."""
    return Path(folder) / f"{stem}-{key_hash(key)[:16]}{suffix}"


def _array_digest(a: np.ndarray) -> str:
    h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
    h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _frame_digest(df) -> str:
    h = hashlib.sha256(json.dumps([str(c) for c in df.columns]).encode())
    h.update(_array_digest(np.asarray(df.index)).encode())
    for c in df.columns:
        h.update(_array_digest(df[c].to_numpy()).encode())
    return h.hexdigest()


def _reject(path: Path, why: str) -> None:
    log.warning("cache %s %s: rebuilding it", path, why)


def read_table(path, key: dict):
    """The cached DataFrame at ``path`` if it exists and is valid for ``key``, else None (warned)."""
    path = Path(path)
    if not path.exists():
        return None
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path, page_checksum_verification=True)
        meta = json.loads((table.schema.metadata or {})[_META])
        df = table.to_pandas()
    except Exception as exc:  # any failure to read means: rebuild
        _reject(path, f"cannot be read ({type(exc).__name__}: {exc})")
        return None
    return df if _matches(path, meta, key, _frame_digest(df)) else None


def write_table(path, key: dict, df) -> Path:
    """Write ``df`` with ``key`` and its digest in the Parquet metadata, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df)
    meta = dict(table.schema.metadata or {})
    meta[_META] = json.dumps({"key": key, "sha256": _frame_digest(df)}).encode()
    with atomic_path(path) as tmp:
        pq.write_table(table.replace_schema_metadata(meta), tmp, write_page_checksum=True)
    return Path(path)


def read_array(path, key: dict):
    """The cached array at ``path`` (``.npz``) if it exists and is valid for ``key``, else None (warned)."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"][()]))
            a = f["values"]
    except Exception as exc:  # any failure to read means: rebuild
        _reject(path, f"cannot be read ({type(exc).__name__}: {exc})")
        return None
    return a if _matches(path, meta, key, _array_digest(a)) else None


def _matches(path: Path, meta: dict, key: dict, digest: str) -> bool:
    """Whether a cached file's stored key and SHA-256 are ``key`` and ``digest`` (else warned, False)."""
    if meta.get("key") != key:
        _reject(path, "was made from other inputs or parameters (stale key)")
        return False
    if meta.get("sha256") != digest:
        _reject(path, "does not match its stored digest (corrupt)")
        return False
    return True


def write_array(path, key: dict, a: np.ndarray) -> Path:
    """Write ``a`` with ``key`` and its digest into an ``.npz``, atomically."""
    meta = json.dumps({"key": key, "sha256": _array_digest(a)})
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, values=a, meta=np.array(meta))
    return Path(path)


__all__ = ["cache_key", "cache_path", "key_hash", "read_array", "read_table", "write_array", "write_table"]
