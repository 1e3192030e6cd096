"""Simulated datasets and records as :class:`Recording` objects, so one feature path serves both.

The ideal tier is the pinion DOF ``yp`` (m) of the simulator; its angle is known exactly (the
simulator's nominal angle: ``start_angle`` and a constant declared speed), so the recording is
complete without a tachometer.  ``tachometer=True`` also renders a once-per-revolution pulse train
from that angle (edges tanh(40 sin θ), 0–5 V, rising at θ = 0 mod 2π where tooth 0 enters mesh) for
exercising the tachometer path as a measured recording would.

The field tier (:mod:`gearbench.sensors`) is what a housing accelerometer records: its recordings carry
the sensor channels (m/s²) and the once-per-revolution tachometer channel (V) of the pinion shaft, and
no declared speed or start angle (the speed fluctuates: the angle comes from the tachometer, as for a
measured recording).
"""

from __future__ import annotations

import math

import numpy as np

from .recording import Channel, GearTrain, Recording, Stage


def gear_train_of(system) -> GearTrain:
    """The one-stage :class:`GearTrain` of a :class:`gearbench.presets.GearSystem`."""
    return GearTrain((Stage(system.pinion.n_teeth, system.gear.n_teeth, float(system.pair.contact_ratio)),))


def tachometer_pulses(angle) -> np.ndarray:
    """Once-per-revolution tachometer signal (V) of a shaft angle (rad): 2.5·(1 + tanh(40 sin θ))."""
    return 2.5 * (1.0 + np.tanh(40.0 * np.sin(np.asarray(angle, dtype=np.float64))))


def recording_from_record(record, system, *, name: str = "", machine: str = "", labels=None,
                          tachometer: bool = False) -> Recording:
    """A :class:`Recording` of one :class:`gearbench.dynamics.records.Record` (channel ``yp``, m)."""
    labels = dict(labels or {})
    if record.crack is not None:
        labels.setdefault("cracked", True)
    else:
        labels.setdefault("cracked", False)
    return Recording(np.asarray(record.yp, dtype=np.float64)[None, :], record.fs,
                     (Channel("yp", unit="m", direction="line of action", stage=0, side="driver"),),
                     gear_train=gear_train_of(system),
                     tachometer=tachometer_pulses(record.angle) if tachometer else None,
                     shaft_speed=record.speed_p / (2 * math.pi), start_angle=float(record.angle[0]),
                     operating_point={"speed_rpm": record.speed_p * 60 / (2 * math.pi),
                                      "load_nm": record.load_torque},
                     labels=labels, machine=machine, name=name,
                     provenance={"source": "gearbench.dynamics.simulate", **{
                         k: v for k, v in record.provenance.items() if isinstance(v, (str, int, float))}})


def field_channels(sensors) -> tuple:
    """The :class:`Channel` of each field-tier sensor (m/s², stage 0: the pinion is the monitored driver gear).

    ``sensors``: :class:`gearbench.sensors.transfer.Sensor` or the spec's ``SensorSpec`` (``bearing``
    "p" | "g", ``direction_deg`` or ``direction`` in rad).
    """
    out = []
    for s in sensors:
        deg = s.direction_deg if hasattr(s, "direction_deg") else math.degrees(s.direction)
        out.append(Channel(s.name, unit="m/s^2", direction=f"{'pinion' if s.bearing == 'p' else 'gear'} bearing, "
                           f"{deg:g} deg from x", stage=0, side="driver"))
    return tuple(out)


def recording_from_acquired(acq, system, sensors, *, name: str = "", machine: str = "", labels=None,
                            operating_point=None, provenance=None) -> Recording:
    """A :class:`Recording` of one field-tier acquisition (:class:`gearbench.sensors.chain.Acquired`)."""
    return Recording(np.asarray(acq.channels, dtype=np.float64), acq.fs, field_channels(sensors),
                     gear_train=gear_train_of(system), tachometer=np.asarray(acq.tacho, dtype=np.float64),
                     pulses_per_rev=1, tachometer_shaft=0, operating_point=dict(operating_point or {}),
                     labels=dict(labels or {}), machine=machine, name=name,
                     provenance={"source": "gearbench.sensors.pipeline", "tier": "field", **(provenance or {})})


def _field_row(ds, x: np.ndarray, m, train: GearTrain, channels: tuple) -> Recording:
    """The :class:`Recording` of one stored field-tier row: sensor channels, then the tachometer."""
    n_ch = len(channels) + 1
    if x.size % n_ch:
        raise ValueError(f"{ds.spec.name}/recording{int(m['recording'])}: {x.size} samples do not split into "
                         f"{n_ch} channels")
    parts = x.astype(np.float64).reshape(n_ch, -1)
    return Recording(
        parts[:-1], ds.spec.fs, channels, gear_train=train, tachometer=parts[-1], pulses_per_rev=1,
        tachometer_shaft=0,
        operating_point={"speed_rpm": float(m["speed_rpm"]), "load_nm": float(m["load_nm"]),
                         "mean_speed_rpm": float(m["mean_speed_rpm"])},
        labels={"cracked": bool(m["cracked"]), "depth_mm": float(m["depth_mm"]),
                "crack_level_pct": float(m["crack_level_pct"])},
        machine=f"unit{int(m['unit'])}", name=f"{ds.spec.name}/recording{int(m['recording'])}",
        provenance={"dataset": ds.spec.name, "dataset_digest": ds.digest, "recording": int(m["recording"]),
                    "tier": "field", "iso_grade": int(m["iso_grade"]), "clipped": int(m["clipped"]),
                    "snr_db": float(m["snr_db"])})


def recordings_from_dataset(ds, recordings=None) -> list[Recording]:
    """One :class:`Recording` per row of a :class:`gearbench.datasets.Dataset` (all rows by default).

    Machine = the simulated unit (``unit<k>``); labels ``cracked``, ``depth_mm``, ``crack_level_pct``;
    the start angle and speed from the recordings table (ideal tier), or the sensor channels and the
    tachometer of the row (field tier).  Rows are read one speed at a time.
    """
    from ..presets import get

    meta = ds.meta
    rows = list(meta.index) if recordings is None else list(recordings)
    train = gear_train_of(get(ds.spec.preset))
    out = {}
    sub = meta.loc[rows]
    field = getattr(ds.spec, "tier", "ideal") == "field"
    channels = field_channels(ds.spec.field.sensors) if field else ()
    for _speed, g in sub.groupby("speed_rpm", sort=False):
        x = ds.signals(g["recording"].to_numpy())
        for i, (row, m) in enumerate(g.iterrows()):
            if field:
                out[row] = _field_row(ds, x[i], m, train, channels)
                continue
            out[row] = Recording(
                x[i].astype(np.float64)[None, :], ds.spec.fs,
                (Channel("yp", unit="m", direction="line of action", stage=0, side="driver"),),
                gear_train=train, shaft_speed=float(m["speed_rpm"]) / 60.0, start_angle=float(m["start_angle"]),
                operating_point={"speed_rpm": float(m["speed_rpm"]), "load_nm": float(m["load_nm"])},
                labels={"cracked": bool(m["cracked"]), "depth_mm": float(m["depth_mm"]),
                        "crack_level_pct": float(m["crack_level_pct"])},
                machine=f"unit{int(m['unit'])}", name=f"{ds.spec.name}/recording{int(m['recording'])}",
                provenance={"dataset": ds.spec.name, "dataset_digest": ds.digest, "recording": int(m["recording"])})
    return [out[r] for r in rows]
