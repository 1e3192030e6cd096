"""``gearbench dataset build|verify``, ``gearbench run`` and ``gearbench leaderboard``."""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path

from .. import _settings as T


def _int_in(flag: str, lo: int, hi: int):
    """An argparse ``type``: an integer in [lo, hi], the range of the config key it stands for."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} = {text!r} is not an integer; give one in [{lo}, {hi}]") \
                from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{flag} = {value} is outside the allowed range [{lo}, {hi}]")
        return value
    return parse


def _processes(flag: str):
    from .._validate import MAX_PROCESSES

    return _int_in(flag, 1, MAX_PROCESSES)


def _not_a_spec(path: Path, exc: ValueError) -> ValueError:
    """A clearer error when SPEC is a TOML file of another kind (a benchmark config)."""
    import tomllib

    try:
        data = tomllib.loads(path.read_text())
    except (OSError, ValueError):
        return exc
    if isinstance(data, dict) and "benchmark" in data:
        names = sorted(data.get("datasets") or {})
        return ValueError(f"{path} is a benchmark config, not a dataset spec: run it with `gearbench run {path}` "
                          f"(which builds its datasets {names}), or give a dataset spec TOML")
    return exc


def _dataset_errors(func):
    """Decorator: operating-system errors of a dataset command become one line naming the path.

    Operating-system errors of a dataset command (read-only folder, full disk, a file where a folder
    must be) become one line naming the path, exit status 2.
    """

    @functools.wraps(func)
    def wrapper(args):
        try:
            return func(args)
        except OSError as exc:
            print(f"gearbench dataset {args.dataset_command}: error: {exc}", file=sys.stderr)
            return 2

    return wrapper


def _root(args) -> Path:
    """The ``--root`` folder of a dataset command; by default ``<cache folder>/datasets``."""
    from .. import paths

    return Path(args.root) if args.root is not None else paths.cache_dir("datasets")


def _dataset_target(args):
    """(spec, dataset folder) of the SPEC_OR_FOLDER argument.

    A spec TOML file (the folder is named by its hash under --root) or a dataset folder (its stored
    spec; its parent is the root).
    """
    from ..datasets import load_spec, spec_of_folder

    p = Path(args.spec)
    if p.is_dir():
        spec = spec_of_folder(p)
        return spec, p.parent / spec.folder_name
    try:
        spec = load_spec(p)
    except ValueError as exc:
        raise _not_a_spec(p, exc) from None
    return spec, _root(args) / spec.folder_name


@_dataset_errors
def _cmd_dataset_build(args) -> int:
    from ..datasets import Dataset, build

    spec, folder = _dataset_target(args)
    t0 = time.perf_counter()
    max_bytes = None if args.max_gb is None else args.max_gb * 1e9
    folder = build(spec, folder.parent, workers=args.workers, scheduler=args.scheduler, max_bytes=max_bytes)
    ds = Dataset.open(folder)
    m = ds.manifest
    print(f"dataset {spec.name}: {m['n_records']} recordings in {folder} "
          f"({time.perf_counter() - t0:.1f} s); verified, signals sha256 {m['signals_sha256'][:16]}")
    return 0


@_dataset_errors
def _cmd_dataset_verify(args) -> int:
    from ..datasets import require_dataset_folder, verify

    p = Path(args.spec)
    if p.is_dir():
        folder = require_dataset_folder(p)  # damage, even of its spec, is reported by verify below
    else:
        from ..datasets import load_spec

        folder = _root(args) / load_spec(p).folder_name
        if not folder.is_dir():
            raise ValueError(f"no dataset at {folder}: build it with: gearbench dataset build {args.spec}"
                             + (f" --root {args.root}" if args.root is not None else ""))
    report = verify(folder, full=not args.fast)
    if report.ok:
        print(f"dataset {report.spec.name} at {folder}: ok ({report.n_shards} shards, {report.files} files, "
              f"{report.bytes_hashed / 1e6:.1f} of {report.bytes_total / 1e6:.1f} MB hashed in "
              f"{report.seconds:.2f} s)")
        return 0
    print(f"dataset {folder} is damaged ({len(report.problems)} problems, shards {report.bad_shards or 'none'}):")
    for problem in report.problems:
        print(f"  {problem}")
    print(f"repair: {report.repair}")
    return 1


def _cmd_run(args) -> int:
    from . import results_folder
    from .config import load_config
    from .leaderboard import analyse, missing_comparison_packages, render, to_text
    from .runner import ModelError, load_results, run

    cfg = load_config(args.config, allow_import=args.allow_import)
    with results_folder.lock(cfg.results_dir, cfg.benchmark.name, "benchmark.results"):
        results_folder.claim(cfg.results_dir, results_folder.OUTPUTS, "benchmark.results")  # before work
        return _run_and_render(args, cfg, analyse, missing_comparison_packages, render, to_text, ModelError,
                               load_results, run)


def _run_and_render(args, cfg, analyse, missing_comparison_packages, render, to_text, ModelError, load_results,
                    run) -> int:
    missing = missing_comparison_packages()
    if missing:  # said before the long work, not after
        print(f"gearbench run: note: {' and '.join(missing)} not installed; the leaderboard will leave out the "
              "rank comparison and aggregate scores (pip install 'gearbench[bench]')", file=sys.stderr)
    t0 = time.perf_counter()
    try:
        run(cfg, scheduler=args.scheduler, workers=args.workers, jobs=args.jobs)
    except ModelError as exc:
        if getattr(args, "verbose", False) or getattr(args, "traceback", False):
            raise
        print(f"gearbench run: error: {exc}", file=sys.stderr)
        return 1
    records, manifest = load_results(cfg.results_dir)
    t1 = time.perf_counter()
    board = analyse(records, n_boot=cfg.benchmark.n_boot, notes=manifest["notes"])
    print(to_text(board, manifest.get("datasets")))
    paths = render(board, cfg.results_dir, title=f"gearbench leaderboard: {cfg.benchmark.name}",
                   datasets=manifest.get("datasets"))
    tm = manifest["timings"]
    print(f"leaderboard: {paths['md']}, {paths['html']}, {paths['png']}")
    print(f"time: build (datasets and features) {tm['build_s']:.0f} s (CPU {tm['build_cpu_s']:.0f} s), run (fit and "
          f"score) {tm['run_s']:.0f} s (CPU {tm['run_cpu_s']:.0f} s; {manifest['computed']} records computed, "
          f"{manifest['reused']} reused), leaderboard {time.perf_counter() - t1:.0f} s, "
          f"total {time.perf_counter() - t0:.0f} s")
    return 0


def _cmd_leaderboard(args) -> int:
    from . import results_folder
    from .config import check_folder
    from .leaderboard import analyse, render
    from .runner import load_results

    if args.results is None:  # the results of `gearbench run quick`
        from .config import load_config

        args.results = str(load_config("quick").results_dir)
    records, manifest = load_results(check_folder("results", args.results))
    if not records:
        raise ValueError(f"results = {args.results!r}: the run manifest names no result records")
    out = args.results if args.out is None else \
        results_folder.take_folder(check_folder("--out", args.out) if not Path(args.out).is_absolute()
                                   else args.out, "--out")
    results_folder.claim(out, [n for n in results_folder.OUTPUTS if n != "manifest.json"],
                         "results" if args.out is None else "--out")
    board = analyse(records, n_boot=manifest.get("n_boot", T.default("n_boot")) if args.n_boot is None else args.n_boot,
                    notes=manifest["notes"])
    paths = render(board, out, title=f"gearbench leaderboard: {manifest.get('benchmark')}",
                   datasets=manifest.get("datasets"))
    print(Path(paths["md"]).read_text())
    print(f"written: {', '.join(paths.values())}")
    return 0


def register(sub) -> None:
    """Add the ``dataset`` (build, verify), ``run`` and ``leaderboard`` commands to the subparsers ``sub``."""
    d = sub.add_parser("dataset", help="build, repair or verify a declared dataset")
    dsub = d.add_subparsers(dest="dataset_command", metavar="ACTION")
    fmt = argparse.ArgumentDefaultsHelpFormatter
    b = dsub.add_parser("build", formatter_class=fmt,
                        help="simulate and store a dataset spec (TOML); resume an unfinished build, "
                             "repair a damaged one")
    b.add_argument("spec", metavar="SPEC_OR_FOLDER",
                   help="dataset spec TOML file, or a dataset folder (its stored spec; its parent is the root)")
    b.add_argument("--root", default=None,
                   help="folder holding the datasets (for a spec file; None: <cache folder>/datasets)")
    b.add_argument("--workers", type=_processes("--workers"), default=None,
                   help="local worker processes (None: this process, the kernel threaded over all cores)")
    b.add_argument("--scheduler", default=None, help="address of a Dask distributed scheduler")
    b.add_argument("--max-gb", type=float, default=None,
                   help="refuse a dataset estimated above this size (GB); None: $GEARBENCH_DATASET_MAX_GB, "
                        "else a quarter of the free disk or of the memory, the smaller")
    b.set_defaults(func=_cmd_dataset_build)
    v = dsub.add_parser("verify", formatter_class=fmt,
                        help="check every file of a dataset against its SHA-256; exit 1 naming each bad shard")
    v.add_argument("spec", metavar="SPEC_OR_FOLDER", help="dataset spec TOML file, or a dataset folder")
    v.add_argument("--root", default=None,
                   help="folder holding the datasets (for a spec file; None: <cache folder>/datasets)")
    v.add_argument("--fast", action="store_true",
                   help="skip hashing files unchanged (size, mtime, ctime, inode) since they last verified")
    v.set_defaults(func=_cmd_dataset_verify)
    r = sub.add_parser("run", help="run a benchmark config and print the leaderboard", formatter_class=fmt,
                       description="Build the config's datasets, fit and score every model on every task and "
                                   "seed (resuming from stored records), write the run manifest and the "
                                   "leaderboard into the config's results folder.")
    r.add_argument("config", help="benchmark config: a TOML file (its relative folders are relative to the file's "
                                  "folder) or a built-in config's name, quick or leaderboard (results and "
                                  "datasets under the cache folder, $GEARBENCH_CACHE_DIR)")
    r.add_argument("--workers", type=_processes("--workers"), default=None,
                   help="local worker processes building datasets (None: this process, threaded over all cores)")
    r.add_argument("--jobs", type=_processes("--jobs"), default=1,
                   help="processes fitting models in parallel, one thread each (1: in this process)")
    r.add_argument("--scheduler", default=None,
                   help="address of a Dask distributed scheduler: datasets are built and models fitted there, "
                        "one thread per job (leave --jobs at 1)")
    r.add_argument("--allow-import", action="store_true",
                   help="let the config import modules outside gearbench, baselines and installed plug-ins "
                        "(their code runs: only for configs you trust)")
    r.set_defaults(func=_cmd_run)
    lb = sub.add_parser("leaderboard", help="render a run's results to Markdown, HTML and PNG", formatter_class=fmt,
                        description="Render the records named by a results folder's run manifest (records of "
                                    "other configs in the folder are left out, and the output says so).")
    lb.add_argument("results", nargs="?", default=None,
                    help="results folder of a run (None: that of `gearbench run quick`, <cache folder>/results/quick)")
    lb.add_argument("--out", default=None, help="output folder (None: the results folder)")
    lb.add_argument("--n-boot", type=_int_in("--n-boot", *T.bounds("n_boot")), default=None,
                    help="bootstrap resamples, as the config's n_boot (None: the run's n_boot)")
    lb.set_defaults(func=_cmd_leaderboard)
