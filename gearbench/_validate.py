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


def did_you_mean(value, allowed) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``allowed`` to ``value`` (difflib), else ``""``."""
    import difflib

    close = difflib.get_close_matches(str(value), [str(a) for a in allowed], n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _unwrap(annotation):
    """The pydantic model, dict value or list item type behind ``Optional[...]`` / ``X | None``."""
    import typing

    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if typing.get_origin(annotation) in (typing.Union, getattr(__import__("types"), "UnionType", None)) and args:
        return args[0]
    return annotation


def _field_at(model, loc):
    """(the allowed keys of the table holding ``loc[-1]``, the pydantic ``FieldInfo`` of ``loc``) or Nones."""
    import typing

    keys, info, node = None, None, model
    for part in loc:
        node = _unwrap(node)
        fields = getattr(node, "model_fields", None)
        if fields is not None and isinstance(part, str):
            keys = sorted(f.alias or n for n, f in fields.items())
            by_key = {(f.alias or n): f for n, f in fields.items()} | dict(fields)
            info = by_key.get(part)
            node = None if info is None else info.annotation
            continue
        origin, args = typing.get_origin(node), typing.get_args(node)
        if origin is dict and len(args) == 2:
            node, keys, info = args[1], None, None
        elif origin in (list, tuple) and args:
            node, keys = args[0], None
        else:
            return keys, info
    return keys, info


def _bounds(info) -> str:
    """``[lo, hi]`` of a pydantic field (``ge``/``gt``/``le``/``lt`` of its metadata), or ``""``."""
    lo = hi = None
    lo_open = hi_open = False
    for m in getattr(info, "metadata", ()) or ():
        for attr, open_ in (("ge", False), ("gt", True)):
            if getattr(m, attr, None) is not None:
                lo, lo_open = getattr(m, attr), open_
        for attr, open_ in (("le", False), ("lt", True)):
            if getattr(m, attr, None) is not None:
                hi, hi_open = getattr(m, attr), open_
    if lo is None and hi is None:
        return ""
    return (f"{'(' if lo_open or lo is None else '['}{'-inf' if lo is None else lo}, "
            f"{'inf' if hi is None else hi}{')' if hi_open or hi is None else ']'}")


_KINDS = {"int": "an integer", "float": "a number", "bool": "true or false", "string": "text",
          "str": "text", "list": "a list", "tuple": "a list", "dict": "a table", "model": "a table"}


def _one(err, model) -> str:
    loc = err.get("loc") or ()
    key = "".join(f"[{p}]" if isinstance(p, int) else (f".{p}" if i else str(p)) for i, p in enumerate(loc))
    value = err.get("input")
    typ, msg, ctx = err.get("type", ""), err.get("msg", ""), err.get("ctx") or {}
    keys, info = _field_at(model, loc) if model is not None else (None, None)
    shown = "a table" if isinstance(value, dict) else repr(value)
    if typ.startswith("value_error") or typ == "assertion_error":
        text = str(ctx.get("error", msg)).removeprefix("Value error, ")
        return f"{key}: {text}" if key else text
    if typ == "extra_forbidden":
        allowed = f" (known keys: {', '.join(keys)})" if keys else ""
        return f"{key} is not a known key{did_you_mean(loc[-1], keys or [])}{allowed}"
    if typ == "missing":
        return f"{key} is missing: it is required"
    if typ in ("greater_than_equal", "greater_than", "less_than_equal", "less_than"):
        rng = _bounds(info)
        if not rng:
            rng = {"greater_than_equal": f"[{ctx.get('ge')}, inf)", "greater_than": f"({ctx.get('gt')}, inf)",
                   "less_than_equal": f"(-inf, {ctx.get('le')}]", "less_than": f"(-inf, {ctx.get('lt')})"}[typ]
        return f"{key} = {shown} is outside the allowed range {rng}"
    if typ in ("too_short", "too_long"):
        return f"{key} = {shown} must hold at least {ctx.get('min_length', 1)} entries" if typ == "too_short" else \
            f"{key} = {shown} holds more than {ctx.get('max_length')} entries"
    if typ in ("literal_error", "enum"):
        expected = str(ctx.get("expected", ""))
        options = [o.strip().strip("'\"") for o in expected.replace(" or ", ",").split(",") if o.strip()]
        return f"{key} = {shown} is not one of {options}{did_you_mean(value, options)}"
    kind = _KINDS.get(typ.split("_")[0])
    if kind is not None and typ.endswith(("_type", "_parsing", "_from_float", "_fractional_part")):
        return f"{key} = {shown} must be {kind}"
    return f"{key}: {msg} (value {shown})"


def pydantic_errors(exc, model=None) -> str:
    """The errors of a pydantic ``ValidationError`` as one line: per error the key, the value and the rule.

    Unknown keys get a did-you-mean from the keys of their table (``model``: the validated pydantic
    class, to find the keys and the declared bounds); several errors are joined by ``"; "``.
    """
    return "; ".join(dict.fromkeys(_one(err, model) for err in exc.errors()))


def choice(name: str, value, allowed) -> str:
    """One of a fixed set of names."""
    if value not in allowed:
        raise ValueError(f"{name} = {value!r} is not one of {sorted(allowed)}")
    return value


# -- ranges shared by a config key and the command-line flag that stands for it -------------------------
#: worker processes: ``--workers`` (datasets) and ``--jobs`` (fitting)
MAX_PROCESSES = 1024
