"""The package's layers import only downward; nothing in gearbench imports ``baselines``; ``baselines``
uses gearbench's public API only (design notes, convention 15).

Every import of every module is read from its syntax tree (module level, inside functions, under
``if TYPE_CHECKING``), and so is every string that names a module (``importlib.import_module("...")``,
lazy registries, entry-point strings ``"pkg.mod:attr"``), so an edge cannot hide behind a lazy import.

Known upward edges still to be removed are listed in :data:`KNOWN_UPWARD` with the reason; an entry
that no longer matches an edge fails the test too, so the list can only shrink.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: unit (first component below gearbench; "" = the package's __init__) -> layer, lowest first
LAYERS = {
    "_validate": 0, "_settings": 0, "_io": 0, "_jit": 0, "plotting": 0, "paths": 0, "_untrusted": 0, "_secret": 0,
    "_lazy": 0,
    "geometry": 1, "signals": 1,
    "presets": 2, "crack": 2,
    "stiffness": 3, "fem": 3,
    "dynamics": 4,
    "features": 5, "sensors": 5,
    "datasets": 6,
    "bench": 7, "envs": 7, "recordings": 7,
    "reproduce": 8,
    "cli": 9, "__main__": 9, "testing": 9,
}

#: (importing module, imported module or a prefix of it) -> why it is still there.  Remove an entry when
#: its edge is gone (the test says so).
KNOWN_UPWARD: dict[tuple[str, str], str] = {}

#: (baselines module, private gearbench name) -> why.  Same rules as KNOWN_UPWARD.
KNOWN_PRIVATE: dict[tuple[str, str], str] = {}

#: a string naming a module (or "module:attribute"); a bare package name is too ambiguous to count
MODULE_STRING = re.compile(r"(gearbench|baselines)((\.[A-Za-z_]\w*)+(:[A-Za-z_][\w.]*)?|:[A-Za-z_][\w.]*)")


def _modules(package: str) -> dict[str, Path]:
    out = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


GEARBENCH = _modules("gearbench")
BASELINES = _modules("baselines")


def _root_attributes() -> dict[str, str]:
    """Names the package root re-exports lazily -> the module that defines them."""
    import gearbench
    out = dict(gearbench._ATTRIBUTES)
    out.update({name: f"gearbench.{name}" for name in gearbench._SUBMODULES})
    return out


ROOT_ATTRIBUTES = _root_attributes()


def _resolve(module: str, name: str | None) -> str | None:
    """The module that ``from module import name`` (or ``import module``) depends on."""
    if module == "gearbench" and name is not None:
        return ROOT_ATTRIBUTES.get(name)            # __version__ and the like: the root itself, no edge
    if name is not None and f"{module}.{name}" in GEARBENCH | BASELINES:
        return f"{module}.{name}"
    return module


def imports(modname: str, path: Path) -> list[tuple[int, str, str | None]]:
    """(line, imported module, imported name or None) for every import and module-naming string."""
    tree = ast.parse(path.read_text(), str(path))
    package = modname if path.name == "__init__.py" else modname.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            out += [(node.lineno, mod, a.name) for a in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and MODULE_STRING.fullmatch(node.value):
            mod = node.value.partition(":")[0]
            if mod.startswith("baselines") or mod in GEARBENCH:
                out.append((node.lineno, mod, None))
    return out


def unit(modname: str) -> str:
    parts = modname.split(".")
    return parts[1] if len(parts) > 1 else ""


def upward_edges() -> list[tuple[str, int, str, str]]:
    """(importer, line, imported, why it is wrong) for every edge that breaks the layering."""
    bad = []
    for src, path in GEARBENCH.items():
        if src == "gearbench":
            continue                                  # the lazy facade re-exports every layer
        s = unit(src)
        for line, mod, name in imports(src, path):
            target = _resolve(mod, name)
            if target is None:
                continue
            if target == "baselines" or target.startswith("baselines."):
                bad.append((src, line, target, "gearbench must not import baselines"))
            elif target.startswith("gearbench.") and unit(target) != s:
                t = unit(target)
                if LAYERS[t] > LAYERS[s]:
                    bad.append((src, line, target, f"layer {s} ({LAYERS[s]}) imports {t} ({LAYERS[t]})"))
    return bad


def private_uses() -> list[tuple[str, int, str]]:
    """(baselines module, line, private gearbench name) for every use of gearbench's private API."""
    bad = []
    for src, path in BASELINES.items():
        tree = ast.parse(path.read_text(), str(path))
        aliases = {}
        for line, mod, name in imports(src, path):
            if not mod.startswith("gearbench"):
                continue
            full = mod if name is None else f"{mod}.{name}"
            if any(p.startswith("_") and not p.startswith("__") for p in full.split(".")):
                bad.append((src, line, full))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("gearbench"):
                for a in node.names:
                    if f"{node.module}.{a.name}" in GEARBENCH:
                        aliases[a.asname or a.name] = f"{node.module}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith("gearbench") and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and node.attr.startswith("_") and not node.attr.startswith("__")):
                bad.append((src, node.lineno, f"{aliases[node.value.id]}.{node.attr}"))
    return bad


def _known(edge_src: str, target: str, allowed: dict) -> tuple[str, str] | None:
    for key in allowed:
        if key[0] == edge_src and (target == key[1] or target.startswith(key[1] + ".")):
            return key
    return None


def test_every_module_has_a_layer():
    missing = sorted({unit(m) for m in GEARBENCH if m != "gearbench"} - set(LAYERS))
    assert not missing, f"modules without a layer (add them to LAYERS in tests/test_layers.py): {missing}"


def test_layers_import_only_downward():
    edges = upward_edges()
    new = [e for e in edges if _known(e[0], e[2], KNOWN_UPWARD) is None]
    assert not new, "upward imports:\n" + "\n".join(f"  {s}:{line} imports {t}: {why}" for s, line, t, why in new)
    used = {_known(e[0], e[2], KNOWN_UPWARD) for e in edges}
    stale = sorted(set(KNOWN_UPWARD) - used)
    assert not stale, f"these known edges are gone: remove them from KNOWN_UPWARD: {stale}"


def test_baselines_use_the_public_api_only():
    uses = private_uses()
    new = [u for u in uses if _known(u[0], u[2], KNOWN_PRIVATE) is None]
    assert not new, "private gearbench names used by baselines:\n" + "\n".join(
        f"  {s}:{line} uses {name}" for s, line, name in new)
    stale = sorted(set(KNOWN_PRIVATE) - {_known(u[0], u[2], KNOWN_PRIVATE) for u in uses})
    assert not stale, f"these known uses are gone: remove them from KNOWN_PRIVATE: {stale}"


@pytest.mark.parametrize(("source", "expected"), [
    ("from ..features import rms\n", ("gearbench.features", "layer signals (1) imports features (5)")),
    ("def f():\n    import baselines.policies\n", ("baselines.policies", "gearbench must not import baselines")),
    ("REG = {'x': 'baselines.chance:RandomDetector'}\n", ("baselines.chance", "gearbench must not import baselines")),
    ("from .. import simulate\n", ("gearbench.dynamics", "layer signals (1) imports dynamics (4)")),
    ("from .. import __version__, _validate\n", None),
    ("from . import residual\nfrom .._io import atomic_path\n", None),
])
def test_the_walker_sees_every_kind_of_import(tmp_path, monkeypatch, source, expected):
    """The checker itself: a module written into the signals layer with one import of each kind."""
    fake = tmp_path / "probe.py"
    fake.write_text(source)
    monkeypatch.setitem(GEARBENCH, "gearbench.signals.probe", fake)
    found = [(t, why) for s, _, t, why in upward_edges() if s == "gearbench.signals.probe"]
    assert found == ([] if expected is None else [expected])
