"""Order-tracked features of field-tier datasets, and the ideal tier's features unchanged bit for bit."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from gearbench import datasets as D
from gearbench.bench import featurize
from gearbench.bench.signals_input import tsa_matrix

IDEAL = {"name": "ideal-pin", "preset": "A", "scenarios": ["uniform"], "depths_mm": [0.0, 0.8], "speeds_rpm": [2400.0],
         "loads_nm": [60.0], "snr_db": [20.0], "draws": 1, "units": 3, "revolutions": 2, "fs": 50000.0,
         "variability": {"recording_load_cv": 0.0}}
#: recorded at commit 8691704 (before field-tier features existed): SHA-256 of the float64 feature table, of
#: its column names, and of the float32 synchronous residuals (512 points per revolution) of IDEAL (without
#: the recording-to-recording load spread, added since, the signals are those of that commit bit for bit:
#: tests/test_sensors_datasets.py)
IDEAL_TABLE = "abf4843562bc5ba3146169ebf73e3b190959ac078276a446174fe153d8c78303"
IDEAL_COLUMNS = "db55791df4f458765c83c90cb1a67c9a4c979e5d90ec982b33c323ab6c679002"
IDEAL_TSA = "00844455261c61b82f5dd269dde4fa3c7e3682883920181e20a0e5900fec8333"
#: raw kurtosis of the six recordings at the same commit
IDEAL_KURTOSIS = [3.147586694222057, 3.1545996120965705, 4.059061871911254, 4.08403307497993, 3.1188135350968085,
                  3.105390903227826]


@pytest.fixture(scope="module")
def ideal(tmp_path_factory):
    spec = D.DatasetSpec(**IDEAL)
    return D.Dataset.open(D.build(spec, tmp_path_factory.mktemp("ideal"), workers=1, progress=False))


def test_ideal_tier_features_unchanged_bit_for_bit(ideal):
    """The ideal tier's feature table and synchronous residuals equal those recorded before the field-tier
    feature path: same bytes (so FEATURES_VERSION stays)."""
    t = featurize.featurize(ideal, progress=False)
    assert hashlib.sha256(",".join(t.columns).encode()).hexdigest() == IDEAL_COLUMNS
    assert t["raw_kurtosis"].tolist() == IDEAL_KURTOSIS
    a = np.ascontiguousarray(t.to_numpy(dtype=np.float64))
    assert hashlib.sha256(a.tobytes()).hexdigest() == IDEAL_TABLE
    m = tsa_matrix(ideal, 512)
    assert hashlib.sha256(np.ascontiguousarray(m).tobytes()).hexdigest() == IDEAL_TSA


FIELD = {**IDEAL, "name": "field-pin", "revolutions": 6, "fs": 51200.0, "tier": "field"}


@pytest.fixture(scope="module")
def field(tmp_path_factory):
    spec = D.DatasetSpec(**FIELD)
    return D.Dataset.open(D.build(spec, tmp_path_factory.mktemp("field"), workers=1, progress=False))


def test_field_rows_are_recordings_with_acceleration_and_tachometer(field):
    """A stored field row is one Recording: the sensor channel in m/s², the tachometer in V, the gear train,
    labels and provenance; its order tracking finds the pinion's speed within the declared fluctuation."""
    from gearbench.recordings.simulated import recordings_from_dataset
    from gearbench.recordings.speed import track_of

    recs = recordings_from_dataset(field)
    assert len(recs) == len(field.meta)
    r = recs[1]
    assert [c.unit for c in r.channels] == ["m/s^2"]
    assert r.channels[0].name == "pinion_loa"
    assert r.tachometer is not None
    assert r.tachometer.size == r.data.shape[1]
    assert r.shaft_speed is None
    assert r.start_angle is None
    assert r.gear_train.stages[0].driver_teeth == 25
    assert r.labels["cracked"] == bool(field.meta.loc[1, "cracked"])
    assert r.provenance["tier"] == "field"
    assert r.provenance["dataset_digest"] == field.digest
    n = field.spec.revolutions * int(field.meta.loc[1, "samples_per_rev"])
    raw = field.signals([1])[0].astype(np.float64)
    assert np.array_equal(r.data[0], raw[:n])
    assert np.array_equal(r.tachometer, raw[n:])
    speed_rpm = float(np.mean(track_of(r, "tachometer").speed(r.fs))) * 60.0
    assert abs(speed_rpm - field.meta.loc[1, "mean_speed_rpm"]) < 2e-3 * 2400.0


def test_field_table_has_the_ideal_columns(field, ideal):
    """The field table: the ideal table's columns in the same order, finite, healthy and cracked rows of a
    unit differing (they share the unit's speed profile, errors and housing: only the crack differs)."""
    t = featurize.featurize(field, progress=False)
    assert list(t.columns) == list(featurize.featurize(ideal, progress=False).columns)
    assert np.all(np.isfinite(t.to_numpy()))
    m = field.meta
    for u in np.unique(m["unit"]):
        h = t.loc[(m["unit"] == u) & ~m["cracked"]].drop(columns=["op_speed_rpm", "op_load_nm"]).to_numpy()
        c = t.loc[(m["unit"] == u) & m["cracked"]].drop(columns=["op_speed_rpm", "op_load_nm"]).to_numpy()
        assert not np.allclose(h, c)
    again = featurize.featurize(field, progress=False)          # cached: the same table read back
    assert again.equals(t)
    res = tsa_matrix(field, 512)
    assert res.shape == (len(m), 512)
    assert np.all(np.isfinite(res))


def _tacho_recording(x, angle, fs):
    from gearbench.presets import get
    from gearbench.recordings.recording import Channel, Recording
    from gearbench.recordings.simulated import gear_train_of, tachometer_pulses

    return Recording(x[None, :], fs, (Channel("acc"),), gear_train=gear_train_of(get("A")),
                     tachometer=tachometer_pulses(angle))


def test_order_tracked_residual_is_invariant_to_speed_fluctuation():
    """Oracle: an angle-periodic signal (mesh order 25 and a once-per-revolution pulse, the residual's content)
    sampled at a speed fluctuating by ±3 % at 2 Hz (20 tachometer pulses per speed cycle) gives, through the
    tachometer, the residual it gives at a constant speed: achieved 2.6e-5 of its RMS (spline of the angle
    through the pulses and of the signal), tolerance 3e-4 (10x).  The ideal tier's fixed cut (it assumes the
    speed) differs by ~100 % of the RMS and must fail a 30 % bound."""
    from gearbench.bench.field_features import field_residual

    fs, f0, n = 51200.0, 40.0, int(51200 * 40 / 40.0)                # 40 revolutions, 20 pulses per speed cycle
    t = np.arange(n) / fs

    def signal(theta):
        pulse = np.exp(-0.5 * ((np.mod(theta, 2 * np.pi) - 2.0) / 0.05) ** 2)
        return np.sin(25 * theta) + 0.3 * pulse

    const = 2 * np.pi * f0 * t
    fluct = 2 * np.pi * f0 * t + 0.03 * f0 / 2.0 * np.sin(2 * np.pi * 2.0 * t)    # speed f0·(1 + 0.03 cos 2π·2t)
    assert np.ptp(np.gradient(fluct, t)) / (2 * np.pi * f0) > 0.05                  # it does fluctuate
    a = field_residual(_tacho_recording(signal(const), const, fs), 36, 1024, 25)
    b = field_residual(_tacho_recording(signal(fluct), fluct, fs), 36, 1024, 25)
    rms = float(np.sqrt(np.mean(a ** 2)))
    assert rms > 0.01
    assert float(np.sqrt(np.mean((a - b) ** 2))) < 3e-4 * rms
    # the ideal tier's fixed cut (it assumes the speed) does not survive the fluctuation
    from gearbench.bench.signals_input import synchronous_residual

    c = synchronous_residual(signal(fluct), 0.0, int(fs / f0), 1024, 25)
    assert float(np.sqrt(np.mean((a - c) ** 2))) > 0.3 * rms


def test_field_tier_refuses_records_too_short_for_the_tachometer():
    from gearbench.bench.field_features import window_revolutions

    with pytest.raises(ValueError, match="revolutions = 5"):
        window_revolutions(D.DatasetSpec(**{**FIELD, "revolutions": 5}))
    assert window_revolutions(D.DatasetSpec(**FIELD)) == 2
