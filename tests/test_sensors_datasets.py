"""The field tier of the dataset specs: declaration, hashes, the ideal tier unchanged bit for bit, a field shard."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from gearbench import datasets as D
from gearbench.datasets.units import simulate_shard

COMMON = {"name": "ideal-ref", "preset": "A", "scenarios": ["uniform"], "depths_mm": [0.0, 0.8], "speeds_rpm": [2400.0],
              "loads_nm": [60.0], "snr_db": [20.0], "draws": 1, "units": 3, "revolutions": 2}
#: recorded by the simulator before the field tier existed (SIMULATOR_VERSION 6, commit 9339afc): the spec's
#: content hash and the SHA-256 of shard 1's float32 signals, serial kernel, one batched run per shard
IDEAL_HASH = "971417531ecfe572183318a0d3b910c8ad9856844d2ade8d4f2798808150f985"
IDEAL_SIGNALS = "8c9ced7fc718cf4d490ef58e377b0c9a6c05fa02ac96393a34c1d8d5ef560aff"


def test_ideal_tier_unchanged_bit_for_bit_without_the_recording_load_spread():
    """Every recording is now its own run at its own mean load (``variability.recording_load_cv``).  At
    ``recording_load_cv = 0`` the per-recording runs give the bytes recorded before, from one batched run
    per shard (so the constant-speed simulator and the noise and phase streams did not change); the spec's
    hash is a new one (the key is in its canonical JSON), so no dataset of the old build is reused, and the
    default spread changes the signals."""
    spec = D.DatasetSpec(fs=50000.0, variability={"recording_load_cv": 0.0}, **COMMON)
    assert spec.tier == "ideal"
    assert spec.field is None
    assert spec.content_hash() != IDEAL_HASH
    assert "tier" not in spec.canonical_json()
    sig, _ = simulate_shard(spec, 1, parallel=False)
    assert hashlib.sha256(sig.tobytes()).hexdigest() == IDEAL_SIGNALS
    spread, rows = simulate_shard(D.DatasetSpec(fs=50000.0, **COMMON), 1, parallel=False)
    assert not np.array_equal(spread, sig)
    assert {r["recording_load_nm"] for r in rows} != {60.0}


def test_field_tier_declaration():
    f = D.DatasetSpec(fs=25600.0, tier="field", **COMMON)
    assert f.field is not None
    assert f.field.grade == 7
    assert f.channels_per_record == 2
    assert f.content_hash() != D.DatasetSpec(fs=25600.0, **COMMON).content_hash()
    g = D.DatasetSpec(fs=25600.0, tier="field", field={"grade": 5}, **COMMON)
    assert g.content_hash() != f.content_hash()
    st = f.simulation_settings()
    assert st.fs == 4 * 25600.0
    assert st.steady_state_tol is None
    with pytest.raises(ValueError, match="standard ADC rate"):
        D.DatasetSpec(fs=50000.0, tier="field", **COMMON)
    with pytest.raises(ValueError, match="tier = 'field'"):
        D.DatasetSpec(fs=25600.0, field={}, **COMMON)
    with pytest.raises(ValueError, match="grade"):
        D.DatasetSpec(fs=25600.0, tier="field", field={"grade": 12}, **COMMON)
    with pytest.raises(ValueError, match="slip_pct"):
        D.DatasetSpec(fs=25600.0, tier="field", field={"slip_pct": [3.0, 1.0]}, **COMMON)


def test_field_shard_is_a_pure_function_with_sensor_channels_and_tachometer():
    """A field shard: rows of [acceleration (m/s²), tachometer (V)], one pulse per revolution, the same
    bytes on a second call, healthy and cracked of a unit differing, labels and speed columns set."""
    spec = D.DatasetSpec(fs=25600.0, tier="field", **COMMON)
    sig, rows = simulate_shard(spec, 0, parallel=False)
    n = spec.revolutions * spec.samples_per_revolution(2400.0)
    assert sig.shape == (2, 2 * n)
    assert sig.dtype == np.float32
    assert np.all(np.isfinite(sig))
    acc, tach = sig[0, :n], sig[0, n:]
    assert 0.1 < float(np.sqrt(np.mean(acc.astype(float) ** 2))) < 1e3
    assert set(np.round(np.unique(tach[(tach < 0.01) | (tach > 4.99)]))) <= {0.0, 5.0}
    edges = np.flatnonzero((tach[:-1] < 2.5) & (tach[1:] >= 2.5))
    assert edges.size in (spec.revolutions - 1, spec.revolutions, spec.revolutions + 1)
    assert rows[0]["tier"] == "field"
    assert rows[0]["channels"] == "pinion_loa,tacho"
    assert rows[1]["cracked"]
    assert abs(rows[0]["mean_speed_rpm"] - 2400.0) < 0.06 * 2400.0
    again, _ = simulate_shard(spec, 0, parallel=False)
    assert np.array_equal(sig, again)
    assert not np.array_equal(sig[0, :n], sig[1, :n])


def test_field_recordings_are_separate_runs():
    """Two healthy recordings of one field shard (two scenarios) are separate runs: their own mean loads,
    speed profiles (mean speeds differ) and so their own noise-free signals, not one run acquired twice."""
    spec = D.DatasetSpec(fs=25600.0, tier="field", **{**COMMON, "scenarios": ["uniform", "depth_and_length"]})
    sig, rows = simulate_shard(spec, 0, parallel=False)
    healthy = [k for k, r in enumerate(rows) if not r["cracked"]]
    assert len(healthy) == 2
    a, b = (rows[k] for k in healthy)
    assert a["recording_load_nm"] != b["recording_load_nm"]
    assert a["mean_speed_rpm"] != b["mean_speed_rpm"]
    assert not np.array_equal(sig[healthy[0]], sig[healthy[1]])
