"""What checking a dataset's digests costs, against what using the dataset costs anyway.

    python experiments/perf/bench_verify.py [--config leaderboard] [--dataset main]
        [--out docs/datasets/verify_cost.txt]

Builds the dataset if it is not cached (under the config's ``datasets_root``), then times, best of
``--repeat`` runs each:

* opening with no check at all (parse ``manifest.json`` and ``recordings.parquet``): the floor;
* a full verification (SHA-256 of every file: Zarr chunks, rows tables, shard indexes, tables);
* a verification from the record (``verified.json``: a stat of every file, nothing hashed
  unless its size, mtime, ctime or inode changed) — what ``Dataset.open`` does after the first time;
* reading every signal (``Dataset.signals`` per speed), which decodes each shard and checks it
  against its digest, and the share of that digest in it.

The files sit in the page cache (the dataset was just built or read), so the times are those of
hashing and system calls, not of a cold disk.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time
from pathlib import Path


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> int:
    import pandas as pd

    from gearbench import datasets as D
    from gearbench.bench.config import load_config
    from gearbench.datasets import store

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--config", default="leaderboard", help="benchmark config holding the dataset")
    ap.add_argument("--dataset", default="main", help="name of the dataset in the config")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs of each step (the best is kept)")
    ap.add_argument("--workers", type=int, default=None, help="build workers if the dataset is not cached")
    ap.add_argument("--out", default="docs/datasets/verify_cost.txt", help="where the table is written")
    args = ap.parse_args()

    cfg = load_config(args.config)
    spec = cfg.datasets[args.dataset]
    folder = D.build(spec, cfg.datasets_dir, workers=args.workers)
    ds = D.Dataset.open(folder, full=True)
    report = D.verify(folder, full=True)
    n_files, n_bytes = report.files, report.bytes_total

    def open_unchecked():
        json.loads((folder / "manifest.json").read_bytes())
        pd.read_parquet(io.BytesIO((folder / "recordings.parquet").read_bytes()))

    t_floor = best(open_unchecked, args.repeat)
    t_full = best(lambda: D.verify(folder, full=True), args.repeat)
    D.verify(folder)  # the record now covers every file
    t_record = best(lambda: D.verify(folder), args.repeat)
    fast = D.verify(folder)
    t_open = best(lambda: D.Dataset.open(folder), args.repeat)
    groups = [g["recording"].to_numpy() for _, g in ds.meta.groupby("speed_rpm")]
    t_read = best(lambda: [ds.signals(g) for g in groups], args.repeat)
    arrays = [ds.shard_signals(i) for i in range(report.n_shards)]
    t_digest = best(lambda: [store._sha256(a) for a in arrays], args.repeat)
    raw = sum(a.nbytes for a in arrays)

    lines = [
        f"dataset {spec.name} ({args.config}): {len(ds.meta)} recordings in {report.n_shards} shards, "
        f"{n_files} files, {n_bytes / 1e6:.1f} MB on disk ({raw / 1e6:.1f} MB of float32 signals)",
        f"open with no check (manifest + recordings.parquet)        {t_floor:8.3f} s",
        f"full verification (SHA-256 of every file)                 {t_full:8.3f} s   "
        f"({n_bytes / 1e6 / t_full:.0f} MB/s, {t_full / t_floor:.0f}x the unchecked open)",
        f"verification from the record (stat only, {fast.bytes_hashed} bytes hashed)  {t_record:8.3f} s   "
        f"({t_full / t_record:.1f}x faster than full)",
        f"Dataset.open (record path, then recordings.parquet)       {t_open:8.3f} s",
        f"read every signal (decode + digest of each shard)         {t_read:8.3f} s   "
        f"(full verification = {t_full / t_read:.2f}x one read of the data)",
        f"  of which the decoded-signal digests                     {t_digest:8.3f} s   "
        f"({100 * t_digest / t_read:.0f} % of the read)",
    ]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    out = Path(args.out)
    from gearbench._io import write_text

    write_text(out, text)
    print(f"written: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
