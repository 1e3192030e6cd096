"""numba kernels of the potential-energy tooth stiffness (private).

All arrays float64; loops over cases run in parallel, everything else is serial.  The public
wrappers in :mod:`gearbench.stiffness.tooth` prepare the arrays and document the equations.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._jit import announce_compilation

announce_compilation()

#: codes of the thickness-reduction methods (Paper III)
METHOD_1, METHOD_2, METHOD_3 = 1, 2, 3


@njit(cache=True, inline="always")
def _limit_half_thickness(u, hx, method, hq, u_c, u_tip, u_a, h_a, shape_s, shape_p):
    """Half thickness hx' of the cracked side at centre-line coordinate u.

    method 1: hx' = min(hx, hq) everywhere (Chen & Shao 2011).
    method 2: hx' = hq on the cracked root band u_c ≤ u ≤ u_tip, hx elsewhere (Chaari 2009).
    method 3: hx' = min(hx, hq) below the crack tip; above it min(hx, h_a + (hq − h_a)·P(s)),
              s = (u − u_tip)/(u_a − u_tip), P the normalised tooth-profile shape (Paper III).
    Below the crack start u_c (a crack starting above the fixed end) the section is whole.
    """
    if u < u_c:
        return hx
    if method == 1:
        return hx if hx < hq else hq
    if method == 2:
        if u >= u_c and u <= u_tip:
            return hx if hx < hq else hq
        return hx
    if u <= u_tip:
        return hx if hx < hq else hq
    s = (u - u_tip) / (u_a - u_tip)
    n = shape_s.shape[0]
    if s >= 1.0:
        p = shape_p[n - 1]
    else:
        pos = s * (n - 1)
        k = int(pos)
        f = pos - k
        p = shape_p[k] * (1.0 - f) + shape_p[k + 1] * f
    lim = h_a + (hq - h_a) * p
    return hx if hx < lim else lim


@njit(cache=True)
def tooth_compliance_terms(uq, hxq, wq, nbelow, u_load, h_load, alpha1, slice_hq, slice_utip,
                           method, u_c, u_a, h_a, shape_s, shape_p, youngs, shear):
    """Bending, shear and axial compliances per unit width for every case, slice and load point.

    uq, hxq, wq : quadrature points (u ascending from the fixed end), healthy half thickness and
                  weights (dx) of the tooth beam.
    nbelow[j]   : number of quadrature points between the fixed end and load point j.
    u_load, h_load, alpha1 : load point (centre-line coordinate, half thickness) and load angle.
    slice_hq, slice_utip : (n_cases, n_slices) hq = hc − q(z)·sin αc and u_tip = u_c + q(z)·cos αc.

    Returns cb, cs, ca of shape (n_cases, n_slices, n_load) in m/N per metre of width:
        cb = ∫ 12 (x cos α1 − h sin α1)² / (E H³) dx,  cs = ∫ 1.2 cos² α1 / (G H) dx,
        ca = ∫ sin² α1 / (E H) dx,   H = hx + hx',   x = u_load − u.
    """
    n_cases, n_slices = slice_hq.shape
    n_load = u_load.shape[0]
    nq = uq.shape[0]
    cb = np.empty((n_cases, n_slices, n_load))
    cs = np.empty((n_cases, n_slices, n_load))
    ca = np.empty((n_cases, n_slices, n_load))
    u0 = uq[0]
    for c in range(n_cases):
        a0 = np.empty(nq + 1)
        a1 = np.empty(nq + 1)
        a2 = np.empty(nq + 1)
        b0 = np.empty(nq + 1)
        for i in range(n_slices):
            hq = slice_hq[c, i]
            ut = slice_utip[c, i]
            a0[0] = 0.0
            a1[0] = 0.0
            a2[0] = 0.0
            b0[0] = 0.0
            for k in range(nq):
                u = uq[k]
                hx = hxq[k]
                hp = _limit_half_thickness(u, hx, method, hq, u_c, ut, u_a, h_a, shape_s, shape_p)
                big_h = hx + hp
                w = wq[k]
                g = 12.0 * w / (youngs * big_h * big_h * big_h)
                du = u - u0
                a0[k + 1] = a0[k] + g
                a1[k + 1] = a1[k] + g * du
                a2[k + 1] = a2[k] + g * du * du
                b0[k + 1] = b0[k] + w / big_h
            for j in range(n_load):
                m = nbelow[j]
                ca1 = np.cos(alpha1[j])
                sa1 = np.sin(alpha1[j])
                ul = u_load[j] - u0
                hl = h_load[j]
                # ∫ (x cos α1 − h sin α1)² g with x = ul − du, expanded in the cumulative moments
                xx = ul * ul * a0[m] - 2.0 * ul * a1[m] + a2[m]
                x1 = ul * a0[m] - a1[m]
                cb[c, i, j] = ca1 * ca1 * xx - 2.0 * ca1 * sa1 * hl * x1 + hl * hl * sa1 * sa1 * a0[m]
                cs[c, i, j] = 1.2 * ca1 * ca1 * b0[m] / shear
                ca[c, i, j] = sa1 * sa1 * b0[m] / youngs
    return cb, cs, ca


@njit(cache=True)
def slices_to_tooth_stiffness(cb, cs, ca, dz):
    """Tooth stiffness Kt = Σ_z dz / (cb + cs + ca) (slices in parallel), shape (n_cases, n_load)."""
    n_cases, n_slices, n_load = cb.shape
    out = np.zeros((n_cases, n_load))
    for c in range(n_cases):
        for i in range(n_slices):
            for j in range(n_load):
                out[c, j] += dz[i] / (cb[c, i, j] + cs[c, i, j] + ca[c, i, j])
    return out


@njit(cache=True)
def apply_operator(t, y, out):
    """Compute out = t @ y by plain loops (no BLAS threads): t (r, k), y (k, L), out (r, L)."""
    n_r, n_k = t.shape
    n_l = y.shape[1]
    for i in range(n_r):
        for c in range(n_l):
            out[i, c] = 0.0
        for k in range(n_k):
            w = t[i, k]
            if w != 0.0:
                for c in range(n_l):
                    out[i, c] += w * y[k, c]
