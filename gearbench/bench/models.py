"""Model protocol and registry.

A model is a scikit-learn estimator fitted on the training units of a fold:

* detection: ``fit(X, y)`` with y = 1 for cracked, then ``decision_function(X)`` (preferred) or
  ``predict_proba(X)[:, 1]`` — a score, larger = more likely cracked;
* depth: ``fit(X, y)`` with y = crack depth (mm), then ``predict(X)``.

X is the feature table (pandas DataFrame, one row per recording, columns named as in
:func:`gearbench.bench.featurize.featurize`, including ``op_speed_rpm`` and ``op_load_nm``), or the
synchronous residual matrix (recordings × points per revolution, float32) when the estimator has
``input_kind = "tsa"``.  Optional keywords of ``fit``, passed when its signature names them:
``X_val, y_val`` (the validation units of the fold, same input kind as X: early stopping / model
selection inside the model) and ``X_target`` (the unlabelled test inputs of the task — never labels
or metadata; such a model is *transductive* and its record says so).  Models never see test labels,
and the runner sets every detector's alarm thresholds itself (:mod:`gearbench.bench.runner`).

Where models come from:

* :func:`register` — ``register(name, kinds, factory, *, param_grid=None, calibration="val")``;
  plug-in packages register their models in a module named by an entry point of the group
  ``gearbench.models`` (discovered with :func:`importlib.metadata.entry_points`; importing the module
  registers).  ``baselines/`` is registered exactly this way, as a user's package would be.
* ``family:<value>`` — a model registered with ``argument=`` takes a value after a colon, e.g.
  ``threshold:raw_rms`` (the threshold detector of ``baselines`` on the feature column ``raw_rms``).
* ``import = "package.module:Class"`` in a config — **runs code**: the module is imported.  Only a class
  with a ``fit`` method, or a function marked with :func:`model_factory`, is accepted; the object is
  checked before anything is called.

What a config *file* may import is checked before anything is imported (:func:`check_import_allowed`):
modules of ``gearbench``, ``baselines`` and of the installed ``gearbench.models`` plug-ins (read from
their entry-point metadata, not imported) are allowed; any other module only with ``allow_import``
(``gearbench run --allow-import``).  A module that cannot be found is refused by
:func:`importlib.util.find_spec` on its top-level package, which executes nothing.

Plug-ins are imported lazily: the package's own entry point (``baselines``) when a model name is first
looked up; another plug-in only when a config names a model that is still unknown, those whose
entry-point *name* is the model's name (or family) first.  A plug-in may not register a name that is
already registered from another module (``random`` cannot be replaced silently).  Every registration
records its implementation (:func:`implementation`: module, qualified name, SHA-256 of the module's
source file), which is part of a result record's key.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import itertools
import logging
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "gearbench.models"
#: which healthy recordings calibrate a detector's deployed thresholds (see the runner)
CALIBRATIONS = ("val", "train+val")


@dataclass(frozen=True)
class Registration:
    """A registered model: ``factory(params, seed)`` returns a fresh estimator."""

    name: str
    kinds: tuple
    factory: Callable
    param_grid: dict = field(default_factory=dict)
    calibration: str = "val"
    argument: str | None = None
    origin: str = ""  # the module that called register()


#: a plain name: no path separators, no leading dot, no ".."
PLAIN_NAME = re.compile(r"(?!.*\.\.)[A-Za-z0-9][A-Za-z0-9_.:+=-]*")


def check_plain(field: str, value):
    """Return ``value`` if it is a plain name (letters, digits, ``_ . : + = -``), else raise ``ValueError``."""
    if not isinstance(value, str) or not PLAIN_NAME.fullmatch(value) or len(value) > 120:
        raise ValueError(f"{field} = {value!r} is not a plain name (letters, digits, '_ . : + = -', starting "
                         "with a letter or digit, no '..', at most 120 characters)")
    return value


_REGISTRY: dict[str, Registration] = {}
_LOADED_EPS: set = set()  # (name, value) of the entry points imported so far
#: module prefixes a config file may import without ``allow_import`` (plus the installed plug-ins')
ALLOWED_PREFIXES = ("gearbench", "baselines")


def register(name: str, kinds, factory: Callable, *, param_grid: dict | None = None,
             calibration: str = "val", argument: str | None = None) -> None:
    """Register a model.

    Parameters
    ----------
    name : str
        Registry name (letters, digits, ``_ - .``).
    kinds : iterable of str
        Task kinds served: ``"detect"``, ``"depth"``.
    factory : callable
        ``factory(params, seed)`` → a fresh, unfitted estimator (see :func:`lazy`).
    param_grid : dict, optional
        ``{param: [values, ...]}``: the runner fits every combination on the training units, scores it
        on the validation units by the task's main score and keeps the best (ties: the first in grid
        order, the product of the values in the order given).
    calibration : {"val", "train+val"}
        Healthy recordings whose scores set the deployed thresholds.  ``"val"`` (default): those of the
        validation units, which the model never saw — honest for any model.  ``"train+val"``: also the
        training units' — only for a detector whose score does not adapt to its training recordings
        (a fixed indicator), whose in-sample scores are then no more optimistic than unseen ones.
    argument : str, optional
        Register a family: ``name:<value>`` builds the model with the parameter ``argument = value``
        (a plain name), e.g. ``register("threshold", ..., argument="feature")`` serves ``threshold:raw_rms``.
    """
    if not isinstance(name, str) or not PLAIN_NAME.fullmatch(name):
        raise ValueError(f"name = {name!r} is not a plain model name (letters, digits, '_', '-', '.')")
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in ("detect", "depth")]
    if not kinds or bad:
        raise ValueError(f"kinds = {kinds!r} must be a non-empty subset of ('detect', 'depth')")
    if not callable(factory):
        raise TypeError(f"factory of model {name!r} must be callable, got {type(factory).__name__}")
    if calibration not in CALIBRATIONS:
        raise ValueError(f"calibration = {calibration!r} is not one of {list(CALIBRATIONS)}")
    if argument is not None and not (isinstance(argument, str) and argument.isidentifier()):
        raise ValueError(f"argument = {argument!r} must be a parameter name")
    origin = sys._getframe(1).f_globals.get("__name__", "")
    old = _REGISTRY.get(name)
    if old is not None and old.origin != origin:  # a module re-imported may register its own names again
        raise ValueError(f"model name {name!r} is already registered by {old.origin!r}; {origin!r} cannot "
                         "register it again: give the plug-in's model another name")
    _REGISTRY[name] = Registration(name, kinds, factory, check_grid(name, param_grid or {}), calibration, argument,
                                   origin)


def check_grid(name: str, grid: dict) -> dict:
    """A hyper-parameter grid ``{param: non-empty list of values}`` (copied)."""
    if not isinstance(grid, dict):
        raise TypeError(f"param_grid of model {name!r} must be a dict of lists, got {type(grid).__name__}")
    out = {}
    for k, v in grid.items():
        if not isinstance(v, (list, tuple)) or len(v) == 0:
            raise ValueError(f"param_grid of model {name!r}: {k} = {v!r} must be a non-empty list of values")
        out[str(k)] = list(v)
    return out


def grid_combinations(grid: dict) -> list[dict]:
    """Every combination of a grid, in grid order (``[{}]`` for no grid)."""
    keys = list(grid)
    return [dict(zip(keys, vals, strict=True)) for vals in itertools.product(*(grid[k] for k in keys))]


def param_grid(name: str) -> dict:
    """The declared hyper-parameter grid of a registered model ({} when none)."""
    discover(name)
    reg = _REGISTRY.get(name)
    return {k: list(v) for k, v in reg.param_grid.items()} if reg else {}


def lazy(module: str, cls: str, seed_param: str | None = None, **fixed):
    """A factory that imports ``module`` only when a model is built.

    The factory calls ``cls(**fixed, **params)``, with ``seed_param`` set to the benchmark seed
    unless given.
    """
    def factory(params, seed):
        target = getattr(importlib.import_module(module), cls)
        kw = dict(fixed)
        kw.update(params)
        if seed_param is not None:
            if not _takes(target, seed_param):
                raise TypeError(f"lazy({module!r}, {cls!r}, {seed_param!r}): {cls} takes no argument {seed_param!r}, "
                                "so the benchmark seed cannot be passed to it; leave seed_param out (a model "
                                f"without randomness) or give {cls} that argument")
            kw.setdefault(seed_param, seed)
        return target(**kw)
    factory.__gearbench_target__ = (module, cls)
    return factory


def _takes(target, name: str) -> bool:
    """Whether calling ``target`` accepts the keyword ``name`` (named, or through ``**kwargs``)."""
    try:
        params = inspect.signature(target).parameters
    except (TypeError, ValueError):  # no signature to read: let the call decide
        return True
    return name in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def model_factory(func: Callable) -> Callable:
    """Mark a function as a model factory usable by a config's ``import`` (``func(**params)`` → estimator)."""
    func.__gearbench_model_factory__ = True
    return func


def _entry_points():
    from importlib.metadata import entry_points

    return list(entry_points(group=ENTRY_POINT_GROUP))


def _own(ep) -> bool:
    """Whether an entry point belongs to the gearbench distribution itself (``baselines``)."""
    dist = getattr(ep, "dist", None)
    return dist is not None and (dist.metadata["Name"] or "").lower() == "gearbench"


def _load(eps) -> list[str]:
    loaded = []
    for ep in eps:
        if (ep.name, ep.value) in _LOADED_EPS:
            continue
        _LOADED_EPS.add((ep.name, ep.value))
        try:
            ep.load()
        except Exception as exc:  # a broken plug-in must not break the others
            log.warning("model plug-in %s (%s) failed to import: %s: %s", ep.name, ep.value,
                        type(exc).__name__, exc)
            continue
        loaded.append(ep.name)
    return loaded


def discover(name: str | None = None) -> list[str]:
    """Import the plug-in modules of the entry-point group ``gearbench.models`` that may define ``name``.

    ``name`` None: every plug-in (a full listing).  Otherwise the package's own entry point first; if
    ``name`` (or its family before ``:``) is still unknown, the plug-ins whose entry-point name is it,
    then, as a last resort, the others.  A plug-in not needed is never imported.  A plug-in that fails
    to import is logged and skipped (its models are then unknown, and a config naming one says so).
    Returns the entry-point names imported by this call.
    """
    eps = _entry_points()
    if name is None:
        return _load(eps)
    family = name.partition(":")[0]
    loaded = []
    for stage in ([e for e in eps if _own(e)], [e for e in eps if e.name == family], eps):
        if family in _REGISTRY:
            break
        loaded += _load(stage)
    return loaded


def plugin_modules() -> list[str]:
    """Top-level modules of the installed ``gearbench.models`` plug-ins (from metadata; nothing imported)."""
    return sorted({ep.value.partition(":")[0].split(".")[0] for ep in _entry_points()})


def check_import_allowed(where: str, import_path: str, allow_import: bool = False) -> None:
    """Refuse, before importing anything, a config's ``import`` of a module that is not allowed or not found.

    Allowed without ``allow_import``: modules under :data:`ALLOWED_PREFIXES` and the top-level
    modules of installed plug-ins (:func:`plugin_modules`).  The module's top-level package must be
    found by :func:`importlib.util.find_spec` (which executes nothing).
    """
    mod_name, _, obj_name = str(import_path).partition(":")
    if not mod_name or not obj_name or not obj_name.isidentifier() or \
            not all(p.isidentifier() for p in mod_name.split(".")):
        raise ValueError(f"{where}.import = {import_path!r} must look like 'package.module:Class'")
    top = mod_name.split(".")[0]
    if not allow_import and top not in ALLOWED_PREFIXES and top not in plugin_modules():
        raise ValueError(f"{where}.import = {import_path!r}: module {top!r} is not part of gearbench, baselines "
                         "or an installed gearbench.models plug-in, and importing it runs its code; nothing was "
                         "imported. If you trust it, pass --allow-import (Python: allow_import=True)")
    if top not in sys.modules and importlib.util.find_spec(top) is None:
        raise ValueError(f"{where}.import = {import_path!r} cannot be imported: no module named {top!r} is installed "
                         f"(check the spelling, install the package, or put {top}.py beside the config file)")


def implementation(target) -> dict:
    """What implements a model: ``{"module", "qualname", "source_sha256"}``.

    ``target``: a :class:`Registration`, a class or a function.  The digest is that of the module's
    source file, found with :func:`importlib.util.find_spec` (``None`` for a module without one).
    """
    if isinstance(target, Registration):
        target = target.factory
    mod, qual = getattr(target, "__gearbench_target__", (None, None))
    if mod is None:
        mod, qual = getattr(target, "__module__", None), getattr(target, "__qualname__", type(target).__qualname__)
    return {"module": mod, "qualname": qual, "source_sha256": _source_digest(mod)}


def _source_digest(module: str | None) -> str | None:
    if not module:
        return None
    m = sys.modules.get(module)
    origin = getattr(m, "__file__", None) if m is not None else None
    if origin is None:
        try:
            spec = importlib.util.find_spec(module)
        except (ImportError, ValueError):
            spec = None
        origin = None if spec is None else spec.origin
    if not origin or not origin.endswith(".py"):
        return None
    try:
        with open(origin, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return None


def builtin_names() -> list[str]:
    """Names of every registered model (built in and from plug-ins)."""
    discover()
    return sorted(_REGISTRY)


@dataclass(frozen=True)
class Resolved:
    """A model of a config, ready to build: ``build(extra_params, seed)`` → estimator."""

    name: str
    kinds: tuple
    build: Callable
    param_grid: dict
    calibration: str
    source: str  # "registry", "threshold" or "import"
    implementation: dict = field(default_factory=dict)  # see implementation()


def _checked_import(name: str, import_path: str):
    """The class (or marked factory) named by ``package.module:Object``, checked before it is called."""
    check_import_allowed(f"models.{name}", import_path, allow_import=True)
    mod_name, _, obj_name = import_path.partition(":")
    try:
        obj = getattr(importlib.import_module(mod_name), obj_name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"models.{name}.import = {import_path!r} cannot be imported: {exc}") from exc
    if inspect.isclass(obj):
        if not callable(getattr(obj, "fit", None)):
            raise ValueError(f"models.{name}.import = {import_path!r} is a class without a fit method: "
                             "not an estimator")
        return obj
    if inspect.isfunction(obj) and getattr(obj, "__gearbench_model_factory__", False) is True:
        return obj
    raise ValueError(f"models.{name}.import = {import_path!r} is a {type(obj).__name__}, not an estimator "
                     "class (with a fit method) nor a function marked with "
                     "gearbench.bench.models.model_factory; refused without calling it")


def check_estimator_like(est, name: str, kind: str):
    """Refuse an object that cannot serve ``kind`` (checked right after it is built)."""
    if not callable(getattr(est, "fit", None)):
        raise TypeError(f"model {name!r} built a {type(est).__name__} without a fit method")
    needs = ("predict",) if kind == "depth" else ("decision_function", "predict_proba")
    if not any(callable(getattr(est, m, None)) for m in needs):
        raise TypeError(f"model {name!r} built a {type(est).__name__} without {' or '.join(needs)}: "
                        f"it cannot serve a {kind} task (a class serving only some kinds says so with "
                        "task_kinds = ('detect',) or ('depth',); a config entry can list its tasks = [...])")
    return est


def resolve(name: str, params: dict | None = None, import_path: str | None = None) -> Resolved:
    """Check that a model exists; raises ValueError naming the model."""
    params = dict(params or {})
    if import_path is not None:
        obj = _checked_import(name, import_path)
        kinds = tuple(getattr(obj, "task_kinds", ("detect", "depth")))
        try:
            seeded = "random_state" in inspect.signature(obj).parameters
        except (TypeError, ValueError):
            seeded = False

        def build(p, seed):
            kw = {**params, **p}
            if seeded:
                kw.setdefault("random_state", seed)
            return obj(**kw)
        return Resolved(name, kinds, build, {}, "val", "import", implementation(obj))  # grid: from the config
    discover(name)
    family, sep, value = name.partition(":")
    reg = _REGISTRY.get(family)
    if reg is None or bool(sep) != (reg.argument is not None):
        known = ", ".join(f"{n}:<{r.argument}>" if r.argument else n for n, r in sorted(_REGISTRY.items()))
        from .._validate import did_you_mean

        raise ValueError(f"model = {name!r} is not a registered model nor given with an 'import' path"
                         f"{did_you_mean(name, _REGISTRY)} (known: {known})")
    if sep:
        if not PLAIN_NAME.fullmatch(value):
            raise ValueError(f"model = {name!r}: {reg.argument} = {value!r} must be a plain name")
        params = {reg.argument: value, **params}
    return Resolved(name, reg.kinds, lambda p, seed: reg.factory({**params, **p}, seed), dict(reg.param_grid),
                    reg.calibration, "registry", implementation(reg))
