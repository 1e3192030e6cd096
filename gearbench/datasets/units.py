"""Simulated gearboxes (units) and the simulation of one shard (unit, speed, load)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import crack as crack_mod
from .. import presets
from ..stiffness import mesh_stiffness
from .spec import DatasetSpec


# -- one unit ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Unit:
    """Variability factors of one simulated gearbox."""

    index: int
    bearing_stiffness: float
    bearing_damping: float
    mesh_damping: float
    youngs_modulus: float
    tooth_factors: tuple
    crack_start: float = math.radians(30.0)
    crack_angle: float = crack_mod.DEFAULT_ANGLE
    length_per_depth: float = crack_mod.LENGTH_PER_DEPTH

    def crack(self, scenario: str, depth: float, face_width: float):
        """The crack of ``scenario`` at progress ``depth`` (m) with the unit's angle and depth profile."""
        return crack_mod.along(scenario, depth, face_width=face_width, angle=self.crack_angle,
                               length_per_depth=self.length_per_depth)

    def system(self, spec: DatasetSpec, speed_rpm: float, load_nm: float):
        """Gear system of this unit at ``speed_rpm`` (rpm) and ``load_nm`` (N m): the preset with its factors."""
        base = presets.get(spec.preset)
        mat = base.material
        from ..presets import Material

        cm = base.mesh_damping
        return base.with_(
            material=Material(mat.youngs_modulus * self.youngs_modulus, mat.poisson_ratio, mat.density),
            bearing_stiffness_p=base.bearing_stiffness_p * self.bearing_stiffness,
            bearing_stiffness_g=base.bearing_stiffness_g * self.bearing_stiffness,
            bearing_damping_p=base.bearing_damping_p * self.bearing_damping,
            bearing_damping_g=base.bearing_damping_g * self.bearing_damping,
            mesh_damping=None if cm is None else cm * self.mesh_damping,
            mesh_damping_ratio=base.mesh_damping_ratio * self.mesh_damping, crack_start=self.crack_start,
            speed_p=speed_rpm * 2 * math.pi / 60.0, load_torque=load_nm, name=f"{spec.preset}-unit{self.index}")


def _lognormal(rng, cv: float) -> float:
    if cv == 0:
        return 1.0
    sigma = math.sqrt(math.log1p(cv * cv))
    return float(math.exp(rng.normal(-0.5 * sigma * sigma, sigma)))


def make_unit(spec: DatasetSpec, index: int) -> Unit:
    """Draw unit ``index`` (seeded by the spec seed and the index only)."""
    rng = np.random.default_rng([spec.seed, 7919, index])
    v = spec.variability
    n1 = presets.get(spec.preset).pinion.n_teeth
    factors = tuple(float(f) for f in (np.exp(rng.normal(0.0, v.tooth_stiffness_cv, n1))
                                       if v.tooth_stiffness_cv > 0 else np.ones(n1)))
    # the crack geometry from its own stream, so the dynamic factors above do not depend on it
    crng = np.random.default_rng([spec.seed, 7927, index])
    cv = v.crack
    tau, ang, k = (float(crng.uniform(*r)) if r[1] > r[0] else float(r[0])
                   for r in (cv.start_tangent_deg, cv.angle_deg, cv.length_per_depth))
    return Unit(index, _lognormal(rng, v.bearing_stiffness_cv), _lognormal(rng, v.bearing_damping_cv),
                _lognormal(rng, v.mesh_damping_cv), _lognormal(rng, v.youngs_modulus_cv), factors,
                crack_start=math.radians(tau), crack_angle=math.radians(ang), length_per_depth=k)


# -- building one shard ----------------------------------------------------------------------
def with_tooth_factors(ms, factors):
    """Scale each pinion tooth's pair stiffness by its factor (tooth-to-tooth deviations).

    Small deviations of profile and pitch between the teeth of a real gear make each tooth pair a
    little stiffer or softer; the unit's factors emulate that, so that a healthy unit already has
    a once-per-revolution signature that a crack detector must not mistake for a crack.
    """
    from dataclasses import replace

    f = np.asarray(factors, dtype=float)[ms.tooth]  # (n, slots)
    pair = ms.pair_stiffness * f[None]
    return replace(ms, pair_stiffness=pair, km=pair.sum(axis=2))


def shard_cases(spec: DatasetSpec, shard: int):
    """(system, cracks, labels) of one shard.

    Its unit's gear system at its speed and load, the crack of every (scenario, progress) of the spec (None
    for progress 0) and the (scenario, progress_mm) labels.
    """
    unit_index, speed, load = spec.shards()[shard]
    unit = make_unit(spec, unit_index)
    system = unit.system(spec, speed, load)
    w = system.pinion.face_width
    cracks, labels = [], []
    for sc in spec.scenarios:
        for d in spec.depths_mm:
            cracks.append(None if d == 0 else unit.crack(sc, d * 1e-3, w))
            labels.append((sc, d))
    return system, cracks, labels


def crack_columns(crack, face_width: float, reference_thickness: float, scenario_angle: float,
                  unit: Unit | None = None, pinion=None) -> dict:
    """The physical-crack columns of a record (see the module doc) of ``crack`` (None: healthy).

    With the ``unit`` and the ``pinion`` (a Gear): the unit's crack geometry too — the start tangent, the
    mouth radius on the fillet, the path checked in the metal (:func:`gearbench.crack.crack_path`), so
    ``depth_mm`` is the depth in the metal; a healthy record carries the geometry its unit's crack has.
    """
    geo = {}
    if unit is not None:
        mouth = crack_mod.crack_mouth(pinion, unit.crack_start)
        geo = {"crack_start_tangent_deg": math.degrees(unit.crack_start), "crack_mouth_radius_mm": mouth.radius * 1e3,
               "crack_length_per_depth": unit.length_per_depth}
        scenario_angle = unit.crack_angle
    if crack is None:
        return {"depth_mm": 0.0, "crack_length_mm": 0.0, "crack_end_depth_mm": 0.0,
                "crack_angle_deg": math.degrees(scenario_angle), "crack_level_pct": 0.0, "cracked": False, **geo}
    if unit is not None:
        crack_mod.crack_path(pinion, crack, unit.crack_start)
    wc = crack.length_at(face_width)
    return {"depth_mm": crack.depth * 1e3, "crack_length_mm": wc * 1e3,
            "crack_end_depth_mm": crack.end_depth_at(face_width) * 1e3,
            "crack_angle_deg": math.degrees(crack.angle), "crack_level_pct": crack.level(reference_thickness),
            "cracked": bool(crack.depth > 0 and wc > 0), **geo}


def recording_loads(spec: DatasetSpec, shard: int) -> np.ndarray:
    """Mean load torque (N m) of every recording of a shard, in record order.

    ``L_k = L0 · f_k``, ``f_k`` log-normal of mean 1 and coefficient of variation
    ``variability.recording_load_cv`` (from the shard's own stream ``[seed, 104759, shard]``).
    """
    load = spec.shards()[shard][2]
    rng = np.random.default_rng([spec.seed, 104759, shard])
    return np.array([load * _lognormal(rng, spec.variability.recording_load_cv)
                     for _ in range(spec.records_per_shard)])


def simulate_shard(spec: DatasetSpec, shard: int, *, parallel: bool = True):
    """Signals (float32, records × samples) and metadata rows of one shard: a pure function.

    Every recording is its own run: its (scenario, depth)'s crack on the unit's gears, at its own mean load
    (:func:`recording_loads`), from its own start angle, with its own noise.  So no two recordings share a
    noise-free signal, also not the healthy ones of different scenarios (one healthy case per scenario), and
    a unit's healthy recordings vary as a rig's repeated measurements do, not only by the noise.  The ideal
    tier's model is linear in the load torque (Km does not depend on it; the forcing and the static state
    are proportional to it; no contact loss, Km looked up at the nominal angle), so the run at load ``L_k``
    is the nominal-load run of its case times ``L_k / L0``, exactly: one batched simulation of the cases,
    then scaled (``tests/test_datasets_records.py`` re-simulates every recording at its own load).
    """
    if spec.tier == "field":
        return simulate_field_shard(spec, shard, parallel=parallel)
    from ..dynamics import simulate
    from ..signals import add_noise

    unit_index, speed, load = spec.shards()[shard]
    system, cracks, labels = shard_cases(spec, shard)
    unit = make_unit(spec, unit_index)
    spr = spec.samples_per_revolution(speed)
    extra = 1 if spec.variability.random_phase else 0
    settings = spec.simulation_settings()
    if settings.angle_feedback:  # Km at the perturbed angle: no longer linear in the load
        raise RuntimeError("the ideal tier's load scaling needs angle_feedback = False")
    ms = with_tooth_factors(mesh_stiffness(system, cracks, settings.stiffness), unit.tooth_factors)
    records = simulate(system, cracks, settings, stiffness=ms, parallel=parallel)
    loads = recording_loads(spec, shard)
    n_keep = spec.revolutions * spr
    rng = np.random.default_rng([spec.seed, 104729, shard])
    signals = np.empty((spec.records_per_shard, n_keep), dtype=np.float32)
    rows = []
    k = 0
    w = system.pinion.face_width
    ref = presets.get(spec.preset).crack_reference_thickness
    for (sc, d), crack, rec in zip(labels, cracks, records, strict=True):
        physical = crack_columns(crack, w, ref, crack_mod.DEFAULT_ANGLE, unit, system.pinion)
        for snr in spec.snr_db:
            for draw in range(spec.draws):
                offset = int(rng.integers(0, spr)) if extra else 0
                x = np.asarray(rec.yp[offset:offset + n_keep], dtype=float)
                if x.size != n_keep:
                    raise RuntimeError(f"simulated record too short: {x.size} < {n_keep}")
                x = x * (loads[k] / load)  # the linear model at the recording's load (exactly x at CV 0)
                signals[k] = add_noise(x, snr, rng).astype(np.float32)
                start_angle = float(rec.angle[offset])
                rows.append({
                    "shard": shard, "row": k, "unit": unit_index, "speed_rpm": speed, "load_nm": load,
                    "recording_load_nm": float(loads[k]),
                    "scenario": sc, "progress_mm": d, **physical, "snr_db": snr, "draw": draw,
                    "start_angle": start_angle, "samples_per_rev": spr, "fs": spec.fs,
                })
                k += 1
    return signals, rows


def simulate_field_shard(spec: DatasetSpec, shard: int, *, parallel: bool = True):
    """Field tier: signals (float32, records × channels·samples) and metadata rows of one shard.

    Every recording is its own dynamics run (as in the ideal tier, :func:`simulate_shard`): its crack on the
    unit's gears at its own mean load (:func:`recording_loads`) and its own speed and load profile (drawn from
    ``[seed, 104743, shard, k]`` for recording k), then the acquisition chain with its own background,
    electrical noise and pulse jitter, starting at a random sample of the first kept revolution.  The unit's
    gear deviations and housing are drawn from the unit's seed (the same in every recording).  A row holds
    the sensor channels (m/s²) and then the tachometer (V), each ``revolutions × samples_per_rev`` samples.
    """
    from ..sensors import pipeline

    unit_index, speed, load = spec.shards()[shard]
    system, cracks, labels = shard_cases(spec, shard)
    unit = make_unit(spec, unit_index)
    cfg = spec.field.config(spec.fs)
    spr = spec.samples_per_revolution(speed)
    extra = 1 if spec.variability.random_phase else 0
    settings = spec.simulation_settings()
    ms = with_tooth_factors(mesh_stiffness(system, cracks, settings.stiffness), unit.tooth_factors)
    loads = recording_loads(spec, shard)
    n_win = spec.revolutions * spr
    rng = np.random.default_rng([spec.seed, 104729, shard])
    n_ch = spec.channels_per_record
    signals = np.empty((spec.records_per_shard, n_ch * n_win), dtype=np.float32)
    names = ",".join([s.name for s in cfg.sensors] + ["tacho"])
    rows = []
    k = 0
    w = system.pinion.face_width
    ref = presets.get(spec.preset).crack_reference_thickness
    for c, ((sc, d), crack) in enumerate(zip(labels, cracks, strict=True)):
        physical = crack_columns(crack, w, ref, crack_mod.DEFAULT_ANGLE, unit, system.pinion)
        ms_c = ms.case(c)
        for snr in spec.snr_db:
            for draw in range(spec.draws):
                fr = pipeline.run(system.with_(load_torque=float(loads[k])), [crack], ms_c, settings, cfg,
                                  np.random.default_rng([spec.seed, 7927, unit_index]),
                                  np.random.default_rng([spec.seed, 104743, shard, k]), parallel=parallel)
                n_adc = fr.accel.shape[-1] // cfg.oversample
                if n_win + (spr - 1) * extra > n_adc:
                    raise RuntimeError(f"simulated record too short: {n_adc} < {n_win + (spr - 1) * extra} samples")
                acq = pipeline.record(fr, 0, cfg, rng, snr)
                offset = int(rng.integers(0, spr)) if extra else 0
                win = slice(offset, offset + n_win)
                sig = np.concatenate([acq.channels[:, win].ravel(), acq.tacho[win]])
                signals[k] = sig.astype(np.float32)
                tw = fr.t0 + np.arange(offset, offset + n_win) / spec.fs  # the window's ADC sample times
                sp = fr.profile.speed(tw) * 60.0 / (2 * math.pi)
                rows.append({
                    "shard": shard, "row": k, "unit": unit_index, "speed_rpm": speed, "load_nm": load,
                    "recording_load_nm": float(loads[k]),
                    "scenario": sc, "progress_mm": d, **physical, "snr_db": snr, "draw": draw,
                    "start_angle": float(fr.profile.angle(tw[0])), "samples_per_rev": spr, "fs": spec.fs,
                    "tier": "field", "channels": names, "mean_speed_rpm": float(sp.mean()),
                    "speed_fluct_pct": float(100.0 * (sp.max() - sp.min()) / sp.mean()),
                    "clipped": int(acq.clipped.sum()), "iso_grade": cfg.grade,
                })
                k += 1
    return signals, rows
