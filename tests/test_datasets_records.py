"""Dataset records carry the physical crack that made their signal."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gearbench as gb
from gearbench import datasets as D
from gearbench.crack import Crack
from gearbench.dynamics import simulate

SPEC = D.DatasetSpec(name="records", scenarios=["uniform", "parabolic_depth", "parabolic_length", "depth_and_length"],
                     depths_mm=[0.0, 0.4, 1.8], speeds_rpm=[3000.0], loads_nm=[60.0], snr_db=[80.0], units=3,
                     revolutions=1, fs=50e3)


def crack_of(row, face_width: float):
    """The Crack described by a record's physical-crack columns (None when healthy)."""
    if not row.cracked:
        return None
    q0, wc, q2 = row.depth_mm * 1e-3, row.crack_length_mm * 1e-3, row.crack_end_depth_mm * 1e-3
    angle = math.radians(row.crack_angle_deg)
    if wc < face_width * (1 - 1e-12):
        return Crack(depth=q0, angle=angle, length=wc)
    return Crack(depth=q0, angle=angle, end_depth=q2)


@pytest.fixture(scope="module")
def shard():
    signals, rows = D.simulate_shard(SPEC, 1)
    return signals, rows


def test_columns_describe_the_physical_crack(shard):
    """depth_mm is q0 (parabolic_length: the fixed 1 mm, its progress in progress_mm), the crack level
    is that of q0, q2 and Wc follow the scenario, and the old names are all kept."""
    _, rows = shard
    ref = gb.presets.get("A").crack_reference_thickness * 1e3
    for r in rows:
        assert {"depth_mm", "crack_level_pct", "cracked", "scenario", "unit", "speed_rpm", "load_nm", "snr_db",
                "draw", "start_angle", "samples_per_rev", "fs", "progress_mm", "crack_length_mm",
                "crack_end_depth_mm", "crack_angle_deg"} <= set(r)
        assert r["crack_level_pct"] == pytest.approx(100 * r["depth_mm"] / ref)
        assert r["cracked"] == (r["progress_mm"] > 0)
        if r["scenario"] == "parabolic_length" and r["cracked"]:
            assert r["depth_mm"] == pytest.approx(1.0)
            assert r["crack_length_mm"] == pytest.approx(20.0 * r["progress_mm"] / 1.8)
            assert r["crack_end_depth_mm"] == 0.0
        elif r["cracked"]:
            assert r["depth_mm"] == pytest.approx(r["progress_mm"])
        if r["scenario"] == "uniform" and r["cracked"]:
            assert r["crack_end_depth_mm"] == pytest.approx(r["depth_mm"])


def test_km_from_the_stored_crack_matches_the_simulated_one(shard):
    """For every record: Km recomputed from its stored crack (q0, Wc, q2, αc) equals the Km the shard
    simulated, to 1e-12 relative; and the signal re-simulated from it (noise-free) equals the stored
    one up to the float32 storage and the 80 dB noise (1e-3 of the vibration; achieved 1.0e-4)."""
    signals, rows = shard
    system, cracks, _ = D.shard_cases(SPEC, 1)
    unit = D.make_unit(SPEC, SPEC.shards()[1][0])
    w = system.pinion.face_width
    used = D.with_tooth_factors(gb.mesh_stiffness(system, cracks, points_per_mesh=SPEC.points_per_mesh,
                                                  n_slices=SPEC.n_slices), unit.tooth_factors)
    import pandas as pd

    meta = pd.DataFrame(rows)
    stored = [crack_of(r, w) for r in meta.itertuples()]
    again = D.with_tooth_factors(gb.mesh_stiffness(system, stored, points_per_mesh=SPEC.points_per_mesh,
                                                   n_slices=SPEC.n_slices), unit.tooth_factors)
    assert len(rows) == len(cracks)                 # one SNR, one draw: record k is case k
    np.testing.assert_allclose(again.km, used.km, rtol=1e-12)
    spr = SPEC.samples_per_revolution(3000.0)
    for k, r in enumerate(meta.itertuples()):
        # every recording is its own run at its own mean load (a column of the record)
        rec = simulate(system.with_(load_torque=r.recording_load_nm), [stored[k]], SPEC.simulation_settings(),
                       stiffness=again.case(k))[0]
        offset = round(float((r.start_angle - rec.angle[0]) / (2 * math.pi) * spr))
        clean = rec.yp[offset:offset + SPEC.revolutions * spr]
        ac = np.linalg.norm(clean - clean.mean())
        assert np.linalg.norm(signals[k] - clean) / ac < 1e-3, k


def test_no_two_healthy_recordings_share_a_noise_free_signal(shard):
    """Item 7 of the verdicts issue: a unit's healthy recordings (one per scenario here) are runs at their own
    mean loads, so they differ by far more than the 80 dB noise (1e-4 of the vibration): each is the
    nominal-load healthy run times its load ratio (the ideal model is linear in the load; each recording
    re-simulated at its own load in the test above is the independent check), to the float32 storage and
    the noise (1e-3), and the loads spread as declared."""
    signals, rows = shard
    system, _, _ = D.shard_cases(SPEC, 1)
    healthy = [k for k, r in enumerate(rows) if not r["cracked"]]
    assert len(healthy) == len(SPEC.scenarios)
    loads = np.array([rows[k]["recording_load_nm"] for k in healthy])
    assert np.all(np.abs(loads / 60.0 - 1) < 0.1)
    assert np.ptp(loads) > 0
    unit = D.make_unit(SPEC, SPEC.shards()[1][0])
    ms = D.with_tooth_factors(gb.mesh_stiffness(system, [None], points_per_mesh=SPEC.points_per_mesh,
                                                n_slices=SPEC.n_slices), unit.tooth_factors)
    nominal = simulate(system, [None], SPEC.simulation_settings(), stiffness=ms)[0]
    spr = SPEC.samples_per_revolution(3000.0)
    for k in healthy:
        offset = round(float((rows[k]["start_angle"] - nominal.angle[0]) / (2 * math.pi) * spr))
        x = nominal.yp[offset:offset + SPEC.revolutions * spr] * rows[k]["recording_load_nm"] / 60.0
        ac = np.linalg.norm(x - x.mean())
        assert np.linalg.norm(signals[k] - x) / ac < 1e-3, k
    # distinct loads (the noise-free healthy recordings differ by their load ratio), spread as declared:
    # log-normal of mean 1 and CV 0.02 (12,000 draws: the sample CV within 10 % of it, ~8 SE)
    gaps = np.abs(loads[:, None] / loads[None, :] - 1)[~np.eye(loads.size, dtype=bool)]
    assert gaps.min() > 0
    many = D.recording_loads(SPEC.model_copy(update={"draws": 1000}), 1) / 60.0
    assert many.size == 12000
    assert abs(many.mean() - 1) < 0.002
    assert abs(many.std() / many.mean() - 0.02) < 0.002
