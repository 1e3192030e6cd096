"""Input checks shared by every parameter object.

Every check raises a ``ValueError`` (or ``TypeError`` for a wrong type) whose message names the
field, the value received and the allowed range, so that bad input never travels downstream as a
silently clipped value or a NaN.
"""

from __future__ import annotations

import math
from numbers import Integral, Real


def real(name: str, value, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False, hi_open: bool = False) -> float:
    """Return ``value`` as a finite float inside the given range, or raise naming ``name``.

    ``lo``/``hi`` are inclusive unless ``lo_open``/``hi_open`` are set.
    """
    if isinstance(value, bool) or not isinstance(value, Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    lo_ok = lo is None or (v > lo if lo_open else v >= lo)
    hi_ok = hi is None or (v < hi if hi_open else v <= hi)
    if not (lo_ok and hi_ok):
        left = "-inf" if lo is None else f"{lo:g}"
        right = "inf" if hi is None else f"{hi:g}"
        rng = f"{'(' if lo_open or lo is None else '['}{left}, {right}{')' if hi_open or hi is None else ']'}"
        raise ValueError(f"{name} = {v!r} is outside the allowed range {rng}")
    return v


def positive(name: str, value) -> float:
    """A finite real number > 0."""
    return real(name, value, lo=0.0, lo_open=True)


def non_negative(name: str, value) -> float:
    """A finite real number >= 0."""
    return real(name, value, lo=0.0)


def integer(name: str, value, *, lo: int | None = None, hi: int | None = None) -> int:
    """An integer inside [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        left = "-inf" if lo is None else str(lo)
        right = "inf" if hi is None else str(hi)
        raise ValueError(f"{name} = {v} is outside the allowed range [{left}, {right}]")
    return v


def pydantic_errors(exc) -> str:
    """One line per error of a pydantic ``ValidationError``: the key path, the message, the value."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        got = "" if err["type"] == "missing" or isinstance(err.get("input"), dict) else f" (got {err['input']!r})"
        lines.append(f"{loc}: {err['msg']}{got}")
    return "\n  ".join(lines)


def choice(name: str, value, allowed) -> str:
    """One of a fixed set of names."""
    if value not in allowed:
        raise ValueError(f"{name} = {value!r} is not one of {sorted(allowed)}")
    return value


# -- ranges shared by a config key and the command-line flag that stands for it -------------------------
#: worker processes: ``--workers`` (datasets) and ``--jobs`` (fitting)
MAX_PROCESSES = 1024
