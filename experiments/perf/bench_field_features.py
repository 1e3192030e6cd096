"""CPU per recording of building a dataset and its model inputs, ideal tier against field tier.

    python experiments/perf/bench_field_features.py [--units 3] [--field-revolutions 6]

One shard per unit of the leaderboard's `main` design (set A, 6 DOF, 2 scenarios × 5 depths, 2 SNRs, 2400 rpm,
40 N m) is built in this process (after a warm-up build, so compilation is not counted), then the feature table
and the synchronous residuals are computed; prints CPU milliseconds per recording of each step.  The field
tier records at 51.2 kHz for ``--field-revolutions`` revolutions (the leaderboard's field track: 6), the
ideal at 50 kHz for 2.  The sizing comments of the built-in leaderboard config
(gearbench/configs/leaderboard.toml) use these per-recording costs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path


def measure(spec, root) -> dict:
    from gearbench import datasets as D
    from gearbench.bench import featurize
    from gearbench.bench.signals_input import tsa_matrix

    t0 = time.process_time()
    ds = D.Dataset.open(D.build(spec, root, workers=1, progress=False))
    t1 = time.process_time()
    featurize.featurize(ds, progress=False)
    t2 = time.process_time()
    tsa_matrix(ds, 512)
    t3 = time.process_time()
    n = len(ds.meta)
    return {"n": n, "build": 1e3 * (t1 - t0) / n, "features": 1e3 * (t2 - t1) / n, "tsa": 1e3 * (t3 - t2) / n}


def main(argv=None) -> int:
    from gearbench import datasets as D

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--units", type=int, default=3)
    ap.add_argument("--field-revolutions", type=int, default=6)
    args = ap.parse_args(argv)
    base = {"preset": "A", "model": "6dof", "scenarios": ["uniform", "depth_and_length"],
            "depths_mm": [0.0, 0.1, 0.2, 0.8, 2.4], "speeds_rpm": [2400.0], "loads_nm": [40.0], "snr_db": [10.0, 20.0],
            "draws": 1, "units": args.units, "points_per_mesh": 25, "n_slices": 10}
    tiers = (("ideal", {"revolutions": 2, "fs": 50000.0}),
             ("field", {"revolutions": args.field_revolutions, "fs": 51200.0, "tier": "field",
                        "field": {"sensitivity_mv_per_g": 10.0}}))
    with tempfile.TemporaryDirectory() as tmp:
        for name, kw in tiers:     # warm-up: numba compilation and caches
            measure(D.DatasetSpec(name=f"warm-{name}", **{**base, "units": 3}, **kw), Path(tmp) / "warm")
        for name, kw in tiers:
            r = measure(D.DatasetSpec(name=name, **base, **kw), Path(tmp) / "run")
            total = r["build"] + r["features"] + r["tsa"]
            print(f"{name}: {r['n']} recordings, CPU per recording: build {r['build']:.1f} ms, features "
                  f"{r['features']:.1f} ms, synchronous residuals {r['tsa']:.1f} ms, total {total:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
