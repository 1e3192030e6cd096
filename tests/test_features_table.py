"""The benchmark feature table and the synchronous-residual cache on a real (tiny) dataset.

Caches are keyed by the dataset's content digest, the versions and the parameters; their key and a
digest of their values live inside the file and are checked on read.  Faults are real: bytes
flipped and files truncated on disk, a manifest rewritten, a stale file put under the expected name.
"""

import hashlib
import json
import logging
import shutil

import numpy as np
import pytest

from gearbench import datasets as D
from gearbench.bench import cache, featurize
from gearbench.bench.signals_input import tsa_matrix

TINY = {"name": "tinyfeat", "scenarios": ["uniform"], "depths_mm": [0.0, 1.2], "speeds_rpm": [2400.0, 3000.0],
        "loads_nm": [60.0], "snr_db": [20.0], "draws": 2, "units": 3, "revolutions": 2, "fs": 40000.0,
        "points_per_mesh": 20, "n_slices": 4}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("datasets")
    return D.build(D.DatasetSpec(**TINY), root, workers=1, progress=False)


@pytest.fixture
def ds(built, tmp_path):
    """A private copy of the built dataset (each test may damage it)."""
    folder = tmp_path / built.name
    shutil.copytree(built, folder)
    return D.Dataset.open(folder)


def _files(ds, stem):
    return sorted(ds.folder.glob(f"{stem}-*"))


def test_feature_table_columns_and_batched_stft_equal_per_record(ds):
    """Every row is a function of its recording: the batched table equals the table computed one
    recording at a time, and the batched segment-STFT equals the per-record computation."""
    table = featurize.featurize(ds, progress=False)
    assert len(table) == ds.spec.n_records == 24
    for col in ("demod_dom_pm_peak", "demod_dom_pm_peak_tooth", "sk_max", "ses_order1", "residual_wp_energy_b0",
                "residual_m2", "residual_m4", "tsa_energy_operator_kurtosis", "stft_zoom_drop_single",
                "op_speed_rpm", "raw_rms"):
        assert col in table.columns, col
    assert not any("na4" in c for c in table.columns)
    assert np.all((table["demod_dom_pm_peak_tooth"] >= 0) & (table["demod_dom_pm_peak_tooth"] < 25))
    np.testing.assert_allclose(table["residual_m4"] / table["residual_m2"] ** 2, table["residual_kurtosis"],
                               rtol=1e-12)
    from gearbench.presets import get

    system = get(ds.spec.preset)
    for speed, g in ds.meta.groupby("speed_rpm"):
        x = ds.signals(g["recording"].to_numpy()).astype(np.float64)
        spr = int(g["samples_per_rev"].iloc[0])
        for i in (0, 5):
            one = featurize.feature_rows(x[i:i + 1], g["start_angle"].to_numpy()[i:i + 1], ds.spec.fs, speed / 60,
                                         system.pinion.n_teeth, system.pair.contact_ratio)
            row = table.loc[g.index[i], one.columns].to_numpy(dtype=float)
            np.testing.assert_allclose(row, one.to_numpy()[0], rtol=1e-9, atol=1e-300)
            al = featurize.align_to_tachometer(x[i], float(g["start_angle"].iloc[i]), spr)
            first, mean = featurize.aligned_revolutions(x[i:i + 1], g["start_angle"].to_numpy()[i:i + 1], spr)
            np.testing.assert_array_equal(first[0], al[:spr])
            r = al.size // spr
            np.testing.assert_allclose(mean[0], al[: r * spr].reshape(r, spr).mean(axis=0), rtol=1e-15)


def test_feature_table_cache_is_keyed_and_checked(ds, caplog):
    table = featurize.featurize(ds, progress=False)
    (path,) = _files(ds, "features")
    assert path.name == f"features-{cache.key_hash(featurize.table_key(ds))[:16]}.parquet"
    mtime = path.stat().st_mtime_ns
    again = featurize.featurize(ds, progress=False)
    assert path.stat().st_mtime_ns == mtime
    assert again.equals(table)  # reused, not recomputed

    # one flipped byte anywhere (150 places over the file): detected, or nothing read changes
    good = path.read_bytes()
    key = featurize.table_key(ds)
    detected = 0
    places = np.linspace(0, len(good) - 1, 150).astype(int)
    for k in places:
        raw = bytearray(good)
        raw[k] ^= 0x10
        path.write_bytes(bytes(raw))
        got = cache.read_table(path, key)
        detected += got is None
        assert got is None or got.equals(table), k
    assert detected > 0.5 * places.size
    # a flipped byte inside a stored value: detected, rebuilt by featurize, same table
    value = np.float64(table.iloc[5, 3]).tobytes()
    at = good.find(value)
    assert at > 0
    raw = bytearray(good)
    raw[at + 3] ^= 0x01
    path.write_bytes(bytes(raw))
    with caplog.at_level(logging.WARNING, logger="gearbench.bench.cache"):
        rebuilt = featurize.featurize(ds, progress=False)
    assert "rebuilding" in caplog.text
    assert "corrupt" in caplog.text or "cannot be read" in caplog.text
    assert rebuilt.equals(table)
    assert path.read_bytes() == good
    caplog.clear()

    # truncated file: detected, rebuilt
    path.write_bytes(path.read_bytes()[:100])
    with caplog.at_level(logging.WARNING, logger="gearbench.bench.cache"):
        assert featurize.featurize(ds, progress=False).equals(table)
    assert "cannot be read" in caplog.text
    caplog.clear()

    # a file made from other parameters put under this name: stale key, rebuilt
    other = dict(featurize.table_key(ds), params={"other": 1})
    cache.write_table(path, other, table.iloc[:3])
    with caplog.at_level(logging.WARNING, logger="gearbench.bench.cache"):
        assert featurize.featurize(ds, progress=False).equals(table)
    assert "stale key" in caplog.text

    # a changed dataset (another self-consistent manifest, hence another digest): a new cache file,
    # the old one not read
    old_digest = ds.digest
    manifest = ds.folder / "manifest.json"
    m = json.loads(manifest.read_text())
    m["note"] = "rebuilt"
    body = {k: v for k, v in m.items() if k != "manifest_sha256"}
    m["manifest_sha256"] = hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
    manifest.write_text(json.dumps(m, indent=1, sort_keys=True))
    reopened = D.Dataset.open(ds.folder)
    assert reopened.digest != old_digest
    featurize.featurize(reopened, progress=False)
    assert len(_files(ds, "features")) == 2


def test_params_and_versions_key_the_table(ds, monkeypatch):
    k0 = cache.key_hash(featurize.table_key(ds))
    monkeypatch.setitem(featurize.TABLE_PARAMS, "diagnostic", dict(featurize.TABLE_PARAMS["diagnostic"], n_levels=3))
    k1 = cache.key_hash(featurize.table_key(ds))
    monkeypatch.setattr(featurize, "FEATURES_VERSION", "999")
    k2 = cache.key_hash(featurize.table_key(ds))
    monkeypatch.setattr(cache, "SIMULATOR_VERSION", "999")
    k3 = cache.key_hash(featurize.table_key(ds))
    assert len({k0, k1, k2, k3}) == 4


def test_tsa_residual_cache_is_keyed_and_checked(ds, caplog):
    a = tsa_matrix(ds, 256)
    assert a.shape == (24, 256)
    assert a.dtype == np.float32
    (path,) = _files(ds, "tsa_residual")
    mtime = path.stat().st_mtime_ns
    np.testing.assert_array_equal(tsa_matrix(ds, 256), a)
    assert path.stat().st_mtime_ns == mtime
    b = tsa_matrix(ds, 128)                                       # other parameters: another file
    assert b.shape == (24, 128)
    assert len(_files(ds, "tsa_residual")) == 2
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0x01
    path.write_bytes(bytes(raw))
    with caplog.at_level(logging.WARNING, logger="gearbench.bench.cache"):
        np.testing.assert_array_equal(tsa_matrix(ds, 256), a)
    assert "rebuilding" in caplog.text
    with pytest.raises(ValueError, match="points_per_rev"):
        tsa_matrix(ds, 2)


class DeadSensorDataset(D.Dataset):
    """The stored bytes are verified on every read (tests/test_faults_data.py), so a recording that
    is itself unusable — a dead sensor (constant), a dropout (NaN) — arrives through a verified
    read: recordings 3 and 17 of this dataset are such recordings."""

    def signals(self, recordings=None, **kw):
        x = super().signals(recordings, **kw)
        rec = list(self.meta["recording"].to_numpy() if recordings is None else recordings)
        if 3 in rec:
            x[rec.index(3)] = 0.25
        if 17 in rec:
            x[rec.index(17), 11] = np.nan
        return x


def test_feature_table_refuses_non_finite_recordings(ds):
    """A dead sensor (constant record) and a NaN sample: the table and the synchronous-residual
    matrix refuse, naming each recording and the reason; nothing is cached."""
    ds = DeadSensorDataset(ds.spec, ds.folder, ds.meta, ds._manifest, ds.digest)
    bad = ds.meta.iloc[[3, 17]]
    with pytest.raises(ValueError, match=r"2 recording\(s\) give non-finite features") as exc:
        featurize.featurize(ds, progress=False)
    msg = str(exc.value)
    r3, r17 = int(bad["recording"].iloc[0]), int(bad["recording"].iloc[1])
    assert "2 recording(s) give non-finite features" in msg
    assert f"recording {r3} (unit {int(bad['unit'].iloc[0])}" in msg
    assert "constant record (every sample 0.25" in msg
    assert f"recording {r17} " in msg
    assert "1 non-finite sample(s) (first nan at sample 11)" in msg
    assert "gearbench dataset" in msg
    assert _files(ds, "features") == []
    with pytest.raises(ValueError, match=f"non-finite synchronous residuals.*recording {r3} "):
        tsa_matrix(ds, 128)
    assert _files(ds, "tsa_residual") == []
