"""Generator of the straight-line right-hand sides of the four models (``_generated.py``).

One source of truth for the equations: the assembled matrices of :mod:`.models`.  In the
acceleration form

    q̈ = b − AK·q − AC·q̇ − N·am + μ·N·(f0·ax + f1·ap + f2·ag),   N = Km·(g·q) + Cm·(g·q̇),

most entries are structurally zero (6 DOF: 8 of 72 in [AK AC]).  For each model the generator
takes the structural non-zeros (the union over the presets with an asymmetric disc, friction and
gyroscopic terms on, entries below 1e-15 of their row's scale dropped) and writes the right-hand
side as straight-line code over them; the coefficient values are read at run time from one vector
``p`` packed by :func:`pack` in the order of :func:`layout`.  ``gearbench.dynamics.simulate``
refuses a system whose matrices have a non-zero outside the pattern (then regenerate).

Regenerate after changing the models (a test checks the file is current)::

    python -m gearbench.dynamics._codegen
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from .models import DOFS, MODELS, Model, assemble

#: relative size under which an entry of the acceleration form counts as zero
ZERO = 1e-15
VECTORS = ("g", "b", "am", "ax", "ap", "ag")
MATRICES = ("ak", "ac")


def _arrays(mdl: Model) -> dict:
    ak, ac, b, am, ax, ap, ag = mdl.acceleration_form()
    return {"g": mdl.g, "b": b, "am": am, "ax": ax, "ap": ap, "ag": ag, "ak": ak, "ac": ac}


def _nonzero(a: np.ndarray) -> np.ndarray:
    if a.ndim == 1:
        return np.abs(a) > ZERO * max(float(np.abs(a).max(initial=0.0)), 1e-300)
    full = np.abs(a)
    return full > ZERO * np.maximum(full.max(axis=1, keepdims=True), 1e-300)


@cache
def layout(model: str) -> tuple:
    """Packing order of ``p``.

    (name, index) for vectors, (name, (i, j)) for matrices, after the three scalars μ, cm_const,
    cm_sqrt (p[0], p[1], p[2]).
    """
    from .. import presets

    masks: dict = {}
    for name in presets.names():
        system = presets.get(name).with_(support_a=0.07, support_b=0.03)
        for gyro in (True, False):
            arr = _arrays(assemble(system, model, gyroscopic=gyro))
            for key, a in arr.items():
                nz = _nonzero(a)
                if key in ("ak", "ac"):      # [AK AC] share the row scale, as in the kernel's sum
                    both = np.hstack([arr["ak"], arr["ac"]])
                    nz = _nonzero(both)[:, :a.shape[1]] if key == "ak" else _nonzero(both)[:, a.shape[1]:]
                masks[key] = nz | masks.get(key, np.zeros_like(nz))
    out = []
    for key in VECTORS:
        out += [(key, int(i)) for i in np.flatnonzero(masks[key])]
    for key in MATRICES:
        out += [(key, (int(i), int(j))) for i, j in zip(*np.nonzero(masks[key]), strict=True)]
    return tuple(out)


def pack(mdl: Model) -> np.ndarray:
    """The coefficient vector ``p`` of the generated right-hand side of ``mdl``.

    Raises if ``mdl`` has a structural non-zero outside the generated pattern.
    """
    arr = _arrays(mdl)
    lay = layout(mdl.name)
    p = [mdl.friction_coef, mdl.cm_const, mdl.cm_sqrt]
    covered = {k: np.zeros(arr[k].shape, dtype=bool) for k in arr}
    for key, idx in lay:
        p.append(float(arr[key][idx]))
        covered[key][idx] = True
    both = np.hstack([arr["ak"], arr["ac"]])
    nzb = _nonzero(both)
    n = mdl.n
    for key in arr:
        nz = nzb[:, :n] if key == "ak" else nzb[:, n:] if key == "ac" else _nonzero(arr[key])
        if np.any(nz & ~covered[key]):
            raise RuntimeError(f"model {mdl.name}: {key} has non-zero entries outside the generated "
                               "right-hand side; regenerate it (python -m gearbench.dynamics._codegen)")
    return np.array(p, dtype=np.float64)


def _ident(model: str) -> str:
    return "m" + model.replace("to", "_to_")


def _wrap(lead: str, expr: str, width: int = 110) -> list[str]:
    """``lead + expr`` split at the operators into lines of at most ``width`` characters."""
    if len(lead) + len(expr) <= width:
        return [lead + expr]
    words = expr.split(" ")
    lines, cur = [], lead + "("
    indent = " " * len(cur)
    for k, w in enumerate(words):
        if w in ("+", "-") and len(cur) + len(w) + len(words[k + 1]) + 2 > width:
            lines.append(cur)
            cur = indent + w
        else:
            cur = cur + (" " if cur.strip() and not cur.endswith("(") else "") + w
    lines.append(cur + ")")
    return lines


def _rhs_source(model: str, field: bool = False) -> str:
    """The right-hand side of ``model``; ``field``: with the inputs e, ė (m, m/s) and L (see :mod:`._field_kernels`)."""
    dofs = DOFS[model]
    n = len(dofs)
    lay = layout(model)
    pos = {entry: 3 + k for k, entry in enumerate(lay)}
    name = _ident(model)

    def dot(vec, offset):
        terms = [f"p[{pos[(vec, i)]}] * y[{offset + i}]" for key, i in lay if key == vec]
        return " + ".join(terms) if terms else "0.0"

    if field:
        head = [f"def _rhs_field_{name}(y, dy, p, km, f0, f1, f2, e, ed, lf):",
                f'    """Model "{model}", field tier (generated): dy = f(y) for y = [q, q̇], inputs e, ė, L."""',
                f"    # q = {', '.join(dofs)}",
                *_wrap("    d = e + ", dot("g", 0)),
                *_wrap("    dd = ed + ", dot("g", n))]
    else:
        head = [f"def _rhs_{name}(y, dy, p, km, f0, f1, f2):",
                f'    """Model "{model}" (generated): dy = f(y) for y = [q, q̇]."""',
                f"    # q = {', '.join(dofs)}",
                *_wrap("    d = ", dot("g", 0)),
                *_wrap("    dd = ", dot("g", n))]
    lines = [
        '@nb.njit(inline="always", **_OPTS)',
        *head,
        "    cm = p[1]",
        "    if p[2] != 0.0:",
        "        cm += p[2] * math.sqrt(km if km > 0.0 else 0.0)",
        "    force = km * d + cm * dd",
        "    mf = p[0] * force",
    ]
    for var, vec, col in (("cx", "ax", "f0"), ("cp", "ap", "f1"), ("cg", "ag", "f2")):
        if any(key == vec for key, _ in lay):
            lines.append(f"    {var} = mf * {col}")
    for i in range(n):
        lines.append(f"    dy[{i}] = y[{n + i}]")
    force_of = {"am": ("-", "force"), "ax": ("+", "cx"), "ap": ("+", "cp"), "ag": ("+", "cg")}
    for i in range(n):
        terms = []
        if ("b", i) in pos:
            terms.append(("+", f"p[{pos[('b', i)]}] * lf" if field else f"p[{pos[('b', i)]}]"))
        for vec in ("am", "ax", "ap", "ag"):
            if (vec, i) in pos:
                sign, var = force_of[vec]
                terms.append((sign, f"{var} * p[{pos[(vec, i)]}]"))
        for key, offset in (("ak", 0), ("ac", n)):
            for k2, idx in lay:
                if k2 == key and idx[0] == i:
                    terms.append(("-", f"p[{pos[(key, idx)]}] * y[{offset + idx[1]}]"))
        if not terms:
            expr = "0.0"
        else:
            expr = ("-" if terms[0][0] == "-" else "") + terms[0][1]
            expr += "".join(f" {sign} {text}" for sign, text in terms[1:])
        lines.extend(_wrap(f"    dy[{n + i}] = ", expr))
    return "\n".join(lines) + "\n"


#: the imports every generated module starts with (the Butcher tableau and the Km lookup of ``_kernels``)
_IMPORTS = """import math

import numba as nb
import numpy as np

from .._jit import JIT_OPTIONS as _OPTS
from .._jit import announce_compilation
{extra}from ._kernels import (
""" + "".join(f"    {name},\n" for name in ("A21", "A31", "A32", "A41", "A42", "A43", "A51", "A52", "A53", "A54",
                                         "A61", "A62", "A63", "A64", "A65", "B1", "B3", "B4", "B5", "B6",
                                         "lookup")) + """)

announce_compilation()

"""

HEADER = '''"""Straight-line right-hand sides and integrators of the four models (generated: do not edit).

Straight-line right-hand sides and integrators of the four models — GENERATED by
``python -m gearbench.dynamics._codegen`` from the assembled matrices and the integrator template
of :mod:`._kernels` (see :mod:`._codegen`); do not edit.

``_rhs_<model>(y, dy, p, km, f0, f1, f2)`` writes dy = f(y) for y = [q, q̇] at mesh stiffness
``km`` and friction weights f0, f1, f2, with the coefficients ``p`` of ``_codegen.pack``.
``KERNELS[model]`` = (integrate_case, integrate_batch) of that model.
"""

'''

FIELD_HEADER = '''"""Field-tier right-hand sides and integrators of the four models (generated: do not edit).

GENERATED by ``python -m gearbench.dynamics._codegen`` from the assembled matrices and the field
integrator template of :mod:`._field_kernels`; do not edit.

``_rhs_field_<model>(y, dy, p, km, f0, f1, f2, e, ed, lf)``: the right-hand side of ``_generated.py``
with the transmission error e, its rate ed added to the mesh deflection and the load factor lf on
the external torques.  ``KERNELS[model]`` = (integrate_field, integrate_field_batch) of that model.
"""

'''


def _module_source(header: str, template: str, *, field: bool, extra_import: str, constants: str) -> str:
    """A generated module: header, imports, then per model its right-hand side and integrators."""
    rhs, case, batch, what = (("_rhs_field_", "integrate_field_", "integrate_field_batch_", "field right-hand side")
                              if field else ("_rhs_", "integrate_case_", "integrate_batch_", "right-hand side"))
    from ._kernels import FRAGMENTS

    for key, text in FRAGMENTS.items():
        template = template.replace(key, text)
    parts = [header, _IMPORTS.format(extra=extra_import), constants]
    for m in MODELS:
        ident = _ident(m)
        parts.append("\n" + _rhs_source(m, field=field) + "\n")
        parts.append(template.replace("__M__", ident).replace("__RHS__", f"{rhs}{ident}").replace("__NAME__", m)
                     .replace("__N__", str(len(DOFS[m])))
                     .replace("__NP__", str(3 + len(layout(m)))))
    parts.append(f"\n\n#: model -> ({case.rstrip('_')}, {batch.rstrip('_')})\nKERNELS = {{\n")
    for m in MODELS:
        parts.append(f"    {m!r}: ({case}{_ident(m)}, {batch}{_ident(m)}),\n")
    parts.append(f"}}\n#: model -> {what}\nRHS = {{\n")
    for m in MODELS:
        parts.append(f"    {m!r}: {rhs}{_ident(m)},\n")
    parts.append("}\n")
    return "".join(parts)


def source() -> str:
    """The text of ``_generated.py``."""
    from ._kernels import TEMPLATE

    ncoef = tuple(3 + len(layout(m)) for m in MODELS)
    constants = (f"MODELS = {MODELS!r}\n#: length of the coefficient vector p of each model\n"
                 f"N_COEFFICIENTS = {ncoef!r}\n\n")
    return _module_source(HEADER, TEMPLATE, field=False, extra_import="", constants=constants)


def field_source() -> str:
    """The text of ``_generated_field.py``."""
    from ._field_kernels import TEMPLATE

    return _module_source(FIELD_HEADER, TEMPLATE, field=True,
                          extra_import="from ._field_kernels import crossing, hermite\n",
                          constants=f"MODELS = {MODELS!r}\n\n")


def path() -> Path:
    """Path of ``_generated.py``."""
    return Path(__file__).with_name("_generated.py")


def field_path() -> Path:
    """Path of ``_generated_field.py``."""
    return Path(__file__).with_name("_generated_field.py")


def main() -> int:
    path().write_text(source())
    print(f"wrote {path()}")
    field_path().write_text(field_source())
    print(f"wrote {field_path()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
