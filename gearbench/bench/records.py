"""Result records: what keys a record, how it is sealed, how the records of a run are read back and checked.

A record of one (task, model, seed) is keyed by everything that determines it (:func:`key_fields`:
dataset hash and digest, task version and protocol, features version, input, model name, import path,
canonical params and grid, calibration, package version, seed): ``<results>/<task>/<model>/seed<k>-<key>.json``,
written atomically; a record with the same key is reused (an interrupted run resumes), a changed
parameter makes a new key and is recomputed; the key includes the model's implementation (module,
qualified name, SHA-256 of its source file), so another implementation under the same name never reuses
a record.  A record carries the SHA-256 of its own content (``digest``: bit rot, truncation) and an
HMAC-SHA256 of it under the results folder's secret (``mac``, :mod:`gearbench._secret`), so an edited
record, even one resealed with :func:`seal`, is recomputed, never reused or shown.  Each run writes
``<results>/manifest.json`` naming its records (path, key, SHA-256); the leaderboard reads only those
(:func:`load_results`), each checked for its digest, its keyed digest and the consistency of its units
and labels (:func:`check_record`).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from .. import __version__
from .._secret import keyed_digest, root_secret, same
from . import metrics
from .featurize import FEATURES_VERSION

#: layout version of a result record
RECORD_SCHEMA = 3

MANIFEST = "manifest.json"

#: how the validation units are used (part of every key: records of an earlier use are recomputed)
VALIDATION_USE = "grid and thresholds on the validation units; X_val from early-stopping units among the training units"

TSA_POINTS = 512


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


def describe_input(kind: str) -> dict:
    """Description of input ``kind`` stored in the record (its version or resolution)."""
    return {"kind": kind, "features_version": FEATURES_VERSION} if kind == "features" else \
        {"kind": kind, "points_per_rev": TSA_POINTS}


def _dataset_digest(ds) -> str:
    return ds.digest

def key_fields(task, ds, entry, resolved, grid: dict, seed: int, input_kind: str) -> dict:
    """Everything that determines a record (its key is the SHA-256 of their canonical JSON)."""
    return {"schema": RECORD_SCHEMA, "dataset_hash": ds.spec.content_hash(), "dataset_digest": _dataset_digest(ds),
            **task.identity(), "features_version": FEATURES_VERSION, "input": describe_input(input_kind),
            "model": entry.display, "model_name": entry.name, "import": entry.import_,
            "implementation": resolved.implementation, "params": entry.params, "param_grid": grid,
            "calibration": resolved.calibration,
            "target_fprs": list(metrics.TARGET_FPRS), "package_version": __version__, "seed": int(seed),
            "validation_use": VALIDATION_USE}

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
