"""Helpers of the experiment scripts: the source trees compared in one run, their JSON measurements in
subprocesses, the printed (and optionally written) report, and the run folders of a script reading a
benchmark run.

The scripts of this folder import it as ``_common`` (their folder is ``sys.path[0]``); those of
``experiments/`` as ``perf._common`` (inside ``main`` where a test loads the script from its file).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

#: this checkout (the tree the scripts belong to)
OURS = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def trees(reference: str | None) -> dict[str, str]:
    """``{"ours": this checkout, "reference": reference}`` (the latter only if given); puts ours first on
    ``sys.path``, so that this process imports the checkout's gearbench."""
    sys.path.insert(0, OURS)
    out = {"ours": OURS}
    if reference:
        out["reference"] = os.path.abspath(reference)
    return out


def run_json(script: str, tree: str, *args: str):
    """The JSON of the last stdout line of ``python script --json *args`` run with ``PYTHONPATH=tree``."""
    env = {**os.environ, "PYTHONPATH": tree}
    run = subprocess.run([sys.executable, os.path.abspath(script), "--json", *args], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(run.stdout.strip().splitlines()[-1])


def emit(lines: list[str], out: str | None = None) -> str:
    """Print ``lines`` (one text, newline-terminated) and write it to ``out`` too if given (atomically)."""
    text = "\n".join(lines) + "\n"
    print(text)
    if out:
        from gearbench._io import write_text

        write_text(out, text)
        print(f"wrote {out}")
    return text


def add_run_folders(ap) -> None:
    """Add ``--results`` and ``--datasets-root`` (None: those of the built-in ``leaderboard`` config) to ``ap``."""
    ap.add_argument("--results", default=None, help="results folder of a run (with its manifest; None: that of "
                    "`gearbench run leaderboard`, under the cache folder)")
    ap.add_argument("--datasets-root", default=None, help="where the run's datasets were built (None: as --results)")


def run_folders(args) -> None:
    """Set ``args.results`` / ``args.datasets_root`` left None to the built-in ``leaderboard`` config's folders."""
    from gearbench.bench.config import builtin_folders

    args.results, args.datasets_root = builtin_folders("leaderboard", args.results, args.datasets_root)
