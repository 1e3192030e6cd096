"""Field-tier dataset-building throughput against the ideal tier's, in the same run.

    python experiments/perf/bench_field.py [--units 4] [--rounds 2] [--out docs/field/throughput.txt]

Builds two specs that differ only in the tier (set A, 6 DOF, 2 scenarios × 4 depths, 2400 rpm,
60 N m, 2 revolutions kept, 2 noise draws, one shard per unit, 1 local process with numba threads):

* ideal: the pinion displacement at 50 kHz (the datasets benchmark's spec), periodic steady state;
* field: one housing accelerometer and the tachometer at 25.6 kHz (the dynamics at 4 × 25.6 kHz,
  prescribed fluctuating speed, ISO class 7 errors, every revolution integrated), housing transfer
  path and acquisition chain.

Both are built once at 3 units first (numba compilation, caches), then alternately ``--rounds``
times at ``--units`` (best of the rounds kept); throughput = recordings per second.  Acceptance:
field ≥ 50 % of ideal.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from _common import emit


def spec_of(tier: str, units: int):
    from gearbench import datasets as D

    common = {"name": f"perf-{tier}", "preset": "A", "scenarios": ["uniform", "depth_and_length"],
                  "depths_mm": [0.0, 0.4, 0.8, 1.2], "speeds_rpm": [2400.0], "loads_nm": [60.0],
              "snr_db": [20.0], "draws": 2,
                  "units": units, "revolutions": 2, "points_per_mesh": 50, "n_slices": 10}
    if tier == "ideal":
        return D.DatasetSpec(fs=50000.0, **common)
    return D.DatasetSpec(fs=25600.0, tier="field", **common)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--units", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default=None, help="also write the printed results to this file")
    args = ap.parse_args(argv)
    from gearbench import datasets as D

    for tier in ("ideal", "field"):
        D.build(spec_of(tier, 3), tempfile.mkdtemp(), workers=1, progress=False)
    best = {"ideal": float("inf"), "field": float("inf")}
    for _ in range(args.rounds):
        for tier in ("ideal", "field"):
            spec = spec_of(tier, args.units)
            t0 = time.perf_counter()
            D.build(spec, tempfile.mkdtemp(), workers=1, progress=False)
            best[tier] = min(best[tier], time.perf_counter() - t0)
    n = spec_of("ideal", args.units).n_records
    rate = {k: n / v for k, v in best.items()}
    lines = [f"set A, 6 DOF, 2 scenarios x 4 depths, 2400 rpm, 2 revolutions, 2 draws, {args.units} units "
             f"({n} recordings per tier), 1 process; best of {args.rounds} alternating rounds", ""]
    for tier in ("ideal", "field"):
        lines.append(f"{tier:6s} {rate[tier]:8.1f} rec/s ({best[tier]:7.2f} s)")
    lines.append("")
    lines.append(f"field / ideal throughput: {rate['field'] / rate['ideal']:.2f} (acceptance >= 0.50)")
    emit(lines, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
