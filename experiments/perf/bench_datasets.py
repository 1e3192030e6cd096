"""Dataset-building throughput: recordings per second with 1 and 2 local workers and via Dask.

    python experiments/perf/bench_datasets.py [--units 8,64] [--reference DIR] [--out docs/dynamics/datasets_perf.txt]

Builds the same spec (set A, 6 DOF, 2 scenarios x 4 depths, 2400 rpm, 2 revolutions at 50 kHz, 50
points per mesh, 10 slices, 2 noise draws) three times into fresh temporary folders and checks that
the three give identical bytes.  Worker start-up (process spawn, imports, numba's cached kernels
loading) is included: it is what a user waits for.  "1 process" runs the threaded kernel over all
cores; worker processes and Dask workers run the serial kernel, one core each.

``--units N1,N2``: the build is timed at both sizes, and the marginal throughput (N2 − N1 units' records
over the time they add) is printed too: it is the building rate once each worker has started (process
spawn, imports — scikit-learn through gearbench.signals —, numba's initialisation: a few seconds per
worker, the same for every version), i.e. what a large dataset is built at.

``--reference DIR``: a source tree of the recorded commit (``git archive <commit> | tar -x -C DIR``);
the same builds are then timed for it too, in subprocesses with its own PYTHONPATH, alternating with
ours (best of ``--rounds``), and the throughput ratios printed.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time

from _common import emit, run_json, trees

PATHS = (("1 process, numba threads", {"workers": 1}), ("2 worker processes", {"workers": 2}),
         ("Dask LocalCluster (2 workers)", None))


def spec_of(units: int):
    from gearbench import datasets as D

    return D.DatasetSpec(name="perf", preset="A", scenarios=["uniform", "depth_and_length"],
                         depths_mm=[0.0, 0.4, 0.8, 1.2], speeds_rpm=[2400.0], loads_nm=[60.0], snr_db=[20.0],
                         draws=2, units=units, revolutions=2, fs=50000.0, points_per_mesh=50, n_slices=10)


def measure(sizes: list[int]) -> dict:
    """Build the spec at each size with each path in this tree: {size: {label: seconds}}."""
    from gearbench import datasets as D

    D.build(spec_of(3), tempfile.mkdtemp(), workers=1, progress=False)  # JIT warm-up, fills numba's cache
    out, identical, n_records = {}, True, {}
    for units in sizes:
        spec = spec_of(units)
        n_records[units] = spec.n_records
        hashes, out[units] = {}, {}
        for label, kw in PATHS:
            root = tempfile.mkdtemp()
            t0 = time.perf_counter()
            if kw is None:
                from distributed import Client, LocalCluster

                with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cl, Client(cl) as c:
                    t0 = time.perf_counter()
                    folder = D.build(spec, root, client=c, progress=False)
            else:
                folder = D.build(spec, root, progress=False, **kw)
            out[units][label] = time.perf_counter() - t0
            hashes[label] = D.Dataset.open(folder).manifest["signals_sha256"]
        identical &= len(set(hashes.values())) == 1
    return {"seconds": out, "n_records": n_records, "identical": identical}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--units", default="8,64", help="simulated gearboxes (one shard each): one size or two, N1,N2")
    ap.add_argument("--reference", default=None, metavar="DIR",
                    help="source tree of the recorded commit to compare with in the same run")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (the best of each is kept)")
    ap.add_argument("--out", default=None, help="also write the printed results to this file")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)   # one tree, in a subprocess
    args = ap.parse_args(argv)
    sizes = [int(x) for x in args.units.split(",")]
    if args.json:
        print(json.dumps(measure(sizes)))
        return 0
    tree = trees(args.reference)
    best: dict = {}
    for _ in range(args.rounds):
        for name, path in tree.items():
            got = run_json(__file__, path, "--units", args.units)
            if name not in best:
                best[name] = got
                continue
            best[name]["identical"] &= got["identical"]
            for size, per in got["seconds"].items():
                for k, v in per.items():
                    best[name]["seconds"][size][k] = min(best[name]["seconds"][size][k], v)
    lines = ["set A, 6 DOF, 2 scenarios x 4 depths, 2400 rpm, 2 revolutions at 50 kHz, 2 noise draws, one shard per "
             f"unit; best of {args.rounds} alternating rounds", ""]
    head = f"{'':32s}{'units':>6s}{'ours':>24s}" + (f"{'reference':>24s}{'ratio':>8s}" if "reference" in best else "")
    lines.append(head)
    worst = {}
    for label, _ in PATHS:
        for size in sizes:
            key = str(size)
            n = best["ours"]["n_records"][key]
            t = best["ours"]["seconds"][key][label]
            row = f"{label:32s}{size:6d}{f'{n / t:7.1f} rec/s ({t:6.2f} s)':>24s}"
            if "reference" in best:
                tr = best["reference"]["seconds"][key][label]
                row += f"{f'{n / tr:7.1f} rec/s ({tr:6.2f} s)':>24s}{tr / t:7.2f}x"
            lines.append(row)
        if len(sizes) == 2:
            k1, k2 = (str(x) for x in sizes)
            dn = best["ours"]["n_records"][k2] - best["ours"]["n_records"][k1]
            dt = best["ours"]["seconds"][k2][label] - best["ours"]["seconds"][k1][label]
            row = f"{'  marginal (start-up removed)':32s}{'':6s}{f'{dn / dt:7.1f} rec/s':>24s}"
            if "reference" in best:
                dtr = best["reference"]["seconds"][k2][label] - best["reference"]["seconds"][k1][label]
                row += f"{f'{dn / dtr:7.1f} rec/s':>24s}{dtr / dt:7.2f}x"
                worst[label] = dtr / dt
            lines.append(row)
    lines.append("")
    lines.append(f"identical bytes across the three builds: ours {best['ours']['identical']}"
                 + (f", reference {best['reference']['identical']}" if "reference" in best else ""))
    if worst:
        lines.append("marginal throughput ratio ours/reference: " + ", ".join(f"{k} {v:.2f}x" for k, v in worst.items())
                     + " (acceptance >= 2.5x)")
    emit(lines, args.out)
    return 0 if best["ours"]["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
