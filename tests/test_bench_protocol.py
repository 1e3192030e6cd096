"""The benchmark protocol: repeated grouped k-fold over units, validation use, deployed
thresholds that never see test data, the vectorised unit bootstrap, paired and rank comparisons."""

from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from sklearn.base import BaseEstimator, ClassifierMixin

from gearbench import testing
from gearbench.bench import leaderboard, metrics, runner, tasks
from gearbench.bench import models as registry
from gearbench.bench.config import ModelEntry
from tests.test_bench import _fake_meta, _FakeDataset, fake_features

DETECT_TASKS = sorted(n for n, t in tasks.TASKS.items() if t.kind == "detect")


@pytest.fixture(scope="module")
def fake():
    meta = _fake_meta(12)
    return _FakeDataset(meta), fake_features(meta)


# -- resampling ------------------------------------------------------------------------------------
def test_seeds_vary_the_test_units():
    task = tasks.get("detect")
    units = np.arange(20)
    partitions = []
    for seed in range(task.repetitions):
        folds = task.unit_folds(units, seed)
        partitions.append(frozenset(frozenset(f["test"].tolist()) for f in folds))
    assert len(set(partitions)) == task.repetitions  # every repetition cuts the units differently
    a, b = task.unit_folds(units, 0), task.unit_folds(units, 1)
    assert set(a[0]["test"]) != set(b[0]["test"])
    assert all(np.array_equal(x["test"], y["test"]) for x, y in zip(a, task.unit_folds(units, 0), strict=True))


@pytest.mark.parametrize("name", sorted(tasks.TASKS))
def test_every_unit_is_tested_once_per_repetition(name):
    meta = _fake_meta(12)
    task = tasks.get(name)
    for seed in range(task.repetitions):
        folds = task.splits(meta, seed)
        assert len(folds) == task.folds
        tested = np.concatenate([np.unique(meta.unit.to_numpy()[sp["test"]]) for sp in folds])
        assert sorted(tested) == list(range(12))  # each unit exactly once
        for f, sp in enumerate(folds):  # validation = the next fold's test units
            assert set(sp["units"]["val"]) == set(folds[(f + 1) % len(folds)]["units"]["test"])
            assert len(set(sp["units"]["train"]) | set(sp["units"]["val"]) | set(sp["units"]["test"])) == 12


def test_small_datasets_get_one_fold_per_unit_and_bad_seeds_are_refused():
    task = tasks.get("detect")
    assert len(task.unit_folds(np.arange(4), 0)) == 4
    with pytest.raises(ValueError, match="at least 3 units"):
        task.unit_folds(np.arange(2), 0)
    with pytest.raises(ValueError, match=r"seed = 5 is outside the allowed range \[0, 4\]"):
        task.unit_folds(np.arange(10), 5)


def test_records_state_their_folds_and_test_units(fake, tmp_path):
    ds, feats = fake
    rec = runner.run_one(tasks.get("shift_load"), ds, feats, ModelEntry(name="threshold:f"), 2, tmp_path)
    assert rec["protocol"] == tasks.get("shift_load").protocol()
    assert rec["repetition"] == 2
    t = rec["test"]
    by_fold = {f["fold"]: f for f in rec["folds"]}
    assert len(by_fold) == 5
    for f in by_fold.values():
        assert not set(f["test_units"]) & (set(f["train_units"]) | set(f["val_units"]))
        assert f["n_test"] == sum(1 for x in t["fold"] if x == f["fold"])
    for unit, fold in zip(t["unit"], t["fold"], strict=True):
        assert unit in by_fold[fold]["test_units"]
    assert sorted(u for f in by_fold.values() for u in f["test_units"]) == list(range(12))
    held = ds.meta.set_index("recording").loc[t["recording"], "load_nm"]
    assert set(held) == {60.0}
    assert len(set(t["recording"])) == len(t["recording"])


# -- validation: grids, X_val, X_target ---------------------------------------------------------------
class Tunable(ClassifierMixin, BaseEstimator):
    """Scores the feature ``f`` when ``informative``, else noise; ``offset`` changes nothing."""

    def __init__(self, informative=True, offset=0.0):
        self.informative = informative
        self.offset = offset

    def fit(self, X, y):
        self.classes_ = np.array([0, 1])
        return self

    def decision_function(self, X):
        col = "f" if self.informative else "g"
        return X[col].to_numpy() + self.offset


class Spy(ClassifierMixin, BaseEstimator):
    """Records what ``fit`` receives (class-level log, the runner builds its own instances)."""

    seen: ClassVar[list] = []

    def fit(self, X, y, X_val=None, y_val=None, X_target=None):
        Spy.seen.append({"train": set(X["recording"]), "val": set(X_val["recording"]), "y_val": np.asarray(y_val),
                         "target": set(X_target["recording"]), "target_columns": list(X_target.columns)})
        self.classes_ = np.array([0, 1])
        return self

    def decision_function(self, X):
        return X["f"].to_numpy()


def test_grid_is_selected_on_validation_ties_first(fake, tmp_path):
    ds, feats = fake
    entry = ModelEntry(name="tun", param_grid={"informative": [False, True], "offset": [0.0, 5.0]},
                       **{"import": "tests.test_bench_protocol:Tunable"})
    rec = runner.run_one(tasks.get("detect"), ds, feats, entry, 0, tmp_path)
    for f in rec["folds"]:
        assert [c["params"] for c in f["candidates"]] == [
            {"informative": False, "offset": 0.0}, {"informative": False, "offset": 5.0},
            {"informative": True, "offset": 0.0}, {"informative": True, "offset": 5.0}]
        assert f["chosen_params"] == {"informative": True, "offset": 0.0}  # the tie at offset 5 keeps the first
        vals = [c["val_score"] for c in f["candidates"]]
        assert vals[2] == vals[3] > max(vals[:2])
    # a registered grid is used the same way; a param fixed in the config is not tuned
    registry.register("tunable_test", ("detect",), lambda p, seed: Tunable(**p),
                      param_grid={"informative": [False, True]})
    try:
        rec = runner.run_one(tasks.get("detect"), ds, feats, ModelEntry(name="tunable_test"), 0, tmp_path)
        assert all(f["chosen_params"] == {"informative": True} for f in rec["folds"])
        fixed = runner.run_one(tasks.get("detect"), ds, feats,
                               ModelEntry(name="tunable_test", params={"informative": False}), 0, tmp_path)
        assert fixed["param_grid"] == {}
        assert all(len(f["candidates"]) == 1 for f in fixed["folds"])
    finally:
        registry._REGISTRY.pop("tunable_test")


def test_fit_receives_validation_units_and_unlabelled_targets(fake, tmp_path):
    ds, feats = fake
    Spy.seen.clear()
    spy = ModelEntry(name="spy", **{"import": "tests.test_bench_protocol:Spy"})
    rec = runner.run_one(tasks.get("detect"), ds, feats, spy, 1, tmp_path)
    assert rec["transductive"] is True
    assert len(Spy.seen) == 5
    rec_of = ds.meta["recording"].to_numpy()
    unit_of = ds.meta.set_index("recording")["unit"]
    for f, seen, folded in zip(tasks.get("detect").splits(ds.meta, 1), Spy.seen, rec["folds"], strict=True):
        # X_val of a fit comes from early-stopping units among the training units, never from the
        # validation units (grid and thresholds) or the test units: no validation unit is used twice
        es = set(folded["early_stop_units"])
        assert es
        assert es < set(f["units"]["train"].tolist())
        assert set(unit_of[list(seen["val"])]) == es
        assert not seen["val"] & set(rec_of[f["val"]])
        assert not seen["val"] & set(rec_of[f["test"]])
        assert seen["train"] | seen["val"] == set(rec_of[f["train"]])
        assert not seen["train"] & seen["val"]
        assert seen["target"] == set(rec_of[f["test"]])
        es_rows = np.flatnonzero(np.isin(ds.meta["unit"].to_numpy(), sorted(es)))
        np.testing.assert_array_equal(np.sort(seen["y_val"]), np.sort(ds.meta["cracked"].to_numpy()[es_rows]))
        assert seen["target_columns"] == list(feats.columns)  # inputs only: no label, no metadata column
    plain = runner.run_one(tasks.get("detect"), ds, feats, ModelEntry(name="threshold:f"), 1, tmp_path)
    assert plain["transductive"] is False


def test_thresholds_are_calibrated_on_healthy_train_or_validation_recordings(fake, tmp_path):
    ds, feats = fake
    y = ds.meta["cracked"].to_numpy()
    learned = runner.run_one(tasks.get("detect"), ds, feats,
                             ModelEntry(name="tun", **{"import": "tests.test_bench_protocol:Tunable"}), 0, tmp_path)
    fixed = runner.run_one(tasks.get("detect"), ds, feats, ModelEntry(name="threshold:f"), 0, tmp_path)
    for f, a, b in zip(tasks.get("detect").splits(ds.meta, 0), learned["folds"], fixed["folds"], strict=True):
        assert a["n_calibration_healthy"] == int((~y[f["val"]]).sum())  # learned: validation units only
        assert b["n_calibration_healthy"] == int((~y[f["val"]]).sum() + (~y[f["train"]]).sum())
        est = registry.resolve("threshold:f").build({}, 0).fit(feats.iloc[f["train"]], y[f["train"]].astype(int))
        rows = np.concatenate([f["val"], f["train"]])
        cal = est.decision_function(feats.iloc[rows])[~y[rows]]
        assert b["thresholds"]["0.01"] == metrics.threshold_at_fpr(cal, 0.01)


@pytest.mark.parametrize("model", ["threshold:f", "tests.test_bench_protocol:Tunable"])
def test_a_deployed_threshold_never_sees_test_data(fake, tmp_path, model):
    """Acceptance 2: shifting the healthy test recordings of fold 0 leaves its deployed thresholds where
    they were and changes the realised false-alarm rate."""
    ds, feats = fake
    entry = ModelEntry(name="m", **{"import": model}) if ":" in model and "." in model.split(":")[0] \
        else ModelEntry(name=model)
    task = tasks.get("detect")
    before = runner.run_one(task, ds, feats, entry, 0, tmp_path / "a")
    test0 = task.splits(ds.meta, 0)[0]["test"]
    healthy0 = test0[~ds.meta["cracked"].to_numpy()[test0]]
    shifted = feats.copy()
    shifted.loc[shifted.index[healthy0], "f"] += 100.0
    after = runner.run_one(task, ds, shifted, entry, 0, tmp_path / "b")
    assert after["folds"][0]["thresholds"] == before["folds"][0]["thresholds"]

    def fpr0(rec):
        t = rec["test"]
        thr = rec["folds"][0]["thresholds"]["0.01"]
        s = [sc for sc, f, y in zip(t["score"], t["fold"], t["target"], strict=True) if f == 0 and y == 0]
        return np.mean(np.asarray(s) > thr)

    assert fpr0(before) < 0.2
    assert fpr0(after) == 1.0
    # a threshold read off the test healthy scores (the oracle) would have moved: the test can fail
    assert metrics.threshold_at_fpr(shifted["f"].to_numpy()[healthy0]) != metrics.threshold_at_fpr(
        feats["f"].to_numpy()[healthy0])


# -- the unit bootstrap -----------------------------------------------------------------------------
def test_vectorised_bootstrap_equals_the_plain_loop():
    """Same resamples → the same replicates (bit for bit for the integer statistics) and intervals."""
    rng = np.random.default_rng(7)
    unit = np.repeat(np.arange(15), 24)
    rep = np.tile(np.repeat([0, 1], 12), 15)
    fold = (unit * 3 + rep) % 5
    y = rng.random(unit.size) < 0.6
    s = np.round(rng.normal(size=unit.size) + y + rng.normal(0, 0.5, 15)[unit], 1)  # ties
    level = np.where(y, rng.choice([5.0, 20.0, 40.0], unit.size), 0.0)
    flag = s > 0.8
    depth = rng.random(unit.size)
    boot = metrics.UnitBootstrap(unit, n_boot=200, seed=3)
    col, n = boot.columns(unit), boot.units.size
    stats = {"auroc": metrics.StratifiedAUROC(y, s, fold, col, n, rep),
             "tpr": metrics.weighted_rate(flag, y, col, n), "fpr": metrics.weighted_rate(flag, ~y, col, n),
             "earliest": metrics.weighted_earliest(flag, y, level, col, n),
             "mae": metrics.weighted_mae(depth, s, col, n)}
    vec = boot.replicates(stats)
    idx = {u: np.flatnonzero(unit == u) for u in boot.units}
    loop = {k: [] for k in stats}
    for b in range(boot.n_boot):
        drawn = boot.units[boot.picks[b]]
        ix = np.concatenate([idx[u] for u in drawn])
        loop["auroc"].append(np.mean([testing.resampled_auroc_loop(y[rep == r], s[rep == r], fold[rep == r],
                                                                   unit[rep == r], drawn) for r in (0, 1)]))
        loop["tpr"].append(np.mean(flag[ix][y[ix]]))
        loop["fpr"].append(np.mean(flag[ix][~y[ix]]))
        loop["earliest"].append(metrics.earliest_detectable(flag[ix], y[ix], level[ix]))
        loop["mae"].append(metrics.mae(depth[ix], s[ix]))
    for k in ("auroc", "tpr", "fpr", "earliest"):
        np.testing.assert_array_equal(vec[k][1], loop[k], err_msg=k)
    np.testing.assert_allclose(vec["mae"][1], loop["mae"], rtol=1e-13)
    for k in stats:
        method = "inverted_cdf" if k == "earliest" else "linear"
        np.testing.assert_allclose(metrics.interval(vec[k][1], method=method),
                                   metrics.interval(loop[k], method=method), rtol=1e-13)
    assert vec["auroc"][0] == np.mean([metrics.stratified_auroc(y[rep == r], s[rep == r], fold[rep == r])
                                       for r in (0, 1)])
    # the resampling is real: the replicates spread, and a differently seeded bootstrap differs
    assert np.std(vec["auroc"][1]) > 0.01
    assert not np.array_equal(metrics.UnitBootstrap(unit, 200, seed=4).counts, boot.counts)


def test_stratified_auroc_matches_sklearn_within_each_fold():
    from sklearn.metrics import roc_auc_score

    rng = np.random.default_rng(0)
    y = rng.random(200) < 0.5
    s = rng.normal(size=200) + y
    fold = np.zeros(200, int)
    assert metrics.stratified_auroc(y, s, fold) == pytest.approx(roc_auc_score(y, s), abs=1e-12)
    fold[100:] = 1  # pairs across folds are not formed: shifting one fold's scores changes nothing
    s2 = s.copy()
    s2[100:] += 50
    assert metrics.stratified_auroc(y, s2, fold) == metrics.stratified_auroc(y, s, fold)
    assert metrics.auroc(y, s2) != metrics.auroc(y, s)


# -- comparisons ------------------------------------------------------------------------------------
def test_controlled_verdicts_and_no_cross_task_claim_on_shared_units(fake, tmp_path):
    ds, feats = fake
    models = [ModelEntry(name="threshold:f"), ModelEntry(name="threshold:f", label="same_as_f"),
              ModelEntry(name="threshold:g"), ModelEntry(name="random")]
    recs = [runner.run_one(tasks.get(t), ds, feats, m, s, tmp_path) for t in DETECT_TASKS for m in models
            for s in (0, 1)]
    board = leaderboard.analyse(recs, n_boot=200)
    det = board.tasks["detect"]
    assert det.n_units == 12
    assert det.seeds == [0, 1]
    assert det.refit_variance
    assert det.calibration_resampled
    assert {m.model for m in det.models[:2]} == {"threshold:f", "same_as_f"}
    paired = {p["model"]: p for p in det.paired}
    twin = paired["same_as_f" if det.models[0].model == "threshold:f" else "threshold:f"]
    assert twin["diff"] == twin["low"] == twin["high"] == 0.0
    assert twin["verdict"] == "equivalent to the best within ±0.01"
    assert paired["random"]["high"] < 0
    assert paired["random"]["verdict"] == f"beaten by {det.models[0].model}"
    assert det.crit > 1.96  # simultaneous over the 6 pairs: wider than one marginal interval
    assert det.pairs[("random", "threshold:g")] in ("worse", "inconclusive")
    assert sum(m.p_best for m in det.models) == pytest.approx(1.0)
    assert det.models[0].p_best > 0.3
    assert {m.model: m.p_best for m in det.models}["random"] == 0.0
    for m in det.models:
        p, lo, hi = m.scores["auroc"]
        assert lo <= p <= hi
    # every task shares the dataset's units: no rank test, no aggregate over them
    assert set(board.cross) == set(DETECT_TASKS)
    assert all(not c["table"] and "no cross-dataset claim" in c["note"] for c in board.cross.values())
    paths = leaderboard.render(board, tmp_path / "lb")
    assert not (tmp_path / "lb" / "cd_detect.png").exists()
    text = (tmp_path / "lb" / "paired.md").read_text()
    assert "12 units / " in text
    assert "equivalent to the best within ±0.01" in text
    assert "simultaneous" in text
    assert "no cross-dataset claim" in Path(paths["ranks"]).read_text()


def test_resampled_auroc_is_not_biased_towards_the_within_unit_auroc():
    """Units whose own cracked recordings always outscore their healthy ones (within-unit AUROC 1) but
    whose offsets mix across units (pooled AUROC well below 1): the resample mean stays at the point
    estimate (achieved |bias| 0.002 here, tolerance 0.02), while counting pairs across two copies of a unit
    (the plain concatenation) drifts towards 1 (achieved +0.056) — the bias the correction removes."""
    rng = np.random.default_rng(11)
    n_units, per = 30, 20
    unit = np.repeat(np.arange(n_units), per)
    y = np.tile(np.arange(per) % 2 == 1, n_units)
    s = rng.normal(0, 3.0, n_units)[unit] + 0.5 * y + rng.normal(0, 0.05, unit.size)
    fold = unit % 5
    boot = metrics.UnitBootstrap(unit, n_boot=400, seed=1)
    point, reps = boot.replicates(metrics.StratifiedAUROC(y, s, fold, boot.columns(unit), boot.units.size))
    assert 0.55 < point < 0.8
    assert abs(reps.mean() - point) < 0.02
    idx = {u: np.flatnonzero(unit == u) for u in boot.units}
    naive = [metrics.stratified_auroc(y[ix], s[ix], fold[ix]) for ix in
             (np.concatenate([idx[u] for u in boot.units[p]]) for p in boot.picks)]
    assert np.mean(naive) - point > 0.04
