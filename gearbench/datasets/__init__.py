"""Declared datasets built from the simulator: specs, content hash, sharded building, loading.

A :class:`DatasetSpec` (TOML, validated with pydantic) declares everything that decides the
bytes of a dataset: preset, scenarios, crack-depth grid, operating conditions, SNR levels, noise
draws, dynamic model, revolutions, sampling rate and the unit-to-unit variability.  Its
:meth:`~DatasetSpec.content_hash` (SHA-256 of the canonical JSON plus ``SIMULATOR_VERSION``) names
the cache folder, so a changed spec is a new dataset.

Recordings.  A *unit* is one simulated physical gearbox: its bearing stiffness and damping, mesh
damping, Young's modulus (hence Km) and the pattern of small tooth-to-tooth stiffness deviations
are drawn once per unit (log-normal factors with the spec's coefficients of variation), and so is
its crack geometry — the start point on the fillet, the crack angle and the depth profile, uniform
within the declared ranges of :class:`CrackVariability` — so a detector cannot memorise one simulated
machine or one crack.  Every record carries its unit's crack geometry (``crack_start_tangent_deg``,
``crack_mouth_radius_mm``, ``crack_angle_deg``, ``crack_length_per_depth``), and its depth is the depth
in the metal (the path is checked, :func:`gearbench.crack.crack_path`).  For every unit, operating condition (speed,
load), scenario and depth the simulator runs once; each SNR level and noise draw then adds
independent white noise and picks an independent random phase: the recording window starts at a
random pinion angle (uniform over one revolution), so the cracked tooth is not always at the
same sample.  One row of ``recordings.parquet`` per recording carries every label and condition.

Storage (``<root>/<name>-<hash12>/``): one shard per (unit, speed, load), each a Zarr array of
float32 signals (records × samples, one chunk up to 64 MiB), its rows table and ``shard.json`` (size
and SHA-256 of every file of the shard), written to a temporary folder and renamed when complete;
``recordings.parquet`` and ``manifest.json`` (the digests of ``spec.json``, ``recordings.parquet``
and every ``shard.json``, and its own) are written last, atomically.  Opening verifies every file
(:func:`verify`) and reading checks each shard's decoded signals against its digest; a damaged
dataset is an error naming the shard and the repair command, and :func:`build` rebuilds exactly
the bad shards.  An interrupted build resumes: shards that verify are kept.  Shards are pure
functions of (spec, shard index), so local processes and a Dask cluster give the same bytes.

Modules: ``spec`` (dataset specifications), ``units`` (simulated gearboxes (units) and the simulation of one
shard (unit, speed, load)), ``store`` (on-disk layout of a dataset), ``integrity`` (integrity of a stored
dataset), ``builder`` (building a dataset), ``reader`` (reading a verified dataset).
"""

from .builder import build
from .integrity import Problem, VerifyReport, require_dataset_folder, spec_of_folder, verify
from .reader import Dataset
from .spec import SPEED_RANGE_RPM, CrackVariability, DatasetSpec, Variability, load_spec
from .store import (
    MAX_GB_ENV,
    STORAGE_FORMAT,
    DatasetIntegrityError,
    DatasetStorageError,
    check_size,
    estimate_bytes,
    max_dataset_bytes,
    repair_command,
    shard_done,
)
from .units import Unit, crack_columns, make_unit, recording_loads, shard_cases, simulate_shard, with_tooth_factors

__all__ = [
    'MAX_GB_ENV',
    'SPEED_RANGE_RPM',
    'STORAGE_FORMAT',
    'CrackVariability',
    'Dataset',
    'DatasetIntegrityError',
    'DatasetSpec',
    'DatasetStorageError',
    'Problem',
    'Unit',
    'Variability',
    'VerifyReport',
    'build',
    'check_size',
    'crack_columns',
    'estimate_bytes',
    'load_spec',
    'make_unit',
    'max_dataset_bytes',
    'recording_loads',
    'repair_command',
    'require_dataset_folder',
    'shard_cases',
    'shard_done',
    'simulate_shard',
    'spec_of_folder',
    'verify',
    'with_tooth_factors',
]
