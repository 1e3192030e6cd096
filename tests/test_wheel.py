"""A wheel built from the source carries the package data: the FEM tables, the shipped models and feature bank and
the built-in configs, byte for byte, and every module (so ``pip install .`` gives a working package).

Builds the wheel with ``pip wheel --no-deps --no-build-isolation`` (the installed setuptools, nothing downloaded)
from a copy of the sources in a temporary folder, so nothing is written into the checkout: about 10 s.
``.ci/install_check`` then installs such a wheel into a fresh virtual environment and runs ``gearbench run quick``.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc", "*.egg-info")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    pytest.importorskip("setuptools", minversion="70.1")  # builds wheels without the `wheel` package
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for name in ("gearbench", "baselines"):
        shutil.copytree(ROOT / name, src / name, ignore=IGNORE)
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                          "-w", str(tmp / "dist"), str(src)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    (whl,) = (tmp / "dist").glob("gearbench-*.whl")
    with zipfile.ZipFile(whl) as z:
        yield z


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def test_the_wheel_carries_every_shipped_file_byte_for_byte(wheel):
    shipped = [p for folder in ("data", "configs") for p in sorted((ROOT / "gearbench" / folder).rglob("*"))
               if p.is_file() and "__pycache__" not in p.parts]
    assert {p.relative_to(ROOT).parts[1] for p in shipped} == {"data", "configs"}
    assert len(shipped) >= 15
    names = set(wheel.namelist())
    missing = [p.relative_to(ROOT).as_posix() for p in shipped if p.relative_to(ROOT).as_posix() not in names]
    assert not missing, f"the wheel lacks package data: {missing}"
    for p in shipped:
        assert _sha(wheel.read(p.relative_to(ROOT).as_posix())) == _sha(p.read_bytes()), p


def test_the_wheel_carries_every_module_and_the_entry_points(wheel):
    names = set(wheel.namelist())
    modules = [p.relative_to(ROOT).as_posix() for pkg in ("gearbench", "baselines") for p in (ROOT / pkg).rglob("*.py")
               if "__pycache__" not in p.parts]
    assert not [m for m in modules if m not in names]
    (eps,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    text = wheel.read(eps).decode()
    assert "gearbench = gearbench.cli:main" in text
    assert "baselines = baselines.registry" in text
    assert not [n for n in names if n.startswith(("tests/", "experiments/", "docs/"))]
