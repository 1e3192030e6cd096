"""numba options shared by the package's kernels, and the first-run compilation notice.

``JIT_OPTIONS`` is the one place of the fastmath / error-model flags: every serial kernel uses it,
parallel ones add ``parallel=True`` (numba caches those too).

A first run compiles the kernels (tens of seconds); later runs load them from numba's on-disk
cache.  :func:`announce_compilation` logs one INFO line, "compiling numba kernels (first run
only)…", the first time numba actually *compiles* (not loads from its cache) a gearbench kernel in
this process, so that a first run is not silent.  It listens to numba's public ``numba:compile``
event, which is not raised on a cache hit.
"""

from __future__ import annotations

import logging

log = logging.getLogger("gearbench")

JIT_OPTIONS = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}

_state = {"installed": False, "announced": False}


def announce_compilation() -> None:
    """Install (once) the listener that announces the first compilation of a gearbench kernel."""
    if _state["installed"]:
        return
    from numba.core import event

    class _Notice(event.Listener):
        def on_start(self, ev):
            if _state["announced"]:
                return
            disp = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
            module = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
            if module.startswith("gearbench"):
                _state["announced"] = True
                log.info("compiling numba kernels (first run only; later runs load them from the cache)…")

        def on_end(self, ev):
            pass

    event.register("numba:compile", _Notice())
    _state["installed"] = True
