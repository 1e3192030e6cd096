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
written atomically (:func:`gearbench._io.atomic_path`).  Nothing read is unpickled (``.npz`` members
are read by :func:`gearbench._untrusted.read_npz`: sizes checked before allocation, no object arrays).

Tamper evidence: the stored SHA-256 detects accidents but could be recomputed by whoever edits the
file, so the metadata also hold ``mac``, an HMAC-SHA256 of the key hash and the value digest under the
secret of the cache's *root* (:func:`gearbench._secret.root_secret`; by default the folder above the
one holding the file: the datasets root for a dataset's caches, so a dataset folder brought from
elsewhere does not bring trusted caches with it).  A file whose ``mac`` does not match (edited and
re-digested, or made under another root) is rebuilt, with a warning.
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

import numpy as np

from .._io import atomic_path
from .._secret import keyed_digest, root_secret, same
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


def _root(path: Path, root) -> Path:
    return Path(path).absolute().parent.parent if root is None else Path(root)


def _mac(root: Path, key: dict, digest: str) -> str:
    return keyed_digest(root_secret(root), f"{key_hash(key)}:{digest}".encode())


def _reject(path: Path, why: str) -> None:
    log.warning("cache %s %s: rebuilding it", path, why)


def read_table(path, key: dict, root=None):
    """The cached DataFrame at ``path`` if it exists and is valid for ``key``, else None (warned).

    ``root``: the cache root whose secret keys the digest (default: the folder above ``path``'s).
    """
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
    return df if _matches(path, meta, key, _frame_digest(df), _root(path, root)) else None


def write_table(path, key: dict, df, root=None) -> Path:
    """Write ``df`` with ``key``, its digest and keyed digest in the Parquet metadata, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df)
    meta = dict(table.schema.metadata or {})
    digest = _frame_digest(df)
    meta[_META] = json.dumps({"key": key, "sha256": digest, "mac": _mac(_root(path, root), key, digest)}).encode()
    with atomic_path(path) as tmp:
        pq.write_table(table.replace_schema_metadata(meta), tmp, write_page_checksum=True)
    return Path(path)


def read_array(path, key: dict, root=None, max_bytes: int = 16 << 30):
    """The cached array at ``path`` (``.npz``) if it exists and is valid for ``key``, else None (warned)."""
    from .._untrusted import read_npz

    path = Path(path)
    if not path.exists():
        return None
    try:
        f = read_npz(path, "cache", max_bytes=max_bytes, kinds="fiuU")
        meta = json.loads(str(f["meta"][()]))
        a = f["values"]
    except Exception as exc:  # any failure to read means: rebuild
        _reject(path, f"cannot be read ({type(exc).__name__}: {exc})")
        return None
    return a if _matches(path, meta, key, _array_digest(a), _root(path, root)) else None


def _matches(path: Path, meta: dict, key: dict, digest: str, root: Path) -> bool:
    """Whether a cached file's stored key and SHA-256 are ``key`` and ``digest`` (else warned, False)."""
    if meta.get("key") != key:
        _reject(path, "was made from other inputs or parameters (stale key)")
        return False
    if meta.get("sha256") != digest:
        _reject(path, "does not match its stored digest (corrupt)")
        return False
    if not same(meta.get("mac"), _mac(root, key, digest)):
        _reject(path, f"does not match its keyed digest (edited, or made under another cache root than {root})")
        return False
    return True


def write_array(path, key: dict, a: np.ndarray, root=None) -> Path:
    """Write ``a`` with ``key``, its digest and keyed digest into an ``.npz``, atomically."""
    digest = _array_digest(a)
    meta = json.dumps({"key": key, "sha256": digest, "mac": _mac(_root(path, root), key, digest)})
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, values=a, meta=np.array(meta))
    return Path(path)


_IO = {".parquet": (read_table, write_table), ".npz": (read_array, write_array)}


def cached(folder, stem: str, key: dict, suffix: str, build, root=None):
    """The value cached at :func:`cache_path` ``(folder, stem, key, suffix)`` if valid for ``key``, else ``build()``.

    ``suffix`` picks the container: ``".parquet"`` (a DataFrame: :func:`read_table` / :func:`write_table`)
    or ``".npz"`` (an array: :func:`read_array` / :func:`write_array`).  A missing, stale or corrupt file
    (warned by the reader) is rebuilt by calling ``build()`` (no arguments) and written atomically; an
    exception from ``build`` writes nothing.
    """
    if suffix not in _IO:
        raise ValueError(f"cache suffix = {suffix!r}: must be one of {sorted(_IO)}")
    read, write = _IO[suffix]
    path = cache_path(folder, stem, key, suffix)
    got = read(path, key, root)
    if got is not None:
        return got
    value = build()
    write(path, key, value, root)
    return value


__all__ = ["cache_key", "cache_path", "cached", "key_hash", "read_array", "read_table", "write_array",
           "write_table"]
