"""Regression fixture: the settings tree changed no number and no cache key.

Recorded on the code before the settings table (main 8691704, ``SIMULATOR_VERSION`` 6) with the same calls:
the digests of simulation settings, the content hashes (dataset folder names) of the shipped configs'
datasets, the key of the shipped feature bank and the mesh stiffness of the old defaults of
``mesh_stiffness`` (points_per_mesh 100, n_slices 20, now ``FINE_GRID``).  Digests are exact (SHA-256 of
canonical JSON); the Km figures are compared at rtol 1e-12, far above the round-off of a different CPU
(~1e-15) and far below the change of any grid setting (a coarser grid moves the mean Km by ~2e-2).
A failure here means cached datasets, feature banks and result records would no longer be found: bump
``SIMULATOR_VERSION`` on purpose, or find the change.

One change on purpose since: ``variability.recording_load_cv`` (every recording its own run at its own
mean load, issue 22 item 7) entered the dataset spec, so every dataset key changed.  The hashes recorded
before stay, checked on the canonical JSON without that one key (so nothing else in a key changed); the
new keys are pinned beside them (recorded at the commit that added the key).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gearbench as gb
from gearbench.datasets import DatasetSpec
from gearbench.stiffness import FINE_GRID

ROOT = Path(__file__).resolve().parents[1]

SIMULATION_DIGESTS = {
    (): "d066d70d8096e38f558acdc64063033a55673abbf592eea79d9ba1df59c6742c",
    (("method", 1), ("points_per_mesh", 40), ("n_slices", 5)):
        "761f32eebb634bace568a0dd9e5c46b061b857013086c0dfee6fa1318ed20f7a",
    (("model", "12dof"), ("integrator", "rk4"), ("substeps", 8), ("fs", 100e3), ("revolutions", 3.0)):
        "4c56aeea2607a175b49467507ef04bfe6709ab71ccec719168de3a98b6053195",
    (("km_constant", 3e8), ("steady_state_tol", None), ("accuracy_check", "none"), ("initial", "zero")):
        "33e63d977480dc023e9c5f0976562f15369800ae86fba9fc50be6aeb164e4332",
    (("method", 3), ("drop_revolutions", 0.5), ("rtol", 1e-3), ("gyroscopic", False), ("angle_feedback", True)):
        "988e1003597ee619b93fcb54fc09554360c0fe845838c548bd079cd5cd627949",
}

DEFAULT_JSON = ('{"accuracy_check":"representative","angle_feedback":false,"drop_revolutions":1.0,"fs":200000.0,'
                '"gyroscopic":true,"initial":"static","integrator":"dp5","km_constant":null,"method":"fem",'
                '"model":"6dof","n_slices":10,"points_per_mesh":25,"revolutions":4.0,"rtol":0.0005,'
                '"steady_state_tol":1e-09,"substeps":null}')

#: (config, dataset) -> content hash (the folder is <name>-<first 12 digits>) of the shipped quick config
DATASETS = {
    ("quick.toml", "quick"): "1f811e26de34fda17131001e29013ae8156157c5d669b501ca652f382b102183",
}
#: the same with ``recording_load_cv`` in the spec
DATASETS_NOW = {
    ("quick.toml", "quick"): "c69fa4325462bf9576679bac0de89bfaf094fbee00d3b608f937fb45f79b2e35",
}
OLD_LEADERBOARD_NOW = {"main": "261f371b7bdb71764646b0b60a7f75e5a6ff1a5d50c7526199e0da798aa3562c",
                       "monitoring": "bdb36d2a8de2e93b168ecb0251d724a9ccc8ed6f86c16b3e54fade66ffba1a6f"}


def _hash_before_recording_load(spec) -> str:
    """The content hash of ``spec`` as it was before ``variability.recording_load_cv`` existed."""
    import hashlib
    import json

    d = json.loads(spec.canonical_json())
    del d["variability"]["recording_load_cv"]
    h = hashlib.sha256(json.dumps(d, sort_keys=True, separators=(",", ":")).encode())
    h.update(spec.simulation_settings().digest().encode())
    return h.hexdigest()
#: the simulation settings digest of the datasets above and of OLD_LEADERBOARD
DATASET_SIMULATION = "8e99bab9691f0afdd13c6f125828d6eb6a6fadf3183c98eb21ebe940b9e9ade7"

#: the leaderboard's two datasets as the config declared them when the settings table was introduced (the
#: shipped config has since been resized for the field track, so its own hashes changed by design); their
#: hashes, recorded before the table, prove that the table changed no dataset key
_COMMON = {"preset": "A", "model": "6dof", "speeds_rpm": [2400.0, 3000.0], "revolutions": 2, "fs": 50000.0,
           "points_per_mesh": 25, "n_slices": 10}
OLD_LEADERBOARD = {
    "main": ({**_COMMON, "scenarios": ["uniform", "parabolic_depth", "depth_and_length"],
              "depths_mm": [0.0, 0.1, 0.2, 0.4, 0.8, 1.2, 1.6, 2.0, 2.4], "loads_nm": [40.0, 80.0],
              "snr_db": [10.0, 20.0], "draws": 1, "units": 96},
             "23d76c1018a6227ca9bbc71eea348f70fd1c59a105bb0dc563ae81a8315d370f"),
    "monitoring": ({**_COMMON, "scenarios": ["uniform", "depth_and_length"],
                    "depths_mm": [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.6, 0.8], "loads_nm": [60.0],
                    "snr_db": [20.0], "draws": 2, "units": 48, "seed": 1},
                   "c1b5d533340cb4d4860d1d5e793b1670c1164dfc8f51e3bc3e9899a316b73364"),
}


@pytest.mark.parametrize("changes", list(SIMULATION_DIGESTS), ids=lambda c: ",".join(k for k, _ in c) or "default")
def test_simulation_settings_digests(changes):
    assert gb.SimulationSettings(**dict(changes)).digest() == SIMULATION_DIGESTS[changes]


def test_simulation_settings_canonical_json():
    assert gb.SimulationSettings().canonical_json() == DEFAULT_JSON


@pytest.mark.parametrize(("config", "name"), list(DATASETS))
def test_shipped_dataset_hashes(config, name):
    from gearbench.bench.config import load_config

    path = next(iter(sorted(ROOT.glob(f"gearbench/**/{config}"))))
    spec = load_config(path).datasets[name]
    assert _hash_before_recording_load(spec) == DATASETS[config, name]
    assert spec.content_hash() == DATASETS_NOW[config, name]
    assert spec.simulation_settings().digest() == DATASET_SIMULATION


@pytest.mark.parametrize("name", list(OLD_LEADERBOARD))
def test_earlier_leaderboard_dataset_hashes(name):
    fields, digest = OLD_LEADERBOARD[name]
    spec = DatasetSpec(name=name, **fields)
    assert _hash_before_recording_load(spec) == digest
    assert spec.content_hash() == OLD_LEADERBOARD_NOW[name]
    assert spec.simulation_settings().digest() == DATASET_SIMULATION


def test_spec_defaults_and_field_tier_hashes():
    minimal = DatasetSpec(name="m", scenarios=["uniform"], depths_mm=[0, 1], speeds_rpm=[3000.0], loads_nm=[60.0],
                          snr_db=[20.0])
    assert _hash_before_recording_load(minimal) == "80d7f6abbb543d751d06e7f0bfd41a8b0f66f0bf732da2d2369ca72a2d3b3cf5"
    assert minimal.content_hash() == "e1d727848a8eac06fd6e1eebbbf0cf3a1d30c6101b8076142a2743cb533f20c3"
    assert '"fs":50000.0' in minimal.canonical_json()
    assert '"n_slices":10,"name":"m","points_per_mesh":25,"preset":"A","revolutions":3,' in minimal.canonical_json()
    field = DatasetSpec(name="f", scenarios=["uniform"], depths_mm=[0, 1], speeds_rpm=[1536.0], loads_nm=[60.0],
                        snr_db=[20.0], fs=25600.0, tier="field")
    assert _hash_before_recording_load(field) == "102d445de75a952e192fbcc763f293db9d46297463c1b35a4f3771a4317ee007"
    assert field.content_hash() == "0109778c1f49af0f495ebcec5cb78cc345ed93600069261e32c4941d541bd017"
    assert field.simulation_settings().digest() == "bb9db6e2ab0c799931a638c6cfa9ebf96d1d6107c9401ca6558e8ecbe1a938b3"


def test_environment_finds_the_shipped_feature_bank():
    pytest.importorskip("gymnasium")
    from gearbench.envs.gear_inspection import GearInspectionEnv
    from gearbench.envs.measurement import SHIPPED_BANKS, MeasurementSettings

    assert MeasurementSettings().simulation.digest() == \
        "4cf7036759ae0392a8338f8a64b932e51043844607b13db82310e5b57e565c8f"
    env = GearInspectionEnv(fidelity="bank", progress=False, cache_dir=None)
    assert env.bank.key == "7cacb0151777dc26"
    assert env.bank.path == SHIPPED_BANKS / "featurebank-7cacb0151777dc26.npz"
    assert env.parameters()["measurement"] == {"model": "6dof", "fs": 50e3, "revolutions": 6.0,
                                               "drop_revolutions": 1.0, "points_per_mesh": 50, "n_slices": 10,
                                               "snr_db": 10.0}


def test_mesh_stiffness_of_the_old_defaults():
    """(mean Km, min Km, max of the cracked case, nodes) of a 1 mm uniform crack, set A."""
    a = gb.presets.get("A")
    crack = gb.crack.along("uniform", 1e-3, face_width=a.pinion.face_width)

    def summary(ms):
        return [float(ms.km.mean()), float(ms.km.min()), float(ms.km[-1].max()), ms.km.shape[1]]

    np.testing.assert_allclose(summary(gb.mesh_stiffness(a, [None, crack], FINE_GRID)),
                               [360917914.5337391, 228588780.01412246, 440570353.7096559, 2625], rtol=1e-12)
    np.testing.assert_allclose(summary(gb.mesh_stiffness(a, [None, crack], FINE_GRID, method=1)),
                               [362923803.2031396, 229149630.90578783, 441386790.8894802, 2625], rtol=1e-12)
    sim = [354204524.2361819, 228588780.01412255, 440570353.7096559, 725]
    np.testing.assert_allclose(summary(gb.mesh_stiffness(a, [None, crack], gb.SimulationSettings())), sim, rtol=1e-12)
    np.testing.assert_allclose(summary(gb.mesh_stiffness(a, [None, crack])), sim, rtol=1e-12)  # default: the table's
