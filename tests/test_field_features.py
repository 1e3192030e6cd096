"""Order-tracked features of field-tier datasets, and the ideal tier's features unchanged bit for bit."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from gearbench import datasets as D
from gearbench.bench import featurize
from gearbench.bench.signals_input import tsa_matrix

IDEAL = {"name": "ideal-pin", "preset": "A", "scenarios": ["uniform"], "depths_mm": [0.0, 0.8], "speeds_rpm": [2400.0],
         "loads_nm": [60.0], "snr_db": [20.0], "draws": 1, "units": 3, "revolutions": 2, "fs": 50000.0}
#: recorded at commit 8691704 (before field-tier features existed): SHA-256 of the float64 feature table, of
#: its column names, and of the float32 synchronous residuals (512 points per revolution) of IDEAL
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
