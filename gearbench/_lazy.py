"""Names of a package imported on first use (PEP 562 module ``__getattr__`` and ``__dir__``).

A package that keeps numerical libraries out of ``gearbench --help`` lists its public names with the
module (relative to it) that defines each; the first access imports that module and keeps the value
in the package's namespace, so later accesses are plain attribute look-ups.
"""

from __future__ import annotations

import importlib
import sys


def lazy_names(package: str, table: dict[str, str]):
    """(``__getattr__``, ``__dir__``) for ``package`` (its ``__name__``): ``table`` maps a name to its module."""

    def __getattr__(name):
        if name in table:
            value = getattr(importlib.import_module(table[name], package), name)
            setattr(sys.modules[package], name, value)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(table))

    return __getattr__, __dir__
