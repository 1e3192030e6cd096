"""Where gearbench keeps what it makes (the cache folder) and finds what it ships (package data).

* :func:`cache_dir` — the root of everything gearbench computes and keeps between runs when a config or a
  caller names no folder: datasets, feature banks, the results of a built-in config.  It is
  ``$GEARBENCH_CACHE_DIR`` when that is set, else the platform's user cache folder
  (``~/.cache/gearbench`` on Linux, from :mod:`platformdirs`); never the current folder by surprise.
  Layout: ``datasets/`` (one folder per dataset spec hash), ``envs/`` (feature banks of the environments),
  ``results/<name>/`` (a built-in config's results).  A parameter whose default is :data:`DEFAULT_CACHE`
  resolves it with :func:`cache_or` (``cache_or(cache_dir, "envs")``).
* :func:`data_dir` / :func:`shipped` — a folder / a file of the package's own data (``gearbench/data/...``:
  FEM reference tables, the learned maintenance policies, the feature bank of the default environments),
  read through :mod:`importlib.resources`, so it is found the same way from a checkout, an editable
  install or a wheel.
* :func:`builtin_configs` / :func:`resolve_config` — the benchmark configs shipped with the package
  (``gearbench/configs/*.toml``), so ``gearbench run quick`` works from any folder; their relative folders
  resolve against the cache folder (:class:`gearbench.bench.config.BenchmarkConfig`).
"""

from __future__ import annotations

import enum
import os
from importlib import resources
from pathlib import Path

#: environment variable that moves the cache folder
CACHE_ENV = "GEARBENCH_CACHE_DIR"


class _Default(enum.Enum):
    CACHE = "the gearbench cache folder"

    def __repr__(self) -> str:
        return "paths.DEFAULT_CACHE"


#: a parameter default meaning "a subfolder of :func:`cache_dir`" (e.g. ``cache_dir("envs")`` for the feature
#: banks of the environments); an enum member, so it keeps its identity across processes (pickling)
DEFAULT_CACHE = _Default.CACHE


def cache_or(value, *parts: str):
    """``cache_dir(*parts)`` when ``value`` is :data:`DEFAULT_CACHE`, else ``value`` unchanged (None included)."""
    return cache_dir(*parts) if value is DEFAULT_CACHE else value


def cache_dir(*parts: str) -> Path:
    """The cache folder (``$GEARBENCH_CACHE_DIR`` or the user cache folder), joined with ``parts``.

    Raises ValueError when ``$GEARBENCH_CACHE_DIR`` is set but empty or holds a NUL byte.
    """
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        if not env.strip() or "\0" in env:
            raise ValueError(f"{CACHE_ENV} = {env!r} is not a folder name: unset it or name a folder")
        root = Path(env).expanduser()
    else:
        import platformdirs

        root = Path(platformdirs.user_cache_dir("gearbench", appauthor=False))
    return root.joinpath(*parts)


def data_dir(*parts: str) -> Path:
    """The folder ``gearbench/data`` (joined with ``parts``) of the imported package; it may not exist.

    The folder the shipped data are read from and where the scripts that regenerate them write
    (``experiments/fem_reference.py``, ``experiments/ship_feature_bank.py``).
    """
    return Path(str(resources.files("gearbench").joinpath("data", *parts)))


def shipped(*parts: str) -> Path:
    """Path of a file shipped in ``gearbench/data`` (e.g. ``shipped("fem", "set_A.json")``).

    Raises FileNotFoundError naming the file when the package does not ship it.
    """
    path = data_dir(*parts)
    if not path.exists():
        raise FileNotFoundError(f"gearbench ships no data file data/{'/'.join(parts)} (looked in {path}); "
                                "reinstall the package")
    return path


def builtin_configs() -> dict[str, Path]:
    """Name -> path of every benchmark config shipped with the package (``gearbench/configs/*.toml``)."""
    folder = Path(str(resources.files("gearbench").joinpath("configs")))
    return {p.stem: p for p in sorted(folder.glob("*.toml"))} if folder.is_dir() else {}


def resolve_config(name_or_path: str | os.PathLike) -> tuple[Path, bool]:
    """(path, built in?) of a config given as a file path or as the name of a built-in config.

    A path that exists wins over a built-in name.  Raises FileNotFoundError with the built-in names and a
    did-you-mean when neither exists.
    """
    text = os.fspath(name_or_path)
    path = Path(text)
    if path.is_file():
        return path, False
    builtin = builtin_configs()
    if text in builtin:
        return builtin[text], True
    import difflib

    close = difflib.get_close_matches(text, list(builtin), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise FileNotFoundError(f"config {text!r} is neither a file nor a built-in config "
                            f"({', '.join(builtin) or 'none shipped'}){hint}")
