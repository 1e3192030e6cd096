"""Benchmark harness: leakage, determinism, resume, config errors."""

import hashlib
import json
import shutil
import socket

import numpy as np
import pandas as pd
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin

from gearbench import datasets as D
from gearbench.bench import metrics, runner, tasks
from gearbench.bench.config import ModelEntry, load_config
from gearbench.datasets import builder

TINY = {"name": "tiny", "preset": "A", "scenarios": ["uniform"], "depths_mm": [0.0, 1.2], "speeds_rpm": [2400.0],
        "loads_nm": [60.0], "snr_db": [20.0], "draws": 2, "units": 4, "revolutions": 1, "fs": 40000.0,
        "points_per_mesh": 20, "n_slices": 4}


@pytest.fixture(scope="module")
def tiny_root(tmp_path_factory):
    return tmp_path_factory.mktemp("datasets")


@pytest.fixture(scope="module")
def tiny(tiny_root):
    spec = D.DatasetSpec(**TINY)
    return D.Dataset.open(D.build(spec, tiny_root, workers=1, progress=False))


def test_dataset_layout_and_labels(tiny):
    m = tiny.meta
    assert len(m) == tiny.spec.n_records == 4 * 2 * 2
    assert set(m["cracked"]) == {False, True}
    np.testing.assert_allclose(m.loc[m.cracked, "crack_level_pct"], 100 * 1.2 / 3.72)
    x = tiny.signals()
    assert x.dtype == np.float32
    assert x.shape == (16, 40000 * 60 // 2400)
    assert np.all(np.isfinite(x))
    # units differ (variability), draws differ (noise and phase)
    assert not np.allclose(x[0], x[2])


def test_content_hash_is_stable_and_sensitive():
    a, b = D.DatasetSpec(**TINY), D.DatasetSpec(**TINY)
    assert a.content_hash() == b.content_hash()
    assert D.DatasetSpec(**{**TINY, "seed": 1}).content_hash() != a.content_hash()


def test_two_builds_and_a_dask_build_give_identical_bytes(tiny, tmp_path):
    """Determinism: a second local build and a Dask LocalCluster build of the same spec."""
    distributed = pytest.importorskip("distributed")
    spec = D.DatasetSpec(**TINY)
    again = D.Dataset.open(D.build(spec, tmp_path / "again", workers=1, progress=False))
    assert again.manifest["signals_sha256"] == tiny.manifest["signals_sha256"]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        viadask = D.Dataset.open(D.build(spec, tmp_path / "dask", client=client, progress=False))
    assert viadask.manifest["shard_sha256"] == tiny.manifest["shard_sha256"]
    pd.testing.assert_frame_equal(viadask.meta, tiny.meta)


def test_interrupted_build_resumes_only_missing_shards(tiny, tmp_path, monkeypatch):
    spec = D.DatasetSpec(**TINY)
    folder = tmp_path / spec.folder_name
    # "killed halfway": two shards finished, a half-written temporary one left behind
    for i in (0, 2):
        builder._build_one(spec.model_dump_json(), str(folder), i)
    (folder / "shards" / f".00001.999@{socket.gethostname()}-abcd1234.tmp").mkdir(parents=True)  # a dead writer's
    built = []
    real = builder._build_one
    monkeypatch.setattr(builder, "_build_one", lambda sj, f, i, p=False: built.append(i) or real(sj, f, i, p))
    ds = D.Dataset.open(D.build(spec, tmp_path, workers=1, progress=False))
    assert sorted(built) == [1, 3]
    assert ds.manifest["signals_sha256"] == tiny.manifest["signals_sha256"]
    built.clear()
    D.build(spec, tmp_path, workers=1, progress=False)  # finished: nothing redone
    assert built == []


class Memoriser(ClassifierMixin, BaseEstimator):
    """Remembers the label of every unit and recording it was trained on."""

    def fit(self, X, y):
        self.classes_ = np.array([0, 1])
        self.by_unit_ = dict(zip(X["unit"], y, strict=True))
        self.by_rec_ = dict(zip(X["recording"], y, strict=True))
        return self

    def decision_function(self, X):
        return np.array([self.by_rec_.get(r, self.by_unit_.get(u, 0.5))
                         for r, u in zip(X["recording"], X["unit"], strict=True)], dtype=float)


def _fake_meta(n_units=6):
    rows = []
    for u in range(n_units):
        for sp in (2400.0, 3000.0):
            for ld in (40.0, 60.0):
                for snr in (10.0, 20.0):
                    for sc in ("uniform", "depth_and_length"):
                        for d in (0.0, 0.2, 1.0):
                            rows.append({"unit": u, "speed_rpm": sp, "load_nm": ld, "snr_db": snr, "scenario": sc,
                                         "depth_mm": d, "cracked": d > 0, "crack_level_pct": 100 * d / 3.72})
    m = pd.DataFrame(rows)
    m.insert(0, "recording", np.arange(len(m)))
    return m


class _FakeDataset:
    """A dataset's metadata without signals (for runs on a given feature table)."""

    def __init__(self, meta):
        self.meta = meta
        self.spec = D.DatasetSpec(**TINY)

    @property
    def digest(self):
        return hashlib.sha256(self.meta.to_json().encode()).hexdigest()


def fake_features(meta, seed=0, strength=1.0):
    """A feature table: ``f`` separates cracked from healthy (with a unit offset), ``g`` is noise."""
    rng = np.random.default_rng(seed)
    offset = rng.normal(0, 0.5, meta["unit"].max() + 1)[meta["unit"].to_numpy()]
    y = meta["cracked"].to_numpy()
    return pd.DataFrame({"f": strength * y + offset + rng.normal(0, 1, len(meta)),
                         "g": rng.normal(0, 1, len(meta)),
                         "unit": meta["unit"].to_numpy(), "recording": meta["recording"].to_numpy()})


@pytest.mark.parametrize("name", sorted(n for n, t in tasks.TASKS.items() if t.kind == "detect"))
def test_identity_memoriser_scores_at_chance_on_every_task(name, tmp_path):
    """Leakage: test units are disjoint from training units (and shift tracks hold out their
    condition), so a model that memorises unit and recording identity scores exactly at chance."""
    ds = _FakeDataset(_fake_meta())
    feats = ds.meta[["unit", "recording"]]
    entry = ModelEntry(name="mem", **{"import": "tests.test_bench:Memoriser"})
    rec = runner.run_one(tasks.get(name), ds, feats, entry, 0, tmp_path)
    assert rec["scores"]["auroc"] == pytest.approx(0.5)
    # the same memoriser scored on its own training recordings is perfect: the test can fail
    mem = Memoriser().fit(feats, ds.meta["cracked"].astype(int))
    assert metrics.auroc(ds.meta["cracked"], mem.decision_function(feats)) == 1.0


@pytest.mark.parametrize("name", sorted(tasks.TASKS))
def test_splits_are_disjoint_in_units_and_recordings(name):
    meta = _fake_meta(12)
    task = tasks.get(name)
    for seed in range(task.repetitions):
        for sp in task.splits(meta, seed):
            sets = {k: set(sp[k]) for k in ("train", "val", "test")}
            assert not (sets["train"] & sets["test"])
            assert not (sets["val"] & sets["test"])
            assert not (sets["train"] & sets["val"])
            units = {k: set(meta.unit.iloc[sp[k]]) for k in ("train", "val", "test")}
            assert not (units["train"] & units["test"])
            assert not (units["val"] & units["test"])
            assert not (units["train"] & units["val"])
            if task.holdout:
                held = task.holdout_values(meta)
                assert set(meta[task.holdout].iloc[sp["test"]]) == set(held)
                assert not set(meta[task.holdout].iloc[sp["train"]]) & set(held)
                assert not set(meta[task.holdout].iloc[sp["val"]]) & set(held)
            if task.max_cl:
                for k in ("test", "val"):
                    t = meta.iloc[sp[k]]
                    assert t.loc[t.cracked, "crack_level_pct"].max() <= 10.0


def test_metrics_against_sklearn():
    from sklearn.metrics import roc_auc_score

    rng = np.random.default_rng(0)
    y = rng.random(300) < 0.4
    s = rng.normal(size=300) + y
    s[:20] = np.round(s[:20])  # ties
    assert metrics.auroc(y, s) == pytest.approx(roc_auc_score(y, s), abs=1e-12)
    # threshold flags at most 1 % of healthy
    thr = metrics.threshold_at_fpr(s[~y], 0.01)
    assert np.mean(s[~y] > thr) <= 0.01
    lv = np.where(y, rng.choice([5.0, 20.0, 40.0], size=300), 0.0)
    assert metrics.earliest_detectable(y, y, lv) == 5.0
    assert metrics.earliest_detectable(y & (lv != 5.0), y, lv) == 20.0
    assert metrics.earliest_detectable(y & (lv != 40.0), y, lv) == np.inf  # the largest level must be detected too
    # the oracle operating point reads its threshold off the same healthy scores
    assert metrics.oracle_tpr_at_fpr(y, s, 0.01) == np.mean(s[y] > np.sort(s[~y])[-1 - int(0.01 * (~y).sum())])


def test_bad_configs_fail_at_once_naming_the_key(tmp_path):
    good = (tmp_path / "good.toml")
    from gearbench import paths

    base = paths.builtin_configs()["quick"].read_text()
    good.write_text(base)
    load_config(good)
    cases = {
        "wrong_key": (base.replace('seeds = [0]', 'seeds = [0]\nseedz = 3'), "seedz"),
        "bad_range": (base.replace("units = 24", "units = 1"), "units"),
        "unknown_model": (base.replace('name = "random"', 'name = "no_such_model"'), "no_such_model"),
        "bad_snr": (base.replace("snr_db = [20.0]", "snr_db = [200.0]"), "snr_db"),
        "unknown_task": (base.replace('name = "early"', 'name = "earlyy"'), "earlyy"),
        "seed_out_of_protocol": (base.replace('seeds = [0]', 'seeds = [0, 9]'), r"benchmark.seeds.*seed = 9"),
        "bad_grid": (base.replace('name = "logreg"', 'name = "logreg"\nparam_grid = { C = [] }'), "non-empty"),
        "bad_model_tasks": (base.replace('name = "logreg"', 'name = "logreg"\ntasks = ["detectt"]'),
                            r"models\[5\].tasks.*detectt"),
    }
    for label, (text, key) in cases.items():
        assert text != base, label
        p = tmp_path / f"{label}.toml"
        p.write_text(text)
        with pytest.raises(ValueError, match=key):
            load_config(p)
    assert not (tmp_path / "results").exists()


def test_result_records_are_immutable_json(tiny, tmp_path):
    feats = runner.featurize(tiny, progress=False)
    entry = ModelEntry(name="threshold:raw_rms")
    rec = runner.run_one(tasks.get("detect"), tiny, feats, entry, 3, tmp_path)
    (path,) = (tmp_path / "detect" / "threshold_raw_rms").glob("seed3-*.json")
    assert path.name == f"seed3-{rec['key'][:16]}.json"
    on_disk = json.loads(path.read_text())
    assert on_disk["dataset_hash"] == tiny.spec.content_hash()
    assert on_disk["seed"] == 3
    assert on_disk["dataset_digest"] == tiny.digest
    assert runner.is_sealed(on_disk)
    for key in ("package_version", "wall_time_s", "scores", "folds", "test", "protocol", "key_fields"):
        assert key in on_disk
    mtime = path.stat().st_mtime_ns
    again = runner.run_one(tasks.get("detect"), tiny, feats, entry, 3, tmp_path)
    assert path.stat().st_mtime_ns == mtime
    assert again["created"] == rec["created"]
    shutil.rmtree(tmp_path / "detect")
