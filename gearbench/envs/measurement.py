"""Vibration measurements for the maintenance environment: simulator → noise → monitoring features.

Everything that touches the simulator goes through :func:`clean_signals` (one place to absorb a change
of :func:`gearbench.simulate`), everything that touches the feature extractors through
:func:`monitoring_features`.

Feature bank
------------
:class:`FeatureBank` holds the monitoring features over a grid

    operating point (pinion speed × load torque)  ×  crack depth (uniform grid 0 … critical depth)
    × noise draw j = 0 … n_draws − 1

built once with the simulator (one noise-free simulation per operating point and depth; the signal is
periodic after the dropped transient, so the noise draws reuse it) and the features, and cached to disk
as ``<cache_dir>/featurebank-<key>.npz`` (written to a temporary file, then renamed).  The key is the
hash of :meth:`FeatureBank.spec`: everything that changes the content — the system, the simulation
settings' digest (which holds ``SIMULATOR_VERSION``), ``FEATURES_VERSION`` and the feature names, the
depth grid and crack scenario, the operating points, the SNR, the number of noise draws and the seed.
The same metadata and a SHA-256 of the arrays are stored in the file and checked when it is read: a
stale, foreign, truncated or damaged file is rebuilt, never used (and nothing in it is unpickled).

Shipped banks: before ``cache_dir``, :meth:`FeatureBank.get` looks in :data:`SHIPPED_BANKS`
(``gearbench/data/featurebanks/``, package data; the bank of the default environments, noise seed 0, is there),
read and checked exactly like a cache file; a shipped file that is not the requested bank (e.g. after a
``SIMULATOR_VERSION`` change) is ignored and the bank is built into ``cache_dir``.  So the first
``gym.make`` of a default environment loads in well under a second instead of building for about a minute.
Rebuild the shipped file with ``python experiments/ship_feature_bank.py``.

Noise draw j uses **the same** white-noise sequence at every depth of an
operating point (scaled to the SNR of each record), so that features of one draw vary smoothly with
depth: the environment interpolates linearly in depth between the two neighbouring grid depths of one
draw (documented choice; "nearest" is available).  Features are stored normalised: divided by their
mean over the draws of the healthy gear (depth 0) at the same operating point (dimensionless, 1 = the
healthy mean).
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import _settings as T
from .. import _validate as v
from .. import paths
from .._io import atomic_path

log = logging.getLogger(__name__)

#: Monitoring features observed by default (names of :class:`gearbench.features.StandardFeatures`).
DEFAULT_FEATURES = ("raw_rms", "residual_rms", "residual_kurtosis", "sb_peak_h1", "tsa_crest_factor",
                    "difference_fm4")
#: Features that need a healthy baseline of the same machine (left out, as in the benchmark runner).
EXCLUDED_FEATURES = ("residual_na4",)

_BANKS: dict[str, FeatureBank] = {}
#: Folder of the banks shipped with the package (a read-only cache tier, see the module doc).
SHIPPED_BANKS = paths.data_dir("featurebanks")


def _through(name: str) -> property:
    return property(lambda self: getattr(self.simulation, name), doc=f"``simulation.{name}``")


#: the simulation keys of the environment's ``measurement`` parameter and of its records (others may be given)
MEASUREMENT_KEYS = ("model", "fs", "revolutions", "drop_revolutions", "points_per_mesh", "n_slices")


@dataclass(frozen=True, init=False)
class MeasurementSettings:
    """How one vibration measurement is simulated: a :class:`gearbench.SimulationSettings` and the noise.

    Parameters
    ----------
    simulation : SimulationSettings or None
        The noise-free simulation of one measurement (None: :func:`env_simulation`, the environment's:
        6 revolutions at 50 kHz of which 1 is dropped, the stiffness grid at 50 points per mesh cycle, no
        accuracy check: the automatic step is used as validated for these grids); fs / pinion frequency must
        be an integer at every operating speed and ``revolutions − drop_revolutions`` at least 1 (the
        features need one whole revolution).
    snr_db : float or None
        Measurement noise, white Gaussian on yp at this SNR (dB, per record); None: the settings table's
        default, 10 dB, not the seed's 20 dB: at 20 dB the simulated residual is almost pure noise for a
        healthy gear and a single residual-RMS threshold comes close to a policy that sees the true depth,
        leaving little to learn; 10 dB stands for the non-synchronous content of a real gearbox that the
        6-DOF model does not have.
    **changes
        Fields of ``simulation`` to change (``fs=...``, ``points_per_mesh=...``; the flat keys of the
        environment's ``measurement`` dict).
    """

    simulation: object
    snr_db: float

    def __init__(self, simulation=None, snr_db=None, **changes):
        from ..dynamics import SimulationSettings

        sim = env_simulation() if simulation is None else simulation
        if not isinstance(sim, SimulationSettings):
            raise TypeError(f"simulation must be a SimulationSettings or None, got {type(sim).__name__} {sim!r}")
        if changes:
            sim = sim.replace(**changes)
        if sim.revolutions - sim.drop_revolutions < 1:
            raise ValueError(f"revolutions = {sim.revolutions!r} is outside the allowed range "
                             f"[drop_revolutions + 1 = {sim.drop_revolutions + 1:g}, inf): the features "
                             "need one whole revolution")
        object.__setattr__(self, "simulation", sim)
        object.__setattr__(self, "snr_db", T.check("snr_db", T.default("snr_db") if snr_db is None else snr_db))

    model = _through("model")
    fs = _through("fs")
    revolutions = _through("revolutions")
    drop_revolutions = _through("drop_revolutions")
    points_per_mesh = _through("points_per_mesh")
    n_slices = _through("n_slices")

    def as_dict(self) -> dict:
        """The flat record of these settings: :data:`MEASUREMENT_KEYS`, ``snr_db`` and any other changed field."""
        base = env_simulation().as_dict()
        sim = self.simulation.as_dict()
        out = {k: sim[k] for k in MEASUREMENT_KEYS}
        out.update({k: val for k, val in sim.items() if k not in out and val != base[k]})
        out["snr_db"] = self.snr_db
        return out


@functools.cache
def env_simulation():
    """The environment's :class:`gearbench.SimulationSettings` of one measurement (see :class:`MeasurementSettings`)."""
    from ..dynamics import SimulationSettings

    return SimulationSettings(fs=50e3, revolutions=6.0, points_per_mesh=50, accuracy_check="none")


def check_speeds(speeds_rpm, fs: float) -> tuple[float, ...]:
    """Validate pinion speeds (rpm): positive, fs / (rpm/60) an integer (synchronous averaging)."""
    out = []
    for s in speeds_rpm:
        s = v.positive("speeds_rpm", s)
        spr = fs * 60.0 / s
        if abs(spr - round(spr)) > 1e-9 * spr:
            raise ValueError(f"speeds_rpm = {s!r} is not allowed: fs / shaft frequency = {spr:.6g} must be "
                             f"an integer (fs = {fs:g} Hz); e.g. 2000, 2400 or 3000 rpm at 50 kHz")
        out.append(s)
    if not out:
        raise ValueError("speeds_rpm = () must hold at least one speed")
    return tuple(out)


def clean_signals(system, cracks, settings: MeasurementSettings) -> np.ndarray:
    """Noise-free pinion displacement yp (m), shape (len(cracks), n_samples), one simulator batch."""
    from ..dynamics import simulate

    recs = simulate(system, list(cracks), settings.simulation, parallel=len(cracks) > 1)
    x = np.stack([r.yp for r in recs])
    spr = round(float(settings.fs * 2 * math.pi / system.speed_p))
    n = (x.shape[1] // spr) * spr  # whole revolutions only
    return x[:, :n]


def noisy(x: np.ndarray, snr_db: float, z: np.ndarray) -> np.ndarray:
    """Add measurement noise of ``snr_db`` to records x: x + σ·z.

    x + σ·z with σ the noise level of ``snr_db`` per record (:func:`gearbench.signals.noise_std`)
    and z standard-normal samples (n_samples,) or (n_records, n_samples).
    """
    from ..signals import noise_std

    s = np.atleast_1d(noise_std(x, snr_db))
    return x + s[:, None] * z


def monitoring_features(x: np.ndarray, fs: float, speed_rpm: float, n_teeth: int,
                        names=DEFAULT_FEATURES) -> np.ndarray:
    """Features ``names`` of records x (n_records, n_samples): (n_records, len(names))."""
    from ..features import StandardFeatures

    f = StandardFeatures(fs=fs, shaft_frequency=speed_rpm / 60.0, n_teeth=n_teeth)
    f.fit(x[:1])  # fit only sets the NA4 baseline, which is not used: one record is enough
    all_names = list(f.get_feature_names_out())
    cols = [all_names.index(n) for n in names]
    return f.transform(x)[:, cols]


def available_features(n_teeth: int = 25) -> list[str]:
    """Names usable as observations (StandardFeatures without the NA4 baseline feature)."""
    from ..features import StandardFeatures

    f = StandardFeatures(fs=50e3, shaft_frequency=40.0, n_teeth=n_teeth)
    return [n for n in f._names() if n not in EXCLUDED_FEATURES]


#: Version of the bank file layout (arrays and metadata); bump when it changes.
BANK_FORMAT = "2"
_ARRAYS = ("values", "healthy_mean", "depths", "ops")


def _array_digest(arrays: dict) -> str:
    """SHA-256 over the names, dtypes, shapes and bytes of the bank's arrays (checked on read)."""
    h = hashlib.sha256()
    for name in _ARRAYS:
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
        h.update(a.tobytes())
    return h.hexdigest()


class FeatureBank:
    """Precomputed normalised features, shape (n_ops, n_depths, n_draws, n_features) (see module doc).

    Attributes: ``values`` (float64, normalised), ``healthy_mean`` (n_ops, n_features, raw units),
    ``depths`` (m), ``ops`` (n_ops, 2) = (speed rpm, load N m), ``feature_names``, ``key`` (hash of
    :meth:`spec`), ``spec`` (the metadata dict), ``path`` (cache file or None).
    """

    def __init__(self, values, healthy_mean, depths, ops, feature_names, key, path=None, spec=None):
        self.values = values
        self.healthy_mean = healthy_mean
        self.depths = depths
        self.ops = ops
        self.feature_names = tuple(feature_names)
        self.key = key
        self.path = path
        self.spec = spec

    @staticmethod
    def spec(system, growth, settings: MeasurementSettings, speeds_rpm, loads, n_depths: int,
             n_draws: int, feature_names, seed: int) -> dict:
        """Everything that determines the bank's content (JSON-ready).

        The cache key and the metadata stored in (and checked against) the file.

        The simulated signals are identified by the system, the simulation settings' digest (which holds
        ``SIMULATOR_VERSION``), the depth grid and the crack of each depth (scenario, angle, face width,
        critical depth); the features by ``FEATURES_VERSION`` and their names; the noise by the SNR, the
        number of draws and the seed; the operating points by the speeds and loads.
        """
        from ..features import FEATURES_VERSION

        sim = settings.simulation
        return {"format": BANK_FORMAT, "system": json.loads(json.dumps(asdict(system), default=str)),
                "simulation": json.loads(sim.canonical_json()), "simulation_digest": sim.digest(),
                "features_version": FEATURES_VERSION, "features": list(feature_names),
                "snr_db": settings.snr_db, "n_draws": int(n_draws), "seed": int(seed),
                "scenario": growth.scenario, "angle": growth.angle, "critical_depth": growth.critical_depth,
                "face_width": growth.face_width, "n_depths": int(n_depths),
                "speeds_rpm": [float(s) for s in speeds_rpm], "loads": [float(t) for t in loads]}

    @staticmethod
    def key_of(spec: dict) -> str:
        """First 16 hex digits of the SHA-256 of the canonical JSON of ``spec``."""
        return hashlib.sha256(json.dumps(spec, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:16]

    @classmethod
    def get(cls, system, growth, settings: MeasurementSettings, speeds_rpm, loads, *, n_depths: int = 53,
            n_draws: int = 128, feature_names=DEFAULT_FEATURES, seed: int = 0,
            cache_dir: str | os.PathLike | None = paths.DEFAULT_CACHE, progress: bool = True) -> FeatureBank:
        """The bank for these parameters: from memory, from ``cache_dir``, or built.

        From :data:`SHIPPED_BANKS` or ``cache_dir``: metadata and content digest checked; a stale, damaged or
        foreign file is rebuilt.  A built bank is cached atomically.  ``cache_dir``: a folder, None (memory
        only) or :data:`gearbench.paths.DEFAULT_CACHE` (``<cache folder>/envs``, :func:`gearbench.paths.cache_dir`).
        Building (one simulation per operating point and depth, about a minute for the default environment on
        two cores) is announced at WARNING level, naming the bank and where it goes, so it is never silent.
        """
        spec = cls.spec(system, growth, settings, speeds_rpm, loads, n_depths, n_draws, feature_names, seed)
        key = cls.key_of(spec)
        if key in _BANKS:
            return _BANKS[key]
        shipped = SHIPPED_BANKS / f"featurebank-{key}.npz"
        if shipped.exists():
            try:
                _BANKS[key] = cls.load(shipped, spec)
                return _BANKS[key]
            except Exception as exc:  # a stale shipped file is not used
                log.info("shipped feature bank %s not used (%s)", shipped, exc)
        cache_dir = paths.cache_or(cache_dir, "envs")
        path = Path(cache_dir) / f"featurebank-{key}.npz" if cache_dir is not None else None
        bank = None
        if path is not None and path.exists():
            try:
                bank = cls.load(path, spec)
            except Exception as exc:  # any unreadable or stale file is rebuilt, never used
                log.warning("feature bank %s not used (%s): rebuilding", path, exc)
        if bank is None:
            log.warning("building feature bank %s: %d simulations (%d operating points x %d depths), then %d noise "
                        "draws each; cached to %s", key, len(speeds_rpm) * len(loads) * n_depths,
                        len(speeds_rpm) * len(loads), n_depths, n_draws,
                        path if path is not None else "memory only (cache_dir=None)")
            bank = cls.build(system, growth, settings, speeds_rpm, loads, n_depths=n_depths, n_draws=n_draws,
                             feature_names=feature_names, seed=seed, key=key, progress=progress)
            bank.spec = spec
            if path is not None:
                bank.save(path)
                log.info("feature bank written to %s", path)
        _BANKS[key] = bank
        return bank

    def save(self, path) -> None:
        """Write the bank to ``path`` (.npz of plain arrays + its metadata and content digest), atomically."""
        arrays = {n: getattr(self, n) for n in ("values", "healthy_mean", "depths", "ops")}
        meta = {"spec": self.spec, "key": self.key, "content_sha256": _array_digest(arrays)}
        path = Path(path)
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays, metadata=np.array(json.dumps(meta, sort_keys=True)))
        self.path = path

    @classmethod
    def load(cls, path, spec: dict) -> FeatureBank:
        """Read a bank written by :meth:`save` and check it is the bank of ``spec``.

        ``ValueError`` when the metadata differ from ``spec`` (a stale or foreign file), when an array has
        the wrong shape, or when the content digest does not match (damaged bytes); read errors of a
        truncated or damaged file propagate.  Nothing is unpickled (``allow_pickle=False``).
        """
        from .._untrusted import read_npz

        z = read_npz(path, "feature bank", max_bytes=4 << 30)  # sizes checked before anything is allocated
        missing = sorted({*_ARRAYS, "metadata"} - set(z))
        if missing:
            raise ValueError(f"feature bank {path}: missing arrays {missing}")
        meta = json.loads(str(z["metadata"][()]))
        arrays = {n: z[n] for n in _ARRAYS}
        if not isinstance(meta, dict) or meta.get("spec") != json.loads(json.dumps(spec)):
            raise ValueError(f"feature bank {path}: its metadata are not those of the requested bank (stale)")
        n_ops = len(spec["speeds_rpm"]) * len(spec["loads"])
        nf = len(spec["features"])
        want = {"values": (n_ops, spec["n_depths"], spec["n_draws"], nf), "healthy_mean": (n_ops, nf),
                "depths": (spec["n_depths"],), "ops": (n_ops, 2)}
        for name, shape in want.items():
            a = arrays[name]
            if a.shape != shape or a.dtype != np.float64:
                raise ValueError(f"feature bank {path}: {name} has shape {a.shape} {a.dtype}, expected "
                                 f"{shape} float64")
        if meta.get("content_sha256") != _array_digest(arrays):
            raise ValueError(f"feature bank {path}: content digest mismatch (damaged file)")
        if not np.all(np.isfinite(arrays["values"])):
            raise ValueError(f"feature bank {path}: non-finite feature values")
        return cls(arrays["values"], arrays["healthy_mean"], arrays["depths"], arrays["ops"], spec["features"],
                   cls.key_of(spec), Path(path), spec)

    @classmethod
    def build(cls, system, growth, settings, speeds_rpm, loads, *, n_depths, n_draws, feature_names, seed,
              key="", progress=True) -> FeatureBank:
        """Simulate and featurise the bank (see module doc)."""
        from tqdm.auto import tqdm

        depths = np.linspace(0.0, growth.critical_depth, n_depths)
        cracks = [growth.crack(d) for d in depths]
        ops = np.array([(s, t) for s in speeds_rpm for t in loads], dtype=float)
        nf = len(feature_names)
        values = np.empty((len(ops), n_depths, n_draws, nf))
        healthy = np.empty((len(ops), nf))
        for o in tqdm(range(len(ops)), desc="feature bank (operating points)", disable=not progress):
            speed, load = ops[o]
            sysop = system.with_(speed_p=speed * 2 * math.pi / 60.0, load_torque=float(load))
            x = clean_signals(sysop, cracks, settings)
            rng = np.random.default_rng([seed, o])
            z = rng.standard_normal((n_draws, x.shape[1]))
            feats = np.empty((n_depths, n_draws, nf))
            for d in range(n_depths):
                xd = noisy(np.repeat(x[d:d + 1], n_draws, axis=0), settings.snr_db, z)
                feats[d] = monitoring_features(xd, settings.fs, speed, system.pinion.n_teeth, feature_names)
            if not np.all(np.isfinite(feats)):
                raise ValueError(f"feature bank: non-finite features at operating point {speed:g} rpm, "
                                 f"{load:g} N m")
            healthy[o] = feats[0].mean(axis=0)
            values[o] = feats / healthy[o]
        return cls(values, healthy, depths, ops, feature_names, key)
