"""Helpers of the benchmark and accuracy scripts: the source trees compared in one run, their JSON
measurements in subprocesses, and the printed (and optionally written) report.

The scripts of this folder import it as ``_common`` (their folder is ``sys.path[0]``); those of
``experiments/`` as ``perf._common``.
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
