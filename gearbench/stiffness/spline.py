"""Interpolating quintic splines on a uniform grid, as per-cell Taylor coefficients.

The mesh stiffness is smooth between the mesh events (contact entry, exit, pitch-point crossing)
and is known at the nodes of a uniform grid on each such segment.  Between the nodes it is
represented by the not-a-knot interpolating spline of degree 5 (C⁴ at the interior nodes; any
polynomial of degree ≤ 5 is reproduced exactly), stored per cell i (nodes i, i+1) as the Taylor
coefficients about the cell centre in the local coordinate r = x − i − ½ ∈ [−½, ½] (x in cell
units):

    s(x) = Σ_j a[i, j]·r^j,   j = 0 … 5.

Why degree 5: the integrator (Dormand–Prince 5) keeps its fifth order only if the right-hand side
is about that smooth across the steps it takes; a linear interpolant puts a kink at every node and
drops it to second order, a cubic spline to fourth (see ``experiments/convergence.py``).

The spline of n cells is a fixed linear map of the n + 1 node values (``operator(n)``, computed once
per n by one dense solve of the 6n conditions: interpolation at both ends of every cell, continuity
of the derivatives 1–4 at the n − 1 interior nodes, and not-a-knot — continuity of the fifth
derivative — at nodes 1, 2, n − 2, n − 1).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

#: polynomial degree of the spline
DEGREE = 5
#: fewest cells a segment may have (the spline of 5 cells is the single interpolating quintic)
MIN_CELLS = DEGREE


def _derivative_row(k: int, r: float) -> np.ndarray:
    """Weights of d^k/dr^k (Σ a_j r^j) at r on the coefficients a_0 … a_DEGREE."""
    out = np.zeros(DEGREE + 1)
    for j in range(k, DEGREE + 1):
        out[j] = math.factorial(j) / math.factorial(j - k) * r ** (j - k)
    return out


@lru_cache(maxsize=128)
def operator(n: int) -> np.ndarray:
    """Map (n·(DEGREE+1), n+1) from the node values to the cell coefficients (row i·6 + j = a[i, j])."""
    if n < MIN_CELLS:
        raise ValueError(f"n = {n} cells: the quintic spline needs at least {MIN_CELLS}")
    m = DEGREE + 1
    size = m * n
    a = np.zeros((size, size))
    b = np.zeros((size, n + 1))
    lo, hi = _derivative_row(0, -0.5), _derivative_row(0, 0.5)
    row = 0
    for i in range(n):
        a[row, i * m:(i + 1) * m] = lo
        b[row, i] = 1.0
        a[row + 1, i * m:(i + 1) * m] = hi
        b[row + 1, i + 1] = 1.0
        row += 2
    knots = (1, 2, n - 2, n - 1)
    for node in range(1, n):
        orders = range(1, DEGREE + 1) if node in knots else range(1, DEGREE)
        for k in orders:
            a[row, (node - 1) * m:node * m] = _derivative_row(k, 0.5)
            a[row, node * m:(node + 1) * m] = -_derivative_row(k, -0.5)
            row += 1
    assert row == size
    t = np.linalg.solve(a, b)
    t.setflags(write=False)
    return t


def coefficients(y: np.ndarray) -> np.ndarray:
    """Cell coefficients (n, DEGREE+1, L) of the splines through the columns of ``y`` (n+1, L)."""
    from ._kernels import apply_operator

    y = np.ascontiguousarray(y, dtype=np.float64)
    n = y.shape[0] - 1
    t = operator(n)
    out = np.empty((t.shape[0], y.shape[1]))
    apply_operator(t, y, out)
    return out.reshape(n, DEGREE + 1, y.shape[1])


def evaluate(a: np.ndarray, r) -> np.ndarray:
    """Σ_j a[..., j]·r^j by Horner's rule (``a`` with the coefficient axis last)."""
    r = np.asarray(r, dtype=float)
    out = a[..., DEGREE]
    for j in range(DEGREE - 1, -1, -1):
        out = out * r + a[..., j]
    return out
