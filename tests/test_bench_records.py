"""Record keys and seals are pinned: splitting or moving the code that computes them must not change a byte.

A changed key recomputes every record of every results folder, so the keys of fixed fields are pinned
here (values computed by the code before the runner was split into modules).
"""

from types import SimpleNamespace

import numpy as np

from gearbench import __version__
from gearbench.bench import metrics, runner
from gearbench.bench.featurize import FEATURES_VERSION

FIELDS = {"schema": 3, "dataset_hash": "ab" * 32, "seed": np.int64(2), "params": {"b": 1.5, "a": [1, 2]},
          "nan": float("nan"), "inf": -np.inf, "flag": np.bool_(True), "level": np.float32(0.25)}


def test_record_key_pinned():
    assert runner.canonical(FIELDS) == ('{"dataset_hash":"' + "ab" * 32 + '","flag":true,"inf":"-inf","level":0.25,'
                                        '"nan":null,"params":{"a":[1,2],"b":1.5},"schema":3,"seed":2}')
    assert runner.record_key(FIELDS) == KEY


def test_seal_pinned():
    rec = runner.seal(dict(FIELDS), secret=b"s" * 32)
    assert rec["digest"] == KEY  # the digest is the SHA-256 of the same canonical JSON
    assert rec["mac"] == MAC
    assert runner.is_sealed(rec, b"s" * 32)
    assert not runner.is_sealed(rec, b"t" * 32)
    rec["seed"] = 3
    assert not runner.is_sealed(rec)


def test_key_fields_pinned():
    task = SimpleNamespace(identity=lambda: {"task": "detect", "task_version": 7})
    ds = SimpleNamespace(spec=SimpleNamespace(content_hash=lambda: "c" * 64), digest="d" * 64)
    entry = SimpleNamespace(display="rms", name="threshold:rms", import_=None, params={"x": 1})
    resolved = SimpleNamespace(implementation={"module": "m", "qualname": "q", "sha256": "e" * 64},
                               calibration="val")
    fields = runner.key_fields(task, ds, entry, resolved, {"x": [1, 2]}, 4, "features")
    assert fields == {
        "schema": 3, "dataset_hash": "c" * 64, "dataset_digest": "d" * 64, "task": "detect", "task_version": 7,
        "features_version": FEATURES_VERSION, "input": {"kind": "features", "features_version": FEATURES_VERSION},
        "model": "rms", "model_name": "threshold:rms", "import": None,
        "implementation": {"module": "m", "qualname": "q", "sha256": "e" * 64}, "params": {"x": 1},
        "param_grid": {"x": [1, 2]}, "calibration": "val", "target_fprs": list(metrics.TARGET_FPRS),
        "package_version": __version__, "seed": 4,
        "validation_use": "grid and thresholds on the validation units; X_val from early-stopping units among "
                          "the training units"}
    tsa = runner.key_fields(task, ds, entry, resolved, {}, 4, "tsa")["input"]
    assert tsa == {"kind": "tsa", "points_per_rev": 512}


KEY = "1c2b4812a81ac49473b9ed7c33c5070d6471fe3a7e9a3780da2f1fadeac7da2c"
MAC = "3c41988e0786b691c66a288692784668ff93de0bb0acf3d306054253915c4cb9"
