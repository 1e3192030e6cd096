"""Faults of the benchmark: stale or mixed records, code from configs, paths
out of the results folder, failing user models.  Every fault is real: records edited on disk, configs
that would run a shell command, estimators that raise."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin

from gearbench.bench import leaderboard, runner, tasks
from gearbench.bench import models as registry
from gearbench.bench.config import ModelEntry, load_config
from gearbench.cli import main
from tests.test_bench import _fake_meta, _FakeDataset, fake_features

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fake():
    meta = _fake_meta(8)
    return _FakeDataset(meta), fake_features(meta)


class Noisy(ClassifierMixin, BaseEstimator):
    """Scores ``f`` plus ``noise`` times a fixed pseudo-random draw per recording."""

    def __init__(self, noise=0.0):
        self.noise = noise

    def fit(self, X, y):
        self.classes_ = np.array([0, 1])
        return self

    def decision_function(self, X):
        draw = np.random.default_rng(0).normal(size=int(X["recording"].max()) + 1)[X["recording"].to_numpy()]
        return X["f"].to_numpy() + self.noise * draw


class Boom(ClassifierMixin, BaseEstimator):
    """Raises inside ``fit`` (``where="fit"``) or returns NaN scores (``where="nan"``)."""

    def __init__(self, where="fit"):
        self.where = where

    def fit(self, X, y):
        if self.where == "fit":
            raise ZeroDivisionError("bad luck in the user's code")
        self.classes_ = np.array([0, 1])
        return self

    def decision_function(self, X):
        return np.full(len(X), np.nan)


NOISY = "tests.test_faults_bench:Noisy"


# -- stale and mixed records (item 4) ---------------------------------------------------------------
def test_changed_params_are_recomputed_and_equal_params_reused(fake, tmp_path):
    ds, feats = fake
    task = tasks.get("detect")
    a = runner.run_one(task, ds, feats, ModelEntry(name="noisy", params={"noise": 0.0}, **{"import": NOISY}), 0,
                       tmp_path)
    (pa,) = (tmp_path / "detect" / "noisy").glob("*.json")
    mtime = pa.stat().st_mtime_ns
    b = runner.run_one(task, ds, feats, ModelEntry(name="noisy", params={"noise": 3.0}, **{"import": NOISY}), 0,
                       tmp_path)
    assert b["key"] != a["key"]
    assert b["scores"]["auroc"] < a["scores"]["auroc"] - 0.05  # recomputed, not reused
    assert len(list((tmp_path / "detect" / "noisy").glob("*.json"))) == 2  # the old record is left untouched
    again = runner.run_one(task, ds, feats, ModelEntry(name="noisy", params={"noise": 0.0}, **{"import": NOISY}), 0,
                           tmp_path)
    assert again["key"] == a["key"]
    assert pa.stat().st_mtime_ns == mtime
    # other things that determine a record: the grid, the dataset content, the seed
    g = runner.run_one(task, ds, feats, ModelEntry(name="noisy", param_grid={"noise": [0.0, 3.0]}, **{"import": NOISY}),
                       0, tmp_path)
    other = _FakeDataset(_fake_meta(8).assign(load_nm=lambda m: m.load_nm + 1))
    d = runner.run_one(task, other, feats, ModelEntry(name="noisy", params={"noise": 0.0}, **{"import": NOISY}), 0,
                       tmp_path)
    s = runner.run_one(task, ds, feats, ModelEntry(name="noisy", params={"noise": 0.0}, **{"import": NOISY}), 1,
                       tmp_path)
    assert len({a["key"], g["key"], d["key"], s["key"]}) == 4


def test_an_edited_record_is_recomputed_not_reused(fake, tmp_path):
    ds, feats = fake
    entry = ModelEntry(name="threshold:f")
    rec = runner.run_one(tasks.get("detect"), ds, feats, entry, 0, tmp_path)
    (path,) = (tmp_path / "detect" / "threshold_f").glob("*.json")
    doc = json.loads(path.read_text())
    doc["test"]["score"][0] += 1000.0  # a flipped score: same key, wrong content
    path.write_text(json.dumps(doc))
    again = runner.run_one(tasks.get("detect"), ds, feats, entry, 0, tmp_path)
    assert again["test"]["score"][0] == rec["test"]["score"][0]
    assert runner.is_sealed(json.loads(path.read_text()))
    path.write_text(path.read_text()[:100])  # truncated
    assert runner.run_one(tasks.get("detect"), ds, feats, entry, 0, tmp_path)["test"] == rec["test"]


def test_mixed_records_are_refused(fake, tmp_path):
    ds, feats = fake
    a = runner.run_one(tasks.get("detect"), ds, feats, ModelEntry(name="threshold:f"), 0, tmp_path)
    other = _FakeDataset(_fake_meta(8).assign(load_nm=lambda m: m.load_nm + 1))
    b = runner.run_one(tasks.get("detect"), other, feats, ModelEntry(name="threshold:f"), 1, tmp_path)
    with pytest.raises(ValueError, match=r"dataset_digest.*mixed"):
        leaderboard.analyse([a, b], n_boot=100)
    with pytest.raises(ValueError, match="repeated"):
        leaderboard.analyse([a, a], n_boot=100)
    old = {"task": "detect", "model": "x", "seed": 0, "scores": {"auroc": 0.9}}  # a record of the old layout
    with pytest.raises(ValueError, match="not a result record of this version"):
        leaderboard.analyse([a, old], n_boot=100)


TINY_RUN = """
[benchmark]
name = "{name}"
seeds = {seeds}
results = "{results}"
datasets_root = "{root}"
n_boot = 200

[datasets.tiny]
preset = "A"
scenarios = ["uniform"]
depths_mm = [0.0, 1.2]
speeds_rpm = [2400.0]
loads_nm = [60.0]
snr_db = [20.0]
draws = 2
units = 4
revolutions = 1
fs = 40000.0
points_per_mesh = 20
n_slices = 4

[[tasks]]
name = "detect"
dataset = "tiny"

{models}
"""


@pytest.fixture(scope="module")
def data_root(tmp_path_factory):
    """One datasets folder for the module: the tiny dataset is built once."""
    return tmp_path_factory.mktemp("data")


def _config(tmp_path, name="a", seeds="[0]", models='[[models]]\nname = "random"', root=None):
    p = tmp_path / f"{name}.toml"
    p.write_text(TINY_RUN.format(name=name, seeds=seeds, results=tmp_path / "res", root=root or tmp_path / "data",
                                 models=models))
    return p


def test_leaderboard_renders_the_manifest_only_and_says_so(tmp_path, capsys, data_root):
    assert main(["run", str(_config(tmp_path, "a", "[0, 1]", root=data_root)), "--workers", "1"]) == 0
    capsys.readouterr()
    cfg_b = _config(tmp_path, "b", "[0]", '[[models]]\nname = "threshold:residual_kurtosis"', root=data_root)
    assert main(["run", str(cfg_b), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    # one seed: no "mean over 2 seeds"; the records of config a are not mixed in, and the output says so
    assert "1 of 5 repetitions (seed 0; no refit variance in the intervals)" in out
    assert "random" not in out.split("note:")[0] + out.split("==")[1]
    assert "note: 2 result record(s)" in out
    assert "other configs" in out
    records, manifest = runner.load_results(tmp_path / "res")
    assert [r["model"] for r in records] == ["threshold:residual_kurtosis"]
    assert manifest["benchmark"] == "b"
    (tmp_path / "res" / "detect" / "junk").mkdir()
    (tmp_path / "res" / "detect" / "junk" / "seed0-zzz.json").write_text("{not json")  # an odd file: counted
    assert main(["leaderboard", str(tmp_path / "res"), "--out", str(tmp_path / "lb")]) == 0
    assert "3 result record(s)" in (tmp_path / "lb" / "leaderboard.md").read_text()
    # a listed record edited after the run is refused, naming the file
    listed = tmp_path / "res" / manifest["records"][0]["path"]
    doc = json.loads(listed.read_text())
    doc["test"]["score"] = [0.0] * len(doc["test"]["score"])
    listed.write_text(json.dumps(doc))
    assert main(["leaderboard", str(tmp_path / "res")]) == 2
    err = capsys.readouterr().err
    assert listed.name in err
    assert "changed after the run" in err
    # no manifest: a clear error, not a crash
    (tmp_path / "res" / "manifest.json").unlink()
    assert main(["leaderboard", str(tmp_path / "res")]) == 2
    assert "no run manifest" in capsys.readouterr().err


def test_a_point_outside_its_interval_still_plots(fake, tmp_path):
    """The old leaderboard crashed on negative error bars; intervals are drawn as segments now."""
    ds, feats = fake
    board = leaderboard.analyse([runner.run_one(tasks.get("detect"), ds, feats, ModelEntry(name="random"), 0,
                                                tmp_path)], n_boot=100)
    m = board.tasks["detect"].models[0]
    m.scores["auroc"] = (0.2, 0.5, 0.6)
    assert os.path.getsize(leaderboard.to_png(board, tmp_path / "lb.png")) > 1000


# -- code and paths from configs (item 8) --------------------------------------------------------------
def test_an_import_that_is_not_an_estimator_class_is_refused_without_calling_it(tmp_path):
    marker = tmp_path / "pwned"
    cfg = _config(tmp_path, "evil", models=f'[[models]]\nname = "evil"\nimport = "os:system"\n'
                                            f'params = {{ command = "touch {marker}" }}')
    with pytest.raises(ValueError, match=r"os:system.*nothing was imported.*--allow-import"):
        load_config(cfg)
    with pytest.raises(ValueError, match=r"os:system.*refused without calling it"):
        load_config(cfg, allow_import=True)
    assert main(["run", str(cfg)]) == 2
    assert main(["run", str(cfg), "--allow-import"]) == 2
    assert not marker.exists()
    assert not (tmp_path / "res").exists()
    for path, why in (("collections:OrderedDict", "without a fit method"), ("os.path:join", "not an estimator"),
                      ("os", "must look like"), ("no_such_module_xyz:Thing", "cannot be imported")):
        with pytest.raises(ValueError, match=why):
            registry.resolve("m", {}, path)
    # accepted: an estimator class, or a function marked as a model factory
    assert registry.resolve("m", {}, NOISY).source == "import"
    assert registry.resolve("m", {}, "tests.test_faults_bench:marked_factory").build({}, 0).noise == 0.5


@registry.model_factory
def marked_factory(noise=0.5):
    return Noisy(noise=noise)


@pytest.mark.parametrize("label", ["..", "../outside", "a/b", ".hidden", "x/../../y", "", "a\\b", "c..d"])
def test_labels_that_are_not_plain_names_are_refused(tmp_path, label):
    cfg = _config(tmp_path, "lab", models=f'[[models]]\nname = "random"\nlabel = "{label}"')
    with pytest.raises(ValueError, match="label"):
        load_config(cfg)
    with pytest.raises(ValueError, match="not a plain name"):
        ModelEntry(name="random", label=label)
    assert not (tmp_path / "res").exists()
    assert not (tmp_path / "outside").exists()


def test_plain_labels_and_names_stay_inside_the_results_folder(fake, tmp_path):
    ds, feats = fake
    rec = runner.run_one(tasks.get("detect"), ds, feats, ModelEntry(name="threshold:f", label="rms-v2.1"), 0,
                         tmp_path / "res")
    assert rec
    assert [p.parent.name for p in (tmp_path / "res").rglob("*.json")] == ["rms-v2.1"]
    with pytest.raises(ValueError, match="plain name"):
        registry.resolve("threshold:../../etc")


# -- a failing user model (item 7) ---------------------------------------------------------------------
def test_a_model_that_raises_is_named_with_task_seed_and_fold(fake, tmp_path, capsys, data_root):
    ds, feats = fake
    boom = ModelEntry(name="boom", **{"import": "tests.test_faults_bench:Boom"})
    with pytest.raises(runner.ModelError) as exc:
        runner.run_one(tasks.get("shift_load"), ds, feats, boom, 2, tmp_path)
    msg = str(exc.value)
    for part in ("model 'boom'", "task 'shift_load'", "seed 2", "fold 0", "fit", "ZeroDivisionError",
                 "bad luck in the user's code"):
        assert part in msg
    with pytest.raises(runner.ModelError, match=r"model 'nan' on task 'detect' .*seed 0, fold 0.*non-finite"):
        runner.run_one(tasks.get("detect"), ds, feats,
                       ModelEntry(name="nan", params={"where": "nan"}, **{"import": "tests.test_faults_bench:Boom"}),
                       0, tmp_path)
    # through the command line: one line naming model and task, exit status 1, nothing half-written
    cfg = _config(tmp_path, "boom", models='[[models]]\nname = "boom"\nimport = "tests.test_faults_bench:Boom"',
                  root=data_root)
    assert main(["run", str(cfg), "--workers", "1", "--allow-import"]) == 1
    err = [line for line in capsys.readouterr().err.splitlines() if "Traceback" in line or "error" in line]
    assert len(err) == 1
    assert "model 'boom' on task 'detect'" in err[0]
    assert "fold 0" in err[0]
    assert not list((tmp_path / "res").rglob("seed*.json"))
    assert not (tmp_path / "res" / "manifest.json").exists()


def test_unknown_and_unsuitable_models_are_named():
    with pytest.raises(ValueError, match="no_such_model"):
        registry.resolve("no_such_model")
    with pytest.raises(TypeError, match="without decision_function or predict_proba"):
        registry.check_estimator_like(registry.resolve("mean").build({}, 0), "mean", "detect")


def test_parallel_jobs_write_the_same_records_as_one_process(tmp_path, data_root):
    """``--jobs 2`` (spawned processes, one thread each) gives every record the same key and scores; a model
    that does not serve the task (the depth model ``mean`` on ``detect``) is skipped as in one process."""
    models = ('[[models]]\nname = "random"\n[[models]]\nname = "logreg"\n[[models]]\nname = "threshold:raw_rms"'
              '\n[[models]]\nname = "mean"')
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    assert main(["run", str(_config(one, "p", models=models, root=data_root)), "--workers", "1"]) == 0
    assert main(["run", str(_config(two, "p", models=models, root=data_root)), "--workers", "1",
                 "--jobs", "2"]) == 0
    r1, _m1 = runner.load_results(one / "res")
    r2, m2 = runner.load_results(two / "res")
    assert [r["key"] for r in r1] == [r["key"] for r in r2]
    assert len(r1) == 3
    for a, b in zip(r1, r2, strict=True):
        assert a["test"] == b["test"]
        assert a["folds"][0]["thresholds"] == b["folds"][0]["thresholds"]
    assert m2["computed"] == 3


def test_a_killed_parallel_run_leaves_no_fitting_process_behind(tmp_path, data_root):
    """SIGKILL of `gearbench run --jobs 2`: its spawned fitting processes exit with it (they used to go on
    fitting, orphaned, until their jobs ran out)."""
    import signal

    psutil = pytest.importorskip("psutil")
    models = "\n".join(f'[[models]]\nname = "{m}"' for m in ("random", "logreg", "random_forest", "hgb"))
    cfg = _config(tmp_path, "kill", "[0, 1, 2, 3, 4]", models, root=data_root)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-m", "gearbench", "run", str(cfg), "--jobs", "2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 240
        workers = []
        while time.monotonic() < deadline and proc.poll() is None:   # kill once the workers are fitting
            workers = [c for c in parent.children(recursive=True) if "spawn_main" in " ".join(c.cmdline())]
            if len(workers) >= 2 and any((tmp_path / "res").rglob("seed*.json")):
                break
            time.sleep(0.2)
        assert len(workers) >= 2, "the run ended before its fitting processes started"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        _gone, alive = psutil.wait_procs(workers, timeout=60)
        assert not alive, f"fitting processes still running after the run was killed: {[p.pid for p in alive]}"
    finally:
        if proc.poll() is None:
            proc.kill()
