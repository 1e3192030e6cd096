"""Benchmark configuration (TOML, validated with pydantic; unknown keys are errors).

```toml
[benchmark]
name = "quick"
seeds = [0, 1, 2]
results = "results/quick"          # one JSON record per (model, task, seed)
datasets_root = "datasets"          # optional; default: <cache folder>/datasets, shared by every config

[datasets.small]                    # a DatasetSpec (gearbench.datasets), inline
preset = "A"
...

[[tasks]]
name = "detect"                     # a built-in task (gearbench.bench.tasks.TASKS)
dataset = "small"

[[models]]
name = "logreg"                     # a registered model, a family like threshold:<feature>,
params = {}                         #   or any plain name with import = "pkg.mod:Class" (runs code!)
label = "logreg"                    # optional display name (a plain name: it names a results folder)
param_grid = { C = [0.1, 1.0] }     # optional: replaces the registered grid ({} = no tuning)
tasks = ["detect", "shift_speed"]   # optional: only these of the config's tasks (default: all of its kinds)
```

``results`` and ``datasets_root`` are folders: non-empty, no NUL, not ``.``; a relative path may not
leave the folder it is relative to (no ``..``): a path elsewhere must be given absolute, on purpose.
A relative path is relative to (:attr:`BenchmarkConfig.base`):

* the config file's folder, for a config read from a file (``gearbench run my/run.toml`` with
  ``results = "results/run"`` writes ``my/results/run``, wherever the command runs);
* the cache folder (:func:`gearbench.paths.cache_dir`: ``$GEARBENCH_CACHE_DIR``, else the user cache
  folder) for a built-in config named by its name (``gearbench run quick``: ``<cache>/results/quick``,
  datasets in ``<cache>/datasets``), so it runs from any folder and never writes into it;
* the current folder for a config built in Python (:class:`BenchmarkConfig` without a file).

Without ``datasets_root`` the datasets go to ``<cache folder>/datasets``, shared by every config (a dataset
folder is named by the hash of its spec, so configs declaring the same dataset share it).
A config read from a file may ``import`` only modules of gearbench, baselines and installed plug-ins
unless the caller allows it (``load_config(path, allow_import=True)``, ``gearbench run --allow-import``);
a module beside the config file (``mymodels.py`` next to it) is then found without a PYTHONPATH.
An imported class serves detection and depth tasks unless it declares ``task_kinds = ("detect",)`` (or
``("depth",)``); :func:`gearbench.bench.runner.preflight` checks every model on its tasks before a run.

Names and labels are *plain names* (letters, digits and ``_ . : + = -``, starting with a letter or
digit, no ``..``): a label names a folder under ``results``, so nothing may point outside it.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path, PurePath

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictInt,
    ValidationInfo,
    field_validator,
    model_validator,
)

from .. import _settings as T
from .. import paths
from .._io import validated_toml
from ..datasets import DatasetSpec
from . import models as model_registry
from . import tasks as task_registry
from .models import check_import_allowed, check_plain


class BenchmarkSection(BaseModel):
    """The ``[benchmark]`` table: run name, seeds, results folder, datasets root, bootstrap resamples."""

    model_config = ConfigDict(extra="forbid")
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    seeds: list[StrictInt] = Field(default=[0], min_length=1)
    results: str = "results"
    datasets_root: str | None = None  # None: <cache folder>/datasets
    n_boot: StrictInt = T.TABLE["n_boot"].pydantic_field()

    @field_validator("results", "datasets_root")
    @classmethod
    def _folder(cls, value, info):
        if value is None and info.field_name == "datasets_root":
            return None
        base = "the config file's folder" if (info.context or {}).get("from_file") else "the current folder"
        return check_folder(f"benchmark.{info.field_name}", value, base)


def check_folder(where: str, value, base: str = "the current folder") -> str:
    """An output folder: non-empty, no NUL, not ``.``, and a relative one without ``..`` (else ``ValueError``).

    ``base``: what a relative path is relative to, as the error messages say it.
    """
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{where} = {value!r} is empty: name a folder for the output, e.g. 'results/run1' "
                         "(an empty path would write into the current folder)")
    if "\x00" in value:
        raise ValueError(f"{where} = {value!r} holds a NUL character: give a real folder name")
    p = PurePath(value)
    if not p.is_absolute():
        if ".." in p.parts:
            raise ValueError(f"{where} = {value!r} leaves {base} ('..'); give an absolute path if "
                             "the output is meant to go there")
        if p.parts == () or str(p) == ".":
            raise ValueError(f"{where} = {value!r} is {base} itself: name a folder inside it")
    return value


class TaskEntry(BaseModel):
    """One ``[[tasks]]`` entry: a registered task on a dataset of the config."""

    model_config = ConfigDict(extra="forbid")
    name: str
    dataset: str


class ModelEntry(BaseModel):
    """One ``[[models]]`` entry: a registered or imported model with its parameters and grid."""

    model_config = ConfigDict(extra="forbid")
    name: str
    params: dict = {}
    label: str | None = None
    import_: str | None = Field(None, alias="import")
    param_grid: dict[str, list] | None = None
    tasks: list[str] | None = None  # run only on these tasks of the config (default: every task of its kinds)

    @field_validator("name")
    @classmethod
    def _plain_name(cls, v):
        return check_plain("name", v)

    @field_validator("label")
    @classmethod
    def _plain_label(cls, v):
        return v if v is None else check_plain("label", v)

    @property
    def display(self) -> str:
        """Name shown in records and tables: ``label``, else ``name``."""
        return self.label or self.name


class BenchmarkConfig(BaseModel):
    """A validated benchmark config: benchmark section, datasets, tasks and models."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    benchmark: BenchmarkSection
    datasets: dict[str, DatasetSpec]
    tasks: list[TaskEntry] = Field(min_length=1)
    models: list[ModelEntry] = Field(min_length=1)
    _base: Path | None = PrivateAttr(None)

    @property
    def base(self) -> Path:
        """The folder relative ``results`` and ``datasets_root`` are relative to (module doc).

        The config file's folder, the cache folder for a built-in config, ``Path(".")`` (the current
        folder) for a config built in Python.
        """
        return Path(".") if self._base is None else self._base

    @property
    def results_dir(self) -> Path:
        """The results folder, ``benchmark.results`` resolved against :attr:`base`."""
        return self.base / self.benchmark.results

    @property
    def datasets_dir(self) -> Path:
        """The datasets root: ``benchmark.datasets_root`` resolved against :attr:`base`, else ``<cache>/datasets``."""
        root = self.benchmark.datasets_root
        return paths.cache_dir("datasets") if root is None else self.base / root

    @model_validator(mode="before")
    @classmethod
    def _dataset_names(cls, data):
        if isinstance(data, dict) and isinstance(data.get("datasets"), dict):
            for key, spec in data["datasets"].items():
                if isinstance(spec, dict):
                    spec.setdefault("name", key)
        return data

    @model_validator(mode="after")
    def _references(self, info: ValidationInfo):
        context = info.context or {}
        for i, t in enumerate(self.tasks):
            try:
                task_registry.get(t.name)
            except ValueError as exc:
                raise ValueError(f"tasks[{i}].name: {exc}") from None
            if t.dataset not in self.datasets:
                raise ValueError(f"tasks[{i}].dataset = {t.dataset!r} is not one of the declared datasets "
                                 f"{sorted(self.datasets)}")
        for seed in self.benchmark.seeds:
            for t in self.tasks:
                try:
                    task_registry.get(t.name).check_seed(seed)
                except ValueError as exc:
                    raise ValueError(f"benchmark.seeds: {exc}") from None
        if len(set(self.benchmark.seeds)) != len(self.benchmark.seeds):
            raise ValueError(f"benchmark.seeds = {self.benchmark.seeds} has repeated seeds")
        seen = set()
        for i, m in enumerate(self.models):
            if m.import_ is not None and context.get("from_file"):  # checked before anything is imported
                if context.get("allow_import"):
                    _beside_config(m.import_, context.get("folder"))
                check_import_allowed(f"models[{i}]", m.import_, bool(context.get("allow_import")))
            try:
                model_registry.resolve(m.name, m.params, m.import_)
                if m.param_grid is not None:
                    model_registry.check_grid(m.display, m.param_grid)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"models[{i}]: {exc}") from None
            if m.tasks is not None:
                unknown = sorted(set(m.tasks) - {t.name for t in self.tasks})
                if unknown or not m.tasks:
                    raise ValueError(f"models[{i}].tasks = {m.tasks!r}: {unknown or 'empty'} not among the config's "
                                     f"tasks {sorted({t.name for t in self.tasks})}")
            folder = _folder_name(m.display)
            if folder in seen:
                raise ValueError(f"models[{i}]: the model {m.display!r} is listed twice (give a 'label')")
            seen.add(folder)
        return self


def _beside_config(import_path: str, folder: str | None) -> None:
    """Make a module that sits beside the config file importable (its folder appended to ``sys.path``).

    ``import = "mymodels:MyDetector"`` then finds ``mymodels.py`` (or a package ``mymodels/``) in the
    config's folder without a PYTHONPATH; an installed module of the same name still comes first.
    """
    top = str(import_path).partition(":")[0].split(".")[0]
    if not folder or not top.isidentifier() or top in sys.modules:
        return
    here = Path(folder)
    beside = (here / f"{top}.py").is_file() or (here / top / "__init__.py").is_file()
    if beside and str(here) not in sys.path and importlib.util.find_spec(top) is None:
        sys.path.append(str(here))
        importlib.invalidate_caches()


def _folder_name(display: str) -> str:
    """The results folder of a model (its display name with ':' replaced)."""
    return display.replace(":", "_")


def builtin_folders(name: str, results=None, datasets=None) -> tuple:
    """(results folder, datasets folder): each as given, else that of the built-in config ``name``.

    The built-in config's folders lie under the cache folder; it is read only when one is missing (None).
    """
    if results is None or datasets is None:
        cfg = load_config(name)
        results = cfg.results_dir if results is None else results
        datasets = cfg.datasets_dir if datasets is None else datasets
    return results, datasets


def load_config(path, *, allow_import: bool = False) -> BenchmarkConfig:
    """Read and validate a benchmark config (a TOML file, or the name of a built-in config); errors name the key.

    ``path``: a file, or a bare name (no folder, no suffix) of a config shipped with the package
    (:func:`gearbench.paths.builtin_configs`: ``quick``, ``leaderboard``); an existing file wins over a
    built-in name.  Relative folders of the config resolve against :attr:`BenchmarkConfig.base` (module doc).
    ``allow_import``: let the config import modules outside gearbench, baselines and the installed
    plug-ins (their code runs).  Without it such an ``import`` is refused before anything is imported.
    """
    text = os.fspath(path)
    builtin = False
    if "\x00" not in text and not os.path.lexists(text) and PurePath(text).name == text and "." not in text:
        try:
            path, builtin = paths.resolve_config(text)
        except FileNotFoundError as exc:
            raise ValueError(str(exc)) from None
    folder = os.path.dirname(os.path.abspath(path))  # no file-system call: a bad path is refused below
    cfg = validated_toml(path, BenchmarkConfig, "benchmark config",
                         context={"from_file": True, "allow_import": bool(allow_import), "folder": folder})
    cfg._base = paths.cache_dir() if builtin else Path(path).parent
    return cfg
