"""Numba kernels of the dynamic simulator (private).

The integrator, written once here as a template and specialised per model into ``_generated.py``
(see :mod:`._codegen`).

The equation integrated (see :mod:`gearbench.dynamics.models` for its derivation):

    q̈ = b − AK·q − AC·q̇ − N·am + μ·N·(f0·ax + f1·ap + f2·ag)
    N = Km·δ + Cm·δ̇,  δ = g·q,  Cm = cm_const + cm_sqrt·sqrt(Km)

written out per model as straight-line code (``_rhs_<model>``, generated from the assembled
matrices), with Km, f0, f1, f2 from the piecewise quintic spline between the mesh events
(:class:`gearbench.stiffness.MeshGrid`): segment s covers the pinion angles [φ_s, φ_{s+1}) of each
revolution, cell i of it the local coordinate x = (φ − φ_s)·n_s/(φ_{s+1} − φ_s) ∈ [i, i + 1], and
the four columns are Σ_j coef[cell, j, col]·(x − i − ½)^j.  The lookup angle is φ = ω·t + fb·θp
(fb = 0: the nominal angle, the default).

Event-aligned fixed-step Runge–Kutta: Dormand–Prince 5 (the 5th-order solution of DOPRI5(4),
FSAL) or classical RK4, at most ``dt/n_sub`` per step.  Every breakpoint φ_s is a step boundary:
with fb = 0 its time (φ_s + 2π·rev)/ω is known in advance, and a step that would cross it is cut
there (the output interval is then finished in equal steps); the integration never sees a jump or
a kink inside a step, so the method keeps its order at every speed and sampling rate.  With
fb ≠ 0 the crossing time depends on the state: it is predicted from φ̇ = ω + θ̇p, a step that
crossed unpredicted is cut by the secant, and the landing step is corrected by Newton iterations
on φ(t + h) = φ_s until |φ − φ_s| ≤ 1e-15·φ_s — exact to round-off as well.  After a breakpoint
the first stage is re-evaluated with the new segment (no FSAL across a jump).

Every output sample is checked: a non-finite state or |q_i| > bound_i stops the integration and
is reported by the status.  Periodic steady state: when ``spr`` > 0 (an integer number of samples
per revolution) the state at each revolution boundary after the dropped part is compared with the
one a revolution earlier; once every component differs by at most ``ptol``·(its peak-to-peak over
that revolution) + 1e-14·|its value|, the response is periodic (Km, the friction tables and the
loads repeat every pinion revolution) and the remaining samples are copies of the last revolution.

Why a template: a call between numba functions that passes arrays costs about 100 ns (it is not
inlined once the callee is large), which is more than the whole straight-line right-hand side; the
per-model kernels call only ``lookup`` and ``_rhs_<model>``, which numba inlines (``inline="always"``:
left to LLVM they stayed real calls that unpacked every array argument).
"""

from __future__ import annotations

import math

import numba as nb

from .._jit import JIT_OPTIONS as _OPTS

#: integrator name -> (kernel code, order)
INTEGRATORS = {"rk4": (0, 4), "dp5": (1, 5)}

# Dormand & Prince (1980) 5th-order solution (FSAL: stage 7 = next step's stage 1)
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84


@nb.njit(inline="always", **_OPTS)
def lookup(coef, cell0, ncell, x):
    """(Km, f0, f1, f2) at local coordinate x (cells) of the segment starting at cell ``cell0``.

    Returned as a tuple (inlined: they stay in registers), each column by Horner's rule.
    """
    i = math.floor(x) if x == x else 0
    if i < 0:
        i = 0
    elif i >= ncell:
        i = ncell - 1
    r = x - i - 0.5
    k = cell0 + i
    return (((((coef[k, 5, 0] * r + coef[k, 4, 0]) * r + coef[k, 3, 0]) * r + coef[k, 2, 0]) * r
             + coef[k, 1, 0]) * r + coef[k, 0, 0],
            ((((coef[k, 5, 1] * r + coef[k, 4, 1]) * r + coef[k, 3, 1]) * r + coef[k, 2, 1]) * r
             + coef[k, 1, 1]) * r + coef[k, 0, 1],
            ((((coef[k, 5, 2] * r + coef[k, 4, 2]) * r + coef[k, 3, 2]) * r + coef[k, 2, 2]) * r
             + coef[k, 1, 2]) * r + coef[k, 0, 2],
            ((((coef[k, 5, 3] * r + coef[k, 4, 3]) * r + coef[k, 3, 3]) * r + coef[k, 2, 3]) * r
             + coef[k, 1, 3]) * r + coef[k, 0, 3])


#: template fragments shared by the integrator templates (here and in :mod:`._field_kernels`):
#: ``__WORK__`` the work buffers and the copies of p and y0, ``__SEGMENT__`` the segment of the lookup
#: angle ``psi`` (right-continuous) and its ends phi0, phi1 in the current revolution
FRAGMENTS = {
    "__WORK__": """    # the work vectors and a copy of the coefficients p are pieces of one buffer of constant size:
    # LLVM then sees that they do not overlap and keeps values in registers across the stores
    work = np.empty(10 * m + __NP__)
    y = work[0:m]
    yn = work[m:2 * m]
    k1 = work[2 * m:3 * m]
    k2 = work[3 * m:4 * m]
    k3 = work[4 * m:5 * m]
    k4 = work[5 * m:6 * m]
    k5 = work[6 * m:7 * m]
    k6 = work[7 * m:8 * m]
    k7 = work[8 * m:9 * m]
    tmp = work[9 * m:10 * m]
    p = work[10 * m:]
    for i in range(__NP__):
        p[i] = params[i]
    for i in range(m):
        y[i] = y0[i]""",
    "__SEGMENT__": """    rev = math.floor(psi / two_pi)
    a = psi - rev * two_pi
    seg = 0
    while seg < n_seg - 1 and breakpoints[seg + 1] <= a:
        seg += 1
    phi0 = breakpoints[seg] + rev * two_pi
    phi1 = breakpoints[seg + 1] + rev * two_pi""",
}


#: the integrator; ``__M__`` is replaced by the model's identifier, ``__RHS__`` by its right-hand side,
#: ``__N__`` by its number of DOFs, ``__NP__`` by the length of its coefficient vector
TEMPLATE = '''
@nb.njit(**_OPTS)
def integrate_case___M__(params, coef, breakpoints, n_cells, cell0s, omega, fb, ithp, method, y0, dt, n_sub,
                         n_total, n_skip, store_idx, bound, spr, ptol, out):
    """Event-aligned fixed-step Runge–Kutta integration of one case of model __NAME__.

    Event-aligned fixed-step RK of model __NAME__ over ``n_total`` output samples of spacing ``dt``
    (sample 0 = ``y0`` at t = 0), at most ``dt/n_sub`` per step; ``method`` 0: RK4, 1: DP5.

    Writes q[store_idx] of samples k >= n_skip into ``out[k - n_skip]``.  Returns 0, or k + 1 for
    the first output sample k whose state is non-finite or exceeds ``bound`` (then stops).
    """
    # the number of DOFs is a compile-time constant of each model: the loops over the state have a
    # fixed trip count, which LLVM unrolls (the same operations in the same order)
    n = __N__
    m = 2 * n
    if bound.shape[0] != n or y0.shape[0] != m or params.shape[0] != __NP__:
        raise ValueError("integrate_case___M__: the arrays do not have the sizes of model __NAME__")
    n_seg = n_cells.shape[0]
    two_pi = breakpoints[n_seg]
__WORK__
    # (Km, f0, f1, f2) at the start of a segment (row), at the stages of a step (row2 ... row6)
    row = row2 = row3 = row4 = row5 = row6 = (0.0, 0.0, 0.0, 0.0)
    ysave = y0.copy()
    ymin = y0.copy()
    ymax = y0.copy()
    h_nom = dt / n_sub
    ns = store_idx.shape[0]
    # segment of the lookup angle at t = 0 (right-continuous)
    psi = fb * y[ithp]
__SEGMENT__
    t1 = phi1 / omega          # the time of phi1 with fb = 0
    scale = n_cells[seg] / (breakpoints[seg + 1] - breakpoints[seg])
    c0 = cell0s[seg]
    nc = n_cells[seg]
    t = 0.0
    row = lookup(coef, c0, nc, (omega * t - phi0 + fb * y[ithp]) * scale)
    __RHS__(y, k1, p, row[0], row[1], row[2], row[3])
    for k in range(n_total):
        if k > 0:
            big_t = k * dt
            while True:
                rem = big_t - t
                if rem <= 1e-12 * dt:
                    break
                nst = math.ceil(rem / h_nom - 1e-9)
                if nst < 1:
                    nst = 1
                h = rem if nst == 1 else rem / nst     # (rem / 1 is rem exactly)
                t_ev = t1 if fb == 0.0 else t + (phi1 - omega * t - y[ithp]) / (omega + y[n + ithp])
                land = t_ev < t + h * (1.0 + 1e-12)
                hs = t_ev - t if land else h
                if land and hs <= 1e-12 * h_nom:
                    hs = 0.0
                stepped = hs > 0.0
                it = 0
                while hs > 0.0:
                    # ---- one step of size hs from (t, y, k1) into yn, k7 = f(t + hs, yn) ----
                    # With fb = 0 the rows of the stages depend on t and hs only: they are all looked
                    # up first, off the chain of the state (the term fb·θp, ±0, does not change the
                    # cell nor r, so the rows are the same bits); with fb ≠ 0 each stage looks up its
                    # own at its state.
                    if method == 0:
                        if fb == 0.0:
                            row2 = lookup(coef, c0, nc, (omega * (t + 0.5 * hs) - phi0) * scale)
                            row6 = lookup(coef, c0, nc, (omega * (t + hs) - phi0) * scale)
                        for i in range(m):
                            tmp[i] = y[i] + 0.5 * hs * k1[i]
                        if fb != 0.0:
                            row2 = lookup(coef, c0, nc, (omega * (t + 0.5 * hs) - phi0 + fb * tmp[ithp]) * scale)
                        __RHS__(tmp, k2, p, row2[0], row2[1], row2[2], row2[3])
                        for i in range(m):
                            tmp[i] = y[i] + 0.5 * hs * k2[i]
                        if fb != 0.0:
                            row2 = lookup(coef, c0, nc, (omega * (t + 0.5 * hs) - phi0 + fb * tmp[ithp]) * scale)
                        __RHS__(tmp, k3, p, row2[0], row2[1], row2[2], row2[3])
                        for i in range(m):
                            tmp[i] = y[i] + hs * k3[i]
                        if fb != 0.0:
                            row6 = lookup(coef, c0, nc, (omega * (t + hs) - phi0 + fb * tmp[ithp]) * scale)
                        __RHS__(tmp, k4, p, row6[0], row6[1], row6[2], row6[3])
                        for i in range(m):
                            yn[i] = y[i] + hs / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                    else:
                        if fb == 0.0:
                            row2 = lookup(coef, c0, nc, (omega * (t + 0.2 * hs) - phi0) * scale)
                            row3 = lookup(coef, c0, nc, (omega * (t + 0.3 * hs) - phi0) * scale)
                            row4 = lookup(coef, c0, nc, (omega * (t + 0.8 * hs) - phi0) * scale)
                            row5 = lookup(coef, c0, nc, (omega * (t + hs * (8.0 / 9.0)) - phi0) * scale)
                            row6 = lookup(coef, c0, nc, (omega * (t + hs) - phi0) * scale)
                        for i in range(m):
                            tmp[i] = y[i] + hs * A21 * k1[i]
                        if fb != 0.0:
                            row2 = lookup(coef, c0, nc, (omega * (t + 0.2 * hs) - phi0 + fb * tmp[ithp]) * scale)
                        __RHS__(tmp, k2, p, row2[0], row2[1], row2[2], row2[3])
                        for i in range(m):
                            tmp[i] = y[i] + hs * (A31 * k1[i] + A32 * k2[i])
                        if fb != 0.0:
                            row3 = lookup(coef, c0, nc, (omega * (t + 0.3 * hs) - phi0 + fb * tmp[ithp]) * scale)
                        __RHS__(tmp, k3, p, row3[0], row3[1], row3[2], row3[3])
                        for i in range(m):
                            tmp[i] = y[i] + hs * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
                        if fb != 0.0:
                            row4 = lookup(coef, c0, nc, (omega * (t + 0.8 * hs) - phi0 + fb * tmp[ithp]) * scale)
                        __RHS__(tmp, k4, p, row4[0], row4[1], row4[2], row4[3])
                        for i in range(m):
                            tmp[i] = y[i] + hs * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
                        if fb != 0.0:
                            row5 = lookup(coef, c0, nc,
                                          (omega * (t + hs * (8.0 / 9.0)) - phi0 + fb * tmp[ithp]) * scale)
                        __RHS__(tmp, k5, p, row5[0], row5[1], row5[2], row5[3])
                        for i in range(m):
                            tmp[i] = y[i] + hs * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i]
                                                  + A65 * k5[i])
                        if fb != 0.0:
                            row6 = lookup(coef, c0, nc, (omega * (t + hs) - phi0 + fb * tmp[ithp]) * scale)
                        __RHS__(tmp, k6, p, row6[0], row6[1], row6[2], row6[3])
                        for i in range(m):
                            yn[i] = y[i] + hs * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i])
                    if fb != 0.0:      # the row at t + hs depends on the state
                        row6 = lookup(coef, c0, nc, (omega * (t + hs) - phi0 + fb * yn[ithp]) * scale)
                    __RHS__(yn, k7, p, row6[0], row6[1], row6[2], row6[3])
                    # ---- end of the step ----
                    if fb == 0.0:
                        break
                    psi1 = omega * (t + hs) + yn[ithp]
                    if not land:
                        if psi1 < phi1:
                            break
                        psi0 = omega * t + y[ithp]       # crossed unpredicted: cut the step there
                        land = True
                        hs = hs * (phi1 - psi0) / (psi1 - psi0)
                        continue
                    res = psi1 - phi1
                    it += 1
                    if abs(res) <= 1e-15 * abs(phi1) or it > 12:
                        break
                    hs -= res / (omega + yn[n + ithp])     # Newton on the crossing time
                if stepped:
                    for i in range(m):
                        y[i] = yn[i]
                if not land:
                    for i in range(m):
                        k1[i] = k7[i]
                    t = big_t if nst == 1 else t + hs
                    continue
                if stepped:
                    t = t_ev if fb == 0.0 else t + hs
                # next segment: re-evaluate the first stage there
                seg += 1
                if seg == n_seg:
                    seg = 0
                    rev += 1
                phi0 = breakpoints[seg] + rev * two_pi
                phi1 = breakpoints[seg + 1] + rev * two_pi
                t1 = phi1 / omega
                scale = n_cells[seg] / (breakpoints[seg + 1] - breakpoints[seg])
                c0 = cell0s[seg]
                nc = n_cells[seg]
                row = lookup(coef, c0, nc, (omega * t - phi0 + fb * y[ithp]) * scale)
                __RHS__(y, k1, p, row[0], row[1], row[2], row[3])
        for i in range(n):
            if not (abs(y[i]) <= bound[i]):      # catches NaN too
                return k + 1
        if k >= n_skip:
            for i in range(ns):
                out[k - n_skip, i] = y[store_idx[i]]
        if spr > 0:
            for i in range(m):
                if y[i] < ymin[i]:
                    ymin[i] = y[i]
                if y[i] > ymax[i]:
                    ymax[i] = y[i]
            if k > 0 and k % spr == 0:
                if k - spr >= n_skip:
                    periodic = True
                    for i in range(m):
                        if abs(y[i] - ysave[i]) > ptol * (ymax[i] - ymin[i]) + 1e-14 * abs(y[i]):
                            periodic = False
                            break
                    if periodic:
                        for kk in range(k + 1, n_total):
                            for i in range(ns):
                                out[kk - n_skip, i] = out[kk - spr - n_skip, i]
                        return 0
                for i in range(m):
                    ysave[i] = y[i]
                    ymin[i] = y[i]
                    ymax[i] = y[i]
    return 0


@nb.njit(parallel=True, **_OPTS)
def integrate_batch___M__(p, coefs, breakpoints, n_cells, cell0s, omega, fb, ithp, method, y0s, dt, n_sub,
                          n_total, n_skip, store_idx, bounds, spr, ptol, out, status):
    """All cases of model __NAME__ in parallel (prange over cases).

    coefs (nc, n_cells, 6, 4), y0s (nc, 2n), bounds (nc, n), out (nc, n_keep, n_store), status (nc,).
    """
    for c in nb.prange(coefs.shape[0]):
        status[c] = integrate_case___M__(p, coefs[c], breakpoints, n_cells, cell0s, omega, fb, ithp, method,
                                         y0s[c], dt, n_sub, n_total, n_skip, store_idx, bounds[c], spr, ptol,
                                         out[c])
'''
