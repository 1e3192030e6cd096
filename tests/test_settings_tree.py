"""One settings tree: every default and bound of a simulation setting is declared once, in the settings table.

The checker walks every module of the package:

* the settings classes (dataclasses and pydantic models): a field named after a setting of
  :data:`gearbench._settings.TABLE` either comes from the table (marked by ``Setting.dataclass_field`` /
  ``Setting.pydantic_field``, with the row's default and bounds) or declares neither a default (None, "not
  given", is allowed) nor a bound;
* the public function and method signatures: a parameter named after a setting has no default but None;
* the validation calls in the source (``v.integer("points_per_mesh", x, lo=10)``): no literal bound for a
  setting outside the table.

Homonyms (the same word for another quantity) are listed in :data:`HOMONYMS` with the reason; an entry that
no longer matches anything fails too, so the list can only shrink.  The synthetic cases at the end inject a
duplicate of each kind and check the checker catches it.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import gearbench
from gearbench import _settings as T

ROOT = Path(gearbench.__file__).resolve().parent
#: the field names the table declares (a context prefix such as ``dataset.`` stripped)
KEYS = {r.key for r in T.TABLE.values()}
_VALIDATORS = {"real", "integer", "positive", "non_negative"}

#: (module prefix, name) -> why that member, named like a setting, is another quantity.  Module prefixes cover
#: whole subsystems whose word is a homonym.
HOMONYMS: dict[tuple[str, str], str] = {
    ("gearbench.features", "fs"): "the sampling rate of the signal an estimator transforms (a scikit-learn "
                                  "hyper-parameter, which needs a default), not the simulator's output rate",
    ("gearbench.features", "method"): "the algorithm of a spectral estimate (fft, welch), not a stiffness method",
    ("gearbench.signals", "method"): "the interpolation or filter algorithm of a signal operation",
    ("gearbench.signals", "fs"): "the sampling rate of the signal a signal operation processes",
    ("gearbench.bench.metrics", "method"): "the percentile interpolation of a bootstrap interval",
    ("gearbench.bench.refit", "method"): "the percentile interpolation of a bootstrap interval",
    ("gearbench.recordings", "revolutions"): "revolutions per analysis window of a recording",
    ("gearbench.recordings", "fs"): "the sampling rate of a recording read from a file",
    ("gearbench.testing", "rtol"): "the tolerance of the SciPy reference integration of the test oracles",
    ("gearbench.envs.policies", "model"): "whether a policy carries a fitted model (a flag)",
    ("gearbench.reproduce", "fs"): "the sampling rate of the seed papers' figures (reproduce.common.FS), a "
                                   "published constant of the reproduction",
    ("gearbench.reproduce", "snr_db"): "the SNR of the seed papers' figures (reproduce.common.SNR_DB)",
}

#: (module, name) -> why a duplicate is still there: files another change of this round owns.  Same rule as
#: HOMONYMS (an entry that matches nothing fails); empty: every duplicate is gone.
KNOWN_DUPLICATES: dict[tuple[str, str], str] = {}


def _modules():
    for info in pkgutil.walk_packages([str(ROOT)], prefix="gearbench."):
        name = info.name
        if name.rsplit(".", 1)[-1].startswith("_") and name != "gearbench._settings":
            continue   # private modules (kernels, generated code); their public callers are checked
        try:
            yield importlib.import_module(name)
        except ImportError:  # an optional dependency that is not installed: nothing public to check there
            continue


def _bounds_of_pydantic(info) -> dict:
    out = {}
    for m in info.metadata:
        for k in ("ge", "gt", "le", "lt"):
            if getattr(m, k, None) is not None:
                out[k] = getattr(m, k)
    return out


def _row_bounds(row) -> dict:
    out = {}
    if row.kind in ("real", "int"):
        if row.lo is not None:
            out["gt" if row.lo_open else "ge"] = row.lo
        if row.hi is not None:
            out["lt" if row.hi_open else "le"] = row.hi
    return out


def class_declarations(cls, where: str) -> list[tuple[str, str]]:
    """Duplicates among the fields of one dataclass or pydantic model: (field, message); empty when clean."""
    out = []
    if dataclasses.is_dataclass(cls):
        for f in dataclasses.fields(cls):
            if f.name not in KEYS:
                continue
            default = f.default
            mark = f.metadata.get("setting")
            if mark is not None:
                row = T.TABLE.get(mark)
                if row is None or row.key != f.name or default != row.default:
                    out.append((f.name, f"{where}.{f.name}: default {default!r} is not the table row {mark!r}"))
            elif default is not dataclasses.MISSING and default is not None:
                out.append((f.name, f"{where}.{f.name}: default {default!r} declared outside the settings table"))
            elif f.default_factory is not dataclasses.MISSING:
                out.append((f.name, f"{where}.{f.name}: a default factory declared outside the settings table"))
    fields = getattr(cls, "model_fields", None)
    if isinstance(fields, dict) and hasattr(cls, "model_config"):
        from pydantic_core import PydanticUndefined

        for name, info in fields.items():
            if name not in KEYS:
                continue
            extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
            mark = extra.get("setting")
            bounds = _bounds_of_pydantic(info)
            if mark is not None:
                row = T.TABLE.get(mark)
                if row is None or row.key != name or info.default != row.default or bounds != _row_bounds(row):
                    out.append((name, f"{where}.{name}: default {info.default!r} / bounds {bounds} are not those "
                                      f"of the table row {mark!r}"))
            else:
                if info.default is not PydanticUndefined and info.default is not None:
                    out.append((name, f"{where}.{name}: default {info.default!r} declared outside the settings table"))
                if bounds:
                    out.append((name, f"{where}.{name}: bounds {bounds} declared outside the settings table"))
    return out


def signature_declarations(func, where: str) -> list[tuple[str, str]]:
    """Parameters of one public callable named after a setting with a default other than None: (name, message)."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    return [(p.name, f"{where}({p.name}={p.default!r}): default declared outside the settings table")
            for p in sig.parameters.values()
            if p.name in KEYS and p.default is not inspect.Parameter.empty and p.default is not None]


def source_bounds(tree: ast.AST, where: str) -> list[str]:
    """Validation calls ``v.integer("<setting>", x, lo=<literal>)`` and the like (literal bounds in code)."""
    out = []
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr in _VALIDATORS and node.args):
            continue
        first = node.args[0]
        if not (isinstance(first, ast.Constant) and first.value in KEYS):
            continue
        literal = [k.arg for k in node.keywords if k.arg in ("lo", "hi") and _is_number(k.value)]
        if node.func.attr in ("positive", "non_negative") or literal:
            out.append(f"{where}:{node.lineno}: {ast.unparse(node)}: a bound of {first.value!r} declared outside "
                       "the settings table")
    return out


def _is_number(node) -> bool:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        node = node.operand
    return isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool)


def _homonym(module: str, name: str) -> tuple | None:
    for key in (*HOMONYMS, *KNOWN_DUPLICATES):
        if key[1] == name and (module == key[0] or module.startswith(key[0] + ".")):
            return key
    return None


def _member_findings(module) -> list[tuple[str, str, str]]:
    """(module, member name, message) of every duplicate in one module's public API."""
    out = []
    mod = module.__name__
    for attr, obj in vars(module).items():
        if attr.startswith("_") or getattr(obj, "__module__", None) != mod:
            continue
        where = f"{mod}.{attr}"
        if inspect.isfunction(obj):
            out += [(mod, n, m) for n, m in signature_declarations(obj, where)]
        if not inspect.isclass(obj):
            continue
        out += [(mod, n, m) for n, m in class_declarations(obj, where)]
        for mname, meth in vars(obj).items():
            if mname.startswith("_") and mname != "__init__":
                continue
            if mname == "__init__" and dataclasses.is_dataclass(obj) and obj.__dataclass_params__.init:
                continue   # the generated __init__ of a dataclass: its fields were checked above
            fn = meth.__func__ if isinstance(meth, (staticmethod, classmethod)) else meth
            if inspect.isfunction(fn):
                out += [(mod, n, m) for n, m in signature_declarations(fn, f"{where}.{mname}")]
    return out


def _source_findings() -> list[tuple[str, str, str]]:
    out = []
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        mod = ".".join(rel.parts[:-1] if rel.parts[-1] == "__init__" else rel.parts)
        if mod == "gearbench._settings":
            continue
        for msg in source_bounds(ast.parse(path.read_text()), str(path.relative_to(ROOT.parent))):
            name = msg.split(": a bound of ")[1].split("'")[1]
            out.append((mod, name, msg))
    return out


@pytest.fixture(scope="module")
def findings():
    found = []
    for module in _modules():
        found += _member_findings(module)
    found += _source_findings()
    return sorted(set(found))


def test_every_setting_is_declared_once(findings):
    """No default or bound of a table setting outside the table (homonyms aside)."""
    bad = [msg for mod, name, msg in findings if _homonym(mod, name) is None]
    assert not bad, "settings declared outside gearbench/_settings.py:\n  " + "\n  ".join(bad)


def test_homonym_list_only_shrinks(findings):
    """Every entry of HOMONYMS still matches a member (else remove it)."""
    used = {_homonym(mod, name) for mod, name, _ in findings}
    stale = sorted({*HOMONYMS, *KNOWN_DUPLICATES} - used)
    assert not stale, f"HOMONYMS or KNOWN_DUPLICATES entries that match nothing any more (remove them): {stale}"


def test_the_table_validates_in_the_house_style():
    """Each row checks its own values; the error names the setting, the value and the range."""
    for row in T.TABLE.values():
        assert row.check(row.default) == row.default
    with pytest.raises(ValueError, match=r"points_per_mesh = 9 is outside the allowed range \[10, 100000\]"):
        T.check("points_per_mesh", 9)
    with pytest.raises(ValueError, match=r"method = 4 is not one of \[1, 2, 3, 'fem'\]"):
        T.check("method", 4)
    with pytest.raises(ValueError, match="method = True"):
        T.check("method", True)
    with pytest.raises(TypeError, match="gyroscopic must be True or False"):
        T.check("gyroscopic", 1)
    import numpy as np

    assert type(T.check("method", np.int64(2))) is int


def test_the_settings_objects_read_the_table():
    """StiffnessSettings, SimulationSettings, DatasetSpec and MeasurementSettings take the table's values."""
    from gearbench import SimulationSettings
    from gearbench.datasets import DatasetSpec
    from gearbench.envs.measurement import MeasurementSettings, env_simulation
    from gearbench.stiffness import StiffnessSettings

    st = SimulationSettings()
    for name in ("method", "points_per_mesh", "n_slices", "model", "fs", "revolutions"):
        assert getattr(st, name) == T.default(name)
    assert st.stiffness == StiffnessSettings()
    assert SimulationSettings(method=1, n_slices=4).stiffness == StiffnessSettings(method=1, n_slices=4)
    f = DatasetSpec.model_fields
    assert f["points_per_mesh"].default == T.default("points_per_mesh")
    assert f["revolutions"].default == T.default("dataset.revolutions")
    assert f["fs"].default == T.default("dataset.fs")
    with pytest.raises(ValueError, match="points_per_mesh"):
        StiffnessSettings(points_per_mesh=T.row("points_per_mesh").hi + 1)
    m = MeasurementSettings()
    assert m.simulation is env_simulation()
    assert m.snr_db == T.default("snr_db")
    assert MeasurementSettings(fs=40e3).simulation == env_simulation().replace(fs=40e3)
    with pytest.raises(TypeError, match="no field"):
        MeasurementSettings(bogus=1)


# -- the checker can fail: duplicates injected into synthetic classes and functions --------------------------
def test_checker_catches_a_dataclass_default():
    @dataclasses.dataclass(frozen=True)
    class Grid:
        points_per_mesh: int = 100   # a second default
        n_slices: int = T.TABLE["n_slices"].dataclass_field()

    msgs = [m for _, m in class_declarations(Grid, "Grid")]
    assert msgs == ["Grid.points_per_mesh: default 100 declared outside the settings table"]


def test_checker_catches_a_marked_field_with_another_default():
    @dataclasses.dataclass(frozen=True)
    class Grid:
        n_slices: int = dataclasses.field(default=20, metadata={"setting": "n_slices"})

    msgs = [m for _, m in class_declarations(Grid, "Grid")]
    assert msgs == ["Grid.n_slices: default 20 is not the table row 'n_slices'"]


def test_checker_catches_pydantic_bounds_and_defaults():
    from pydantic import BaseModel, ConfigDict, Field

    class Spec(BaseModel):
        model_config = ConfigDict(extra="forbid")
        points_per_mesh: int = Field(25, ge=10, le=1000)           # the old DatasetSpec line
        n_slices: int = T.TABLE["n_slices"].pydantic_field()        # derived: fine
        fs: float = Field(200e3, gt=0, le=5e6, json_schema_extra={"setting": "fs"})   # marked, re-bounded

    msgs = [m for _, m in class_declarations(Spec, "Spec")]
    assert any(m.startswith("Spec.points_per_mesh: default 25") for m in msgs)
    assert any(m.startswith("Spec.points_per_mesh: bounds {'ge': 10, 'le': 1000}") for m in msgs)
    assert any(m.startswith("Spec.fs:") for m in msgs)
    assert not any(m.startswith("Spec.n_slices") for m in msgs)
    with pytest.raises(TypeError, match="come from the settings table"):
        T.TABLE["fs"].pydantic_field(le=5e6)


def test_checker_catches_a_signature_default():
    def mesh(system, crack=None, method="fem", *, points_per_mesh: int = 100, n_slices=None, driver=None):
        return system

    assert [m for _, m in signature_declarations(mesh, "mesh")] == [
        "mesh(method='fem'): default declared outside the settings table",
        "mesh(points_per_mesh=100): default declared outside the settings table"]


def test_checker_catches_a_literal_bound_in_code():
    src = ("def f(points_per_mesh, n_slices, rtol, fs):\n"
           "    v.integer('points_per_mesh', points_per_mesh, lo=10, hi=100000)\n"
           "    v.integer('n_slices', n_slices, lo=T.row('n_slices').lo)\n"
           "    v.positive('rtol', rtol)\n"
           "    v.real('fs', fs, lo=-1.0)\n")
    msgs = source_bounds(ast.parse(src), "synthetic.py")
    assert [m.split(":")[1] for m in msgs] == ["2", "4", "5"]


def test_checker_sees_the_old_tree():
    """The declarations this tree replaced are caught (main before the table: three bounds, three defaults)."""
    @dataclasses.dataclass(frozen=True)
    class OldMeasurement:
        model: str = "6dof"
        fs: float = 50e3
        revolutions: float = 6.0
        points_per_mesh: int = 50
        snr_db: float = 10.0

    assert len(class_declarations(OldMeasurement, "OldMeasurement")) == 5
