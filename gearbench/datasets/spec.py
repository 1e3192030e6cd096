"""Dataset specifications: what decides the bytes of a dataset, validated, and its content hash."""

from __future__ import annotations

import hashlib
import json
import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .. import _settings as T
from .. import crack as crack_mod
from .. import presets
from ..dynamics.settings import SNR_DB_RANGE, SimulationSettings

#: allowed pinion speeds of a dataset (rpm): presets.SPEED_RANGE (rad/s) in rpm
SPEED_RANGE_RPM = tuple(w * 60.0 / (2 * math.pi) for w in presets.SPEED_RANGE)
#: revolutions dropped in the field tier (the transient from the exact static state; see tests/test_sensors_dynamics.py)
FIELD_DROP_REVOLUTIONS = 0.5


class CrackVariability(BaseModel):
    """Ranges [low, high] of the crack geometry each unit draws (uniformly, once per unit).

    * ``start_tangent_deg``: the crack mouth is the fillet point whose tangent makes this angle with the
      tooth centre line (:func:`gearbench.crack.crack_mouth`); centred on ISO 6336-3:2019's critical
      section of external gears (30°), ± 5° (a choice: the width the FEM table covers);
    * ``angle_deg``: the crack angle αc to the centre line, centred on the 70° of Chen & Shao (2011) and
      every scenario study of the seed, ± 5° (a choice, the FEM table's range);
    * ``length_per_depth``: the depth profile of the ``depth_and_length`` crack, Wc = k·q0 until it spans
      the face width (Paper I: k = 25), ± 20 % (a choice).
    The other scenarios keep their profiles (their definition).  Equal ends: no variation.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    start_tangent_deg: tuple[float, float] = (25.0, 35.0)
    angle_deg: tuple[float, float] = (65.0, 75.0)
    length_per_depth: tuple[float, float] = (20.0, 30.0)

    @model_validator(mode="after")
    def _ordered(self):
        for name, lo, hi in (("start_tangent_deg", 0.0, 90.0), ("angle_deg", 0.0, 90.0),
                             ("length_per_depth", 0.0, 1000.0)):
            a, b = getattr(self, name)
            if not (lo < a <= b < hi) or not (math.isfinite(a) and math.isfinite(b)):
                raise ValueError(f"variability.crack.{name} = {[a, b]!r} is outside the allowed range: "
                                 f"{lo:g} < low <= high < {hi:g}")
        return self


class Variability(BaseModel):
    """Variability: coefficients of variation of log-normal factors (−) and the crack ranges.

    Unit to unit: bearings, mesh damping, Young's modulus, tooth-to-tooth stiffness, crack geometry.
    Recording to recording (every recording is its own simulation, :func:`gearbench.datasets.units.simulate_shard`):
    ``recording_load_cv``, the spread of a recording's mean load about its shard's nominal load (a rig's load
    control repeats its set point within a few per cent; a decision, not a thesis number), and the start angle
    (``random_phase``).  So no two healthy recordings of a unit share a noise-free signal.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    bearing_stiffness_cv: float = Field(0.05, ge=0, le=0.5)
    bearing_damping_cv: float = Field(0.10, ge=0, le=0.5)
    mesh_damping_cv: float = Field(0.10, ge=0, le=0.5)
    youngs_modulus_cv: float = Field(0.02, ge=0, le=0.2)
    tooth_stiffness_cv: float = Field(0.01, ge=0, le=0.2)
    recording_load_cv: float = Field(0.02, ge=0, le=0.2)
    random_phase: bool = True
    crack: CrackVariability = CrackVariability()


class SensorSpec(BaseModel):
    """A housing accelerometer of the field tier: at the pinion ("p") or gear ("g") bearing.

    ``direction_deg`` from the x axis (perpendicular to the line of action) towards the line of action (90°).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(pattern=r"^[A-Za-z0-9_]+$")
    bearing: Literal["p", "g"] = "p"
    direction_deg: float = Field(90.0, ge=-360.0, le=360.0, allow_inf_nan=False)


class FieldSettings(BaseModel):
    """The field tier: what a housing accelerometer records (see :mod:`gearbench.sensors`).

    Ranges are [lo, hi] pairs drawn uniformly per simulation; percentages of the nominal value.
    ``snr_db`` of the spec is, in this tier, the ratio of the gear vibration at the first sensor to
    the coloured background vibration.  Stored signals: one row per recording holding the sensor
    channels (m/s²) and then the tachometer channel (V), each ``revolutions × samples_per_rev`` long.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    grade: int = Field(7, ge=1, le=11, description="ISO 1328-1:2013 flank tolerance class")
    oversample: int = Field(4, ge=2, le=16, description="dynamics rate / ADC rate")
    sensors: list[SensorSpec] = Field(default_factory=lambda: [SensorSpec(name="pinion_loa")], min_length=1,
                                      max_length=8)
    drift_pct: tuple[float, float] = (-0.3, 0.3)
    ramp_pct: tuple[float, float] = (-0.2, 0.2)
    speed_fluct_pct: tuple[float, float] = (0.05, 0.5)
    speed_fluct_hz: tuple[float, float] = (0.2, 4.0)
    slip_pct: tuple[float, float] = (0.5, 4.0)
    load_fluct_pct: tuple[float, float] = (0.0, 10.0)
    load_fluct_hz: tuple[float, float] = (0.1, 2.0)
    sensitivity_mv_per_g: float = Field(100.0, gt=0, le=10000, allow_inf_nan=False)
    mounted_resonance_hz: float = Field(28e3, gt=0, le=1e6, allow_inf_nan=False)
    adc_bits: int = Field(24, ge=8, le=32)
    adc_range_v: float = Field(5.0, gt=0, le=1000, allow_inf_nan=False)
    electrical_noise_uv: float = Field(20.0, ge=0, le=1e6, allow_inf_nan=False)
    tacho_jitter_us: float = Field(2.0, ge=0, le=1e4, allow_inf_nan=False)
    line_hz: float = Field(50.0, gt=0, le=1000, allow_inf_nan=False)
    line_amplitude_mv: float = Field(0.0, ge=0, le=1e4, allow_inf_nan=False)
    housing_freq_cv: float = Field(0.05, ge=0, le=0.5)
    housing_damping_cv: float = Field(0.2, ge=0, le=0.5)
    housing_shape_cv: float = Field(0.2, ge=0, le=0.5)

    @field_validator("drift_pct", "ramp_pct", "speed_fluct_pct", "speed_fluct_hz", "slip_pct", "load_fluct_pct",
                     "load_fluct_hz")
    @classmethod
    def _ranges(cls, v, info):
        lim = {"drift_pct": (-10, 10), "ramp_pct": (-10, 10), "speed_fluct_pct": (0, 10), "speed_fluct_hz": (0, 100),
               "slip_pct": (0, 10), "load_fluct_pct": (0, 50), "load_fluct_hz": (0, 100)}[info.field_name]
        lo, hi = v
        if not (math.isfinite(lo) and math.isfinite(hi) and lim[0] <= lo <= hi <= lim[1]):
            raise ValueError(f"{info.field_name} = {list(v)} must be [lo, hi] with {lim[0]} <= lo <= hi <= {lim[1]}")
        return v

    def config(self, fs: float):
        """The :class:`gearbench.sensors.pipeline.FieldConfig` of these settings at the ADC rate ``fs`` (Hz)."""
        from ..sensors.chain import ChainSettings
        from ..sensors.operating import OperatingRanges
        from ..sensors.pipeline import FieldConfig
        from ..sensors.transfer import Sensor

        chain = ChainSettings(fs=fs, sensitivity=self.sensitivity_mv_per_g * 1e-3 / 9.80665,
                              mounted_resonance=self.mounted_resonance_hz, adc_range=self.adc_range_v,
                              adc_bits=self.adc_bits, electrical_rms=max(self.electrical_noise_uv * 1e-6, 1e-300),
                              tacho_jitter=max(self.tacho_jitter_us * 1e-6, 1e-300), line_hz=self.line_hz,
                              line_amplitude=max(self.line_amplitude_mv * 1e-3, 1e-300))
        ranges = OperatingRanges(drift_pct=self.drift_pct, ramp_pct=self.ramp_pct, speed_fluct_pct=self.speed_fluct_pct,
                                 speed_fluct_hz=self.speed_fluct_hz, slip_pct=self.slip_pct,
                                 load_fluct_pct=self.load_fluct_pct, load_fluct_hz=self.load_fluct_hz)
        sensors = tuple(Sensor(s.name, s.bearing, math.radians(s.direction_deg)) for s in self.sensors)
        return FieldConfig(grade=self.grade, oversample=self.oversample, sensors=sensors, ranges=ranges, chain=chain,
                           housing_freq_cv=self.housing_freq_cv, housing_damping_cv=self.housing_damping_cv,
                           housing_shape_cv=self.housing_shape_cv)


class DatasetSpec(BaseModel):
    """Declaration of a simulated dataset (SI units except where the field name says otherwise).

    ``tier``: "ideal" (the pinion displacement yp at constant speed with white noise, the default) or
    "field" (housing accelerometers and a tachometer at fluctuating speed, with manufacturing errors,
    declared by the ``field`` block; ``fs`` is then the ADC rate, one of 12.8, 25.6, 51.2 kHz).
    An ideal spec's canonical JSON (hence its hash) is exactly that of a spec without these fields.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    version: int = Field(1, ge=1)
    preset: Literal["A", "B"] = "A"
    model: Literal[T.MODELS] = T.TABLE["model"].pydantic_field()
    method: Literal[T.METHODS] = T.TABLE["method"].pydantic_field()
    scenarios: list[Literal["uniform", "parabolic_depth", "parabolic_length", "depth_and_length"]] = Field(
        min_length=1)
    depths_mm: list[float] = Field(min_length=2)
    speeds_rpm: list[float] = Field(min_length=1)
    loads_nm: list[float] = Field(min_length=1)
    snr_db: list[float] = Field(min_length=1)
    draws: int = Field(1, ge=1, le=1000)
    units: int = Field(6, ge=3, le=1000)
    revolutions: int = T.TABLE["dataset.revolutions"].pydantic_field()
    fs: float = T.TABLE["dataset.fs"].pydantic_field()
    points_per_mesh: int = T.TABLE["points_per_mesh"].pydantic_field()
    n_slices: int = T.TABLE["n_slices"].pydantic_field()
    variability: Variability = Variability()
    seed: int = Field(0, ge=0)
    tier: Literal["ideal", "field"] = "ideal"
    field: FieldSettings | None = None

    @model_validator(mode="before")
    @classmethod
    def _field_block(cls, data):
        if isinstance(data, dict) and data.get("tier") == "field" and data.get("field") is None:
            data = {**data, "field": {}}
        return data

    @model_validator(mode="after")
    def _tier(self):
        if self.tier == "ideal" and self.field is not None:
            raise ValueError("field: a field block needs tier = 'field' (the ideal tier has no sensor chain)")
        if self.tier == "field":
            from ..sensors.chain import STANDARD_RATES

            if self.fs not in STANDARD_RATES:
                raise ValueError(f"fs = {self.fs!r} Hz: the field tier records at a standard ADC rate, one of "
                                 f"{list(STANDARD_RATES)}")
        return self

    @field_validator("depths_mm")
    @classmethod
    def _depths(cls, v):
        if any((not math.isfinite(d)) or d < 0 for d in v):
            raise ValueError(f"depths_mm must be finite and >= 0, got {v}")
        if 0.0 not in v:
            raise ValueError("depths_mm must contain 0 (the healthy recordings)")
        if len(set(v)) != len(v):
            raise ValueError(f"depths_mm has repeated values: {v}")
        return sorted(v)

    @field_validator("loads_nm")
    @classmethod
    def _positive(cls, v, info):
        if any((not math.isfinite(x)) or x <= 0 for x in v):
            raise ValueError(f"{info.field_name} must be finite and > 0, got {v}")
        system = presets.get(info.data.get("preset", "A"))
        for x in v:  # an upper bound from the contact stress of the preset's gears
            presets.check_load_torque(info.field_name, x, system.pair, system.material)
        return v

    @field_validator("speeds_rpm")
    @classmethod
    def _speeds(cls, v):
        lo, hi = SPEED_RANGE_RPM
        bad = [x for x in v if not (math.isfinite(x) and lo <= x <= hi)]
        if bad:
            raise ValueError(f"speeds_rpm values must lie in [{lo:.6g}, {hi:.6g}] rpm, got {bad}")
        return v

    @field_validator("snr_db")
    @classmethod
    def _snr(cls, v):
        lo, hi = SNR_DB_RANGE
        if any((not math.isfinite(x)) or not lo <= x <= hi for x in v):
            raise ValueError(f"snr_db values must lie in [{lo:g}, {hi:g}] dB, got {v}")
        return v

    @model_validator(mode="after")
    def _integer_revolution(self):
        for sp in self.speeds_rpm:
            spr = self.fs * 60.0 / sp
            if abs(spr - round(spr)) > 1e-6 * spr:
                raise ValueError(f"speeds_rpm: fs / shaft frequency = {spr:.4f} samples per revolution at "
                                 f"{sp} rpm must be an integer (synchronous averaging needs it)")
        return self

    @model_validator(mode="after")
    def _below_nyquist(self):
        """Check that the highest frequency of the standard features lies below fs/2 at every speed.

        The highest frequency the standard features look at, the last sideband of the last mesh
        harmonic (n_harmonics·Z + n_sidebands)·f_shaft of :class:`gearbench.features.StandardFeatures`,
        must lie below fs/2 at every speed (so must the mesh frequency itself).
        """
        import inspect

        from ..features import StandardFeatures

        par = inspect.signature(StandardFeatures).parameters
        h, k = par["n_harmonics"].default, par["n_sidebands"].default
        z = presets.get(self.preset).pinion.n_teeth
        for sp in self.speeds_rpm:
            top = (h * z + k) * sp / 60.0
            if top >= self.fs / 2:
                raise ValueError(f"speeds_rpm: at {sp} rpm the features need {top:.6g} Hz (sideband {k} of mesh "
                                 f"harmonic {h}), above fs/2 = {self.fs / 2:.6g} Hz; the allowed range is speeds "
                                 f"below {60.0 * self.fs / 2 / (h * z + k):.6g} rpm at this fs (or raise fs)")
        return self

    @model_validator(mode="after")
    def _fits_the_tooth(self):
        """Every crack of the spec, at the corners of the crack ranges, lies in the metal and fits the method."""
        import itertools

        from ..stiffness.tooth import ToothBeam

        system = presets.get(self.preset)
        w = system.pinion.face_width
        cv = self.variability.crack
        for tau, ang, k in itertools.product(cv.start_tangent_deg, cv.angle_deg, cv.length_per_depth):
            start = math.radians(tau)
            hc = ToothBeam.of(system.pinion, system.root_model, start).h_crack   # the PEM's hc, as in mesh_stiffness
            for sc in self.scenarios:
                for d in self.depths_mm:
                    if d == 0:
                        continue
                    crack = crack_mod.along(sc, d * 1e-3, face_width=w, angle=math.radians(ang), length_per_depth=k)
                    crack_mod.crack_path(system.pinion, crack, start)
                    if self.method != "fem":
                        crack.check_against(w, hc)
        if self.method == "fem":
            from ..stiffness.fem_table import table_for

            top = table_for(system).max_depth
            if max(self.depths_mm) * 1e-3 > top * (1 + 1e-9):
                raise ValueError(f"depths_mm: {max(self.depths_mm)!r} mm is outside the allowed range [0, "
                                 f"{top * 1e3:.6g}] mm of the FEM table of preset {self.preset} (method 'fem')")
        return self

    # -- identity --------------------------------------------------------------------------
    def canonical_json(self) -> str:
        """Canonical JSON of the spec (sorted keys, no spaces): the input of its content hash.

        The ideal tier leaves out ``tier`` and ``field``: its JSON is the one of the specs before the tiers.
        """
        d = self.model_dump(mode="json")
        if self.tier == "ideal":
            del d["tier"], d["field"]
        return json.dumps(d, sort_keys=True, separators=(",", ":"))

    @property
    def channels_per_record(self) -> int:
        """Channels stored per recording: 1 (ideal: yp), sensors + tachometer (field)."""
        return 1 if self.tier == "ideal" else len(self.field.sensors) + 1

    def field_margin_revolutions(self) -> float:
        """Revolutions simulated after the kept ones in the field tier (END_MARGIN_S at the fastest speed)."""
        from ..sensors.pipeline import END_MARGIN_S

        return math.ceil(END_MARGIN_S * max(self.speeds_rpm) / 60.0 * 20.0) / 20.0

    def simulation_settings(self) -> SimulationSettings:
        """Settings of the noise-free simulation of one shard.

        ``revolutions`` kept, one more for the random phase (when on) and one dropped transient
        revolution (the rest of the settings: the simulator's defaults, e.g. the periodic steady state
        repeated once reached).  Field tier: see the comment in the code.
        """
        extra = 1 if self.variability.random_phase else 0
        if self.tier == "field":
            # the field tier: the dynamics at oversample × the ADC rate, every revolution integrated (not
            # periodic), from the exact static state at t = 0 (gearbench.dynamics.field.initial_states) so
            # that half a revolution is dropped (FIELD_DROP_REVOLUTIONS), a margin after the kept revolutions
            # (the housing response's end effect)
            return SimulationSettings(model=self.model, method=self.method,
                                      revolutions=(self.revolutions + extra + FIELD_DROP_REVOLUTIONS
                                                   + self.field_margin_revolutions()),
                                      drop_revolutions=FIELD_DROP_REVOLUTIONS, fs=self.fs * self.field.oversample,
                                      points_per_mesh=self.points_per_mesh, n_slices=self.n_slices,
                                      accuracy_check="none", steady_state_tol=None)
        return SimulationSettings(model=self.model, method=self.method, revolutions=self.revolutions + extra + 1,
                                  drop_revolutions=1, fs=self.fs, points_per_mesh=self.points_per_mesh,
                                  n_slices=self.n_slices)

    def content_hash(self) -> str:
        """SHA-256 of the canonical spec and the digest of its simulation settings.

        The digest of the simulation settings holds ``SIMULATOR_VERSION``.
        """
        h = hashlib.sha256()
        h.update(self.canonical_json().encode())
        h.update(self.simulation_settings().digest().encode())
        return h.hexdigest()

    @property
    def folder_name(self) -> str:
        """Dataset folder name: ``<name>-<first 12 hex digits of the content hash>``."""
        return f"{self.name}-{self.content_hash()[:12]}"

    # -- layout ----------------------------------------------------------------------------
    def shards(self) -> list[tuple[int, float, float]]:
        """(unit, speed_rpm, load_nm) of every shard, in build order."""
        return [(u, s, l) for u in range(self.units) for s in self.speeds_rpm for l in self.loads_nm]

    @property
    def records_per_shard(self) -> int:
        """Records per shard: scenarios × depths × SNRs × draws."""
        return len(self.scenarios) * len(self.depths_mm) * len(self.snr_db) * self.draws

    @property
    def n_records(self) -> int:
        """Records of the whole dataset: shards × records per shard."""
        return len(self.shards()) * self.records_per_shard

    def samples_per_revolution(self, speed_rpm: float) -> int:
        """Samples per pinion revolution at ``speed_rpm``: fs·60/speed rounded to an integer."""
        return round(float(self.fs * 60.0 / speed_rpm))


def load_spec(path) -> DatasetSpec:
    """Read and validate a dataset spec from a TOML file (a ``[dataset]`` table or the top level)."""
    from .._io import validated_toml

    return validated_toml(path, DatasetSpec, "dataset spec", table="dataset")
