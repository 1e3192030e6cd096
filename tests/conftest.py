"""Fixtures shared by several test modules.

* :func:`read_only_tree`: make a folder tree read-only (modes 0555 / 0444), writable again afterwards;
* :func:`cli_obeying_file_modes`: run ``gearbench`` command lines in a child process that obeys file
  modes even as root (the capabilities that override them are dropped), so a read-only folder is one.
"""

from __future__ import annotations

import ctypes
import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _obey_file_modes():
    """preexec_fn: as root, drop CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH and CAP_FOWNER from the bounding
    set, so the executed process is refused writes to read-only folders like any user."""
    if os.geteuid() == 0:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
        for cap in (1, 2, 3):
            prctl(24, cap, 0, 0, 0)  # PR_CAPBSET_DROP


_CLI = textwrap.dedent("""
    import contextlib, io, json, sys
    from gearbench.cli import main
    out = []
    for argv in json.loads(sys.argv[1]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = main(argv)
        out.append([rc, err.getvalue().strip().splitlines()])
    print(json.dumps(out))
    """)


@pytest.fixture(scope="session")
def cli_obeying_file_modes():
    """``run(*argvs, cwd=None)``: the ``gearbench`` command lines run in one such process; [(rc, stderr lines)]."""
    if not hasattr(os, "geteuid"):
        pytest.skip("POSIX file modes")

    def run(*argvs, cwd=None):
        r = subprocess.run([sys.executable, "-c", _CLI, json.dumps(argvs)], env=ENV, capture_output=True, text=True,
                           preexec_fn=_obey_file_modes, timeout=300, cwd=cwd)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout.strip().splitlines()[-1])

    return run


@pytest.fixture
def read_only_tree(tmp_path):
    """``freeze(path)``: folders of the tree 0555, files 0444; everything under tmp_path writable again after."""
    def freeze(path: Path) -> None:
        for p in [path, *path.rglob("*")]:
            p.chmod(0o555 if p.is_dir() else 0o444)

    yield freeze
    for p in [tmp_path, *tmp_path.rglob("*")]:
        p.chmod(stat.S_IMODE(p.stat().st_mode) | 0o200)
