"""Ideal vs field track: dataset pairing, Kendall τ_b with a paired unit bootstrap, survival of the chain."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from gearbench import datasets as D
from gearbench.bench import metrics, track_comparison

BASE = {"preset": "A", "scenarios": ["uniform"], "depths_mm": [0.0, 0.8], "speeds_rpm": [2400.0], "loads_nm": [60.0],
        "snr_db": [20.0], "draws": 1, "units": 3}


def test_pairing_by_spec_up_to_the_chain():
    ideal = D.DatasetSpec(name="main", revolutions=2, fs=50000.0, **BASE)
    fld = D.DatasetSpec(name="main_field", revolutions=6, fs=51200.0, tier="field", **BASE)
    other = D.DatasetSpec(name="other_field", revolutions=6, fs=51200.0, tier="field", **{**BASE, "units": 4})
    assert track_comparison.pair_datasets({"main": ideal, "main_field": fld, "other_field": other}) == \
        {"main_field": "main"}
    twin = D.DatasetSpec(name="twin", revolutions=3, fs=50000.0, **BASE)
    with pytest.raises(ValueError, match="several ideal datasets"):
        track_comparison.pair_datasets({"main": ideal, "twin": twin, "main_field": fld})


def _records(dataset, strengths, seed=0, n_units=40, rng_seed=0):
    """Detect records of models whose cracked scores exceed healthy ones by ``strengths`` (std-normal noise)."""
    rng = np.random.default_rng(rng_seed)
    units = np.repeat(np.arange(n_units), 4)
    target = np.tile([0, 0, 1, 1], n_units)
    fold = units % 5
    out = []
    for model, s in strengths.items():
        score = rng.standard_normal(units.size) + s * target
        thr = {str(a): 1.5 for a in metrics.TARGET_FPRS}
        out.append({"task": "detect", "kind": "detect", "model": model, "seed": seed, "main_score": "auroc",
                    "dataset": dataset, "dataset_digest": dataset, "task_version": 2, "protocol": {},
                    "folds": [{"fold": f, "thresholds": thr} for f in range(5)],
                    "test": {"recording": np.arange(units.size).tolist(), "unit": units.tolist(),
                             "fold": fold.tolist(), "target": target.tolist(), "level": (10.0 * target).tolist(),
                             "score": score.tolist()}})
    return out


def _specs():
    return {"main": D.DatasetSpec(name="main", revolutions=2, fs=50000.0, **BASE),
            "main_field": D.DatasetSpec(name="main_field", revolutions=6, fs=51200.0, tier="field", **BASE)}


def _tau_by_count(a, b) -> float:
    """Independent oracle: (concordant − discordant) / (n(n−1)/2), no ties."""
    c = sum(np.sign(a[i] - a[j]) * np.sign(b[i] - b[j]) for i, j in itertools.combinations(range(len(a)), 2))
    return c / (len(a) * (len(a) - 1) / 2)


def test_tau_and_survival_on_controlled_records():
    """Same order on both tracks (strengths far apart): τ = 1 and the interval is at 1; reversed: τ = −1;
    a model at chance on the field track does not survive, the others do."""
    ideal = {"a": 3.0, "b": 2.0, "c": 1.0, "d": 0.4}
    same = _records("main", ideal) + _records("main_field", {"a": 2.5, "b": 1.6, "c": 0.8, "d": 0.0}, rng_seed=1)
    [tc] = track_comparison.compare(same, _specs(), n_boot=200)
    assert tc.task == "detect"
    assert tc.n_units == 40
    pi = np.array([tc.ideal[m][0] for m in "abcd"])
    pf = np.array([tc.field[m][0] for m in "abcd"])
    assert tc.tau[0] == pytest.approx(_tau_by_count(pi, pf))
    assert tc.tau[0] == pytest.approx(1.0)
    assert tc.tau[1] > 0.3
    assert sorted(tc.survivors) == ["a", "b", "c"]
    assert 0.6 < tc.kept["a"] <= 1.0
    rev = _records("main", ideal) + _records("main_field", {"a": 0.4, "b": 1.0, "c": 2.0, "d": 3.0}, rng_seed=2)
    [tr] = track_comparison.compare(rev, _specs(), n_boot=200)
    assert tr.tau[0] == pytest.approx(-1.0)
    assert tr.tau[2] < -0.3
    text = track_comparison.markdown([tc, tr])
    assert "| detect | main / main_field | 4 | 40 | 1 |" in text
    assert "survive" in track_comparison.findings([tc])[0]


def test_unpaired_units_are_refused():
    recs = _records("main", {"a": 2.0, "b": 1.0}) + _records("main_field", {"a": 2.0, "b": 1.0}, n_units=30)
    with pytest.raises(ValueError, match="different units"):
        track_comparison.compare(recs, _specs(), n_boot=50)


def test_kendall_tau_matches_the_pair_count():
    rng = np.random.default_rng(3)
    for _ in range(5):
        a, b = rng.standard_normal(7), rng.standard_normal(7)
        assert track_comparison.kendall_tau(a, b) == pytest.approx(_tau_by_count(a, b))


def test_cost_projection_scales_by_the_model_exponent():
    """experiments/cost_table.py: a record's CPU grows by r^k (MiniRocket k = 1.7, a threshold k = 1), times the
    repetitions; a pair measured on one track only counts at that cost on the other; the build grows by r."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "experiments" / "cost_table.py"
    spec = importlib.util.spec_from_file_location("cost_table", path)
    ct = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ct)
    rows = {("minirocket", "detect@main", "ideal"): {"cpu": 10.0, "wall": 20.0, "n": 1, "seeds": {0}},
            ("minirocket", "detect@main_field", "field"): {"cpu": 6.0, "wall": 9.0, "n": 1, "seeds": {0}},
            ("threshold:raw_rms", "detect@main", "ideal"): {"cpu": 1.0, "wall": 1.0, "n": 1, "seeds": {0}}}
    text = ct.projection(rows, {"build_cpu_s": 100.0}, (4.0, 3), {"main_field": "main"}, 1)
    fit = (10.0 + 6.0) * 4 ** 1.7 * 3 + 2 * 1.0 * 4 * 3
    assert f"fitting {fit:,.0f} CPU s" in text
    assert "build 400 CPU s" in text
    assert "1 (model, task) record(s) measured on one track only" in text
